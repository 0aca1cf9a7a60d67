"""The ground-station failsafe's rule: a one-shot command never trips it, a connected ground station's
silence does."""

from autopilot.gcs_link import ESTABLISHED_TIMEOUTS, GcsLinkWatch

TIMEOUT_S = 5.0


def _heard(watch: GcsLinkWatch, start_s: float, end_s: float) -> None:
    t = start_s
    while t <= end_s:
        watch.heartbeat(t, timeout_s=TIMEOUT_S)
        t += 1.0


def test_a_one_shot_command_never_counts_as_a_lost_ground_station():
    watch = GcsLinkWatch()
    assert not watch.lost(100.0, timeout_s=TIMEOUT_S)  # none heard: nothing to lose
    _heard(watch, 0.0, 4.0)  # `groundstation status`: a few seconds, then gone
    _heard(watch, 30.0, 33.0)  # and another, later
    assert not watch.lost(60.0, timeout_s=TIMEOUT_S)


def test_a_connected_ground_station_that_falls_silent_is_lost_and_found_again():
    watch = GcsLinkWatch()
    _heard(watch, 0.0, ESTABLISHED_TIMEOUTS * TIMEOUT_S)  # `watch` open for 10 s: connected
    assert watch.established
    assert not watch.lost(ESTABLISHED_TIMEOUTS * TIMEOUT_S + TIMEOUT_S - 0.1, timeout_s=TIMEOUT_S)
    assert watch.lost(ESTABLISHED_TIMEOUTS * TIMEOUT_S + TIMEOUT_S + 0.1, timeout_s=TIMEOUT_S)
    watch.heartbeat(40.0, timeout_s=TIMEOUT_S)  # back (a one-shot command is a ground station too)
    assert not watch.lost(41.0, timeout_s=TIMEOUT_S)
    assert watch.lost(46.0, timeout_s=TIMEOUT_S)


def test_a_gap_restarts_the_count_to_connected():
    watch = GcsLinkWatch()
    _heard(watch, 0.0, 6.0)
    _heard(watch, 13.0, 19.0)  # a 7 s gap: two short talks, never 10 s unbroken
    assert not watch.established and not watch.lost(40.0, timeout_s=TIMEOUT_S)
