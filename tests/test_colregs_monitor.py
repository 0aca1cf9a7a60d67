"""The rule monitor (runner.colregs_monitor, issue 26) on synthetic straight-line tracks: each encounter's
classification, the give-way vehicle's action and passing, the stand-on vehicle's holding, collisions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from runner.colregs_monitor import ENCOUNTERS, MonitorLimits, Track, Verdict, Vessel, judge
from sailcommon.ais import VesselKind

D = math.radians
T_S = np.arange(0.0, 201.0, 1.0)
MEET_S = 100.0
WIND_FROM_NORTH = np.array([0.0, -6.0])
"""blowing toward the South: eastward headings are on the port tack, westward on the starboard tack"""
LENGTH_M = 10.0


def straight(
    course_rad: float,
    speed_m_s: float,
    *,
    meet_xy_m: tuple[float, float] = (0.0, 0.0),
    meet_s: float = MEET_S,
    turn_at_s: float | None = None,
    new_course_rad: float | None = None,
    new_speed_m_s: float | None = None,
    t_s: np.ndarray = T_S,
) -> Track:
    """A vessel on a straight course through meet_xy_m at meet_s (if it held on), changing course and/or speed
    at turn_at_s; its bow along its course."""
    before = speed_m_s * np.array([math.cos(course_rad), math.sin(course_rad)])
    start = np.asarray(meet_xy_m) - before * meet_s
    xy = start + np.outer(t_s, before)
    velocity = np.tile(before, (len(t_s), 1))
    heading = np.full(len(t_s), course_rad)
    if turn_at_s is not None:
        course_after = course_rad if new_course_rad is None else new_course_rad
        speed_after = speed_m_s if new_speed_m_s is None else new_speed_m_s
        after = speed_after * np.array([math.cos(course_after), math.sin(course_after)])
        late = t_s >= turn_at_s
        xy[late] = start + before * turn_at_s + np.outer(t_s[late] - turn_at_s, after)
        velocity[late] = after
        heading[late] = course_after
    return Track(t_s=t_s, xy_m=xy, heading_rad=heading, velocity_xy_m_s=velocity)


def one(vehicle: Track, other: Track, kind: VesselKind = VesselKind.SAILING) -> Verdict:
    verdicts = judge(
        vehicle, LENGTH_M, [Vessel(mmsi=211000001, kind=kind, length_m=12.0, track=other)], wind_xy_m_s=WIND_FROM_NORTH
    )
    assert len(verdicts) == 1 and verdicts[0].encounter in ENCOUNTERS
    return verdicts[0]


def test_port_tack_gives_way_to_starboard_tack_and_passes_astern_by_bearing_away() -> None:
    # port tack close-hauled to the North-East, the other close-hauled on starboard to the North-West
    verdict = one(straight(D(45), 3.0, turn_at_s=40.0, new_course_rad=D(-15)), straight(D(135), 3.0))
    assert (verdict.encounter, verdict.vehicle_role, verdict.rule) == (
        "crossing, opposite tacks",
        "give-way",
        "12(a)(i)",
    )
    # straight-line tracks meeting at MEET_S: the TCPA at the turn is MEET_S - 40 s; the trailing 10 s course
    # course starts to turn at once, its velocity (for the prediction) a tenth of the way into the turn
    assert verdict.action_tcpa_s == pytest.approx(MEET_S - 40.0, abs=2.0)
    assert verdict.action_in_time is True
    assert verdict.passed_astern is True
    assert verdict.held_until_failed is None and verdict.other_failed_at_s is None
    assert not verdict.collision and verdict.min_cpa_m > 100.0


def test_luffing_across_the_other_s_bow_is_not_passing_astern() -> None:
    verdict = one(straight(D(45), 3.0, turn_at_s=40.0, new_course_rad=D(105)), straight(D(135), 3.0))
    assert verdict.vehicle_role == "give-way" and verdict.action_in_time is True
    assert verdict.passed_astern is False


def test_late_action_and_no_action() -> None:
    late = one(straight(D(45), 3.0, turn_at_s=85.0, new_course_rad=D(-45)), straight(D(135), 3.0))
    assert late.action_tcpa_s == pytest.approx(MEET_S - 85.0, abs=2.0)
    assert late.action_in_time is False
    never = one(straight(D(45), 3.0), straight(D(135), 3.0))
    assert never.vehicle_role == "give-way"
    assert never.action_tcpa_s is None and never.action_in_time is False


def test_collision() -> None:
    verdict = one(straight(D(45), 3.0), straight(D(135), 3.0))
    assert verdict.collision is True
    assert verdict.min_cpa_m == pytest.approx(0.0, abs=1e-6)
    assert "collision" in verdict.notes


def test_the_least_range_is_found_between_samples() -> None:
    # head-on at 15 m/s closing, meeting half-way between two samples with a 5 m offset
    verdict = one(
        straight(0.0, 5.0, meet_s=100.5),
        straight(math.pi, 10.0, meet_xy_m=(0.0, 5.0), meet_s=100.5),
        VesselKind.POWER,
    )
    assert verdict.min_cpa_m == pytest.approx(5.0, abs=1e-6)


def test_starboard_tack_stands_on() -> None:
    verdict = one(straight(D(135), 3.0), straight(D(45), 3.0, turn_at_s=40.0, new_course_rad=D(105)))
    assert (verdict.encounter, verdict.vehicle_role, verdict.rule) == (
        "crossing, opposite tacks",
        "stand-on",
        "12(a)(i)",
    )
    assert verdict.held_until_failed is True
    assert verdict.other_failed_at_s is None  # the other acted in time
    assert verdict.action_tcpa_s is None and verdict.passed_astern is None


def test_same_tack_windward_gives_way_and_leeward_stands_on() -> None:
    # both on starboard (westward); running down from the North-East (upwind) onto one close-hauled from the South-East
    upwind, downwind = straight(D(225), 3.0), straight(D(135), 3.0)
    windward = one(upwind, downwind)
    assert (windward.encounter, windward.vehicle_role, windward.rule) == (
        "same tack, vehicle to windward",
        "give-way",
        "12(a)(ii)",
    )
    leeward = one(downwind, upwind)
    assert (leeward.encounter, leeward.vehicle_role, leeward.rule) == (
        "same tack, vehicle to leeward",
        "stand-on",
        "12(a)(ii)",
    )


def test_port_tack_that_cannot_tell_the_windward_vessel_s_tack_keeps_clear() -> None:
    # the other runs dead downwind from the North: its boom could be either side
    verdict = one(straight(D(45), 3.0), straight(D(-90), 3.0))
    assert (verdict.encounter, verdict.vehicle_role, verdict.rule) == (
        "crossing, opposite tacks",
        "give-way",
        "12(a)(iii)",
    )


@pytest.mark.parametrize("kind", [VesselKind.SAILING, VesselKind.POWER])
def test_overtaking_keeps_clear_whatever_the_other_is(kind: VesselKind) -> None:
    verdict = one(straight(0.0, 4.0), straight(0.0, 2.0), kind)
    assert (verdict.encounter, verdict.vehicle_role, verdict.rule) == ("overtaking", "give-way", "13")


def test_overtaken_by_a_power_vessel_stands_on() -> None:
    verdict = one(straight(0.0, 3.0), straight(D(2), 6.0), VesselKind.POWER)
    assert (verdict.encounter, verdict.vehicle_role, verdict.rule) == ("overtaken", "stand-on", "13")


def test_power_head_on_and_crossing_keep_clear_of_the_sailing_vehicle() -> None:
    head_on = one(straight(0.0, 3.0), straight(D(183), 6.0), VesselKind.POWER)
    assert (head_on.encounter, head_on.vehicle_role, head_on.rule) == ("power head-on", "stand-on", "18(a)(iv)")
    crossing = one(straight(0.0, 3.0), straight(D(90), 6.0), VesselKind.POWER)
    assert (crossing.encounter, crossing.vehicle_role, crossing.rule) == ("power crossing", "stand-on", "18(a)(iv)")


def test_stand_on_holds_until_the_power_vessel_has_failed() -> None:
    # the power vessel comes from starboard and never gives way: at TCPA 30 s (t = 70 s) it has failed
    power = straight(D(90), 6.0)
    held = one(straight(0.0, 3.0, turn_at_s=80.0, new_course_rad=D(90)), power, VesselKind.POWER)
    assert held.vehicle_role == "stand-on"
    assert held.other_failed_at_s == pytest.approx(MEET_S - 30.0)
    assert held.held_until_failed is True
    assert "the vehicle acted at TCPA" in held.notes

    early = one(straight(0.0, 3.0, turn_at_s=50.0, new_course_rad=D(90)), power, VesselKind.POWER)
    assert early.held_until_failed is False

    slowed = one(straight(0.0, 3.0, turn_at_s=50.0, new_speed_m_s=1.0), power, VesselKind.POWER)
    assert slowed.held_until_failed is False

    stood = one(straight(0.0, 3.0), power, VesselKind.POWER)
    assert stood.held_until_failed is True and stood.collision is True
    assert "did not act" in stood.notes


def test_no_risk_of_collision() -> None:
    verdict = one(straight(0.0, 3.0), straight(0.0, 3.0, meet_xy_m=(0.0, 200.0)))
    assert (verdict.encounter, verdict.vehicle_role) == ("none", "none")
    assert verdict.min_cpa_m == pytest.approx(200.0)
    assert not verdict.collision
    assert verdict.action_tcpa_s is None and verdict.held_until_failed is None


def test_an_other_vessel_sampled_at_other_times_is_resampled() -> None:
    fine = straight(D(135), 3.0, t_s=np.arange(0.0, 201.0, 0.5))
    vehicle = straight(D(45), 3.0, turn_at_s=40.0, new_course_rad=D(-15))
    assert one(vehicle, fine) == one(vehicle, straight(D(135), 3.0))


def test_malformed_input_is_refused() -> None:
    with pytest.raises(ValueError, match="increase"):
        Track(
            t_s=np.array([0.0, 0.0]), xy_m=np.zeros((2, 2)), heading_rad=np.zeros(2), velocity_xy_m_s=np.zeros((2, 2))
        )
    with pytest.raises(ValueError, match="shape"):
        Track(
            t_s=np.array([0.0, 1.0]), xy_m=np.zeros((2, 3)), heading_rad=np.zeros(2), velocity_xy_m_s=np.zeros((2, 2))
        )
    with pytest.raises(ValueError, match="course_window_s"):
        MonitorLimits(course_window_s=0.0)


FINITE = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False)


@st.composite
def random_track(draw: st.DrawFn, t_s: np.ndarray) -> Track:
    n = len(t_s)
    return Track(
        t_s=t_s,
        xy_m=draw(hnp.arrays(float, (n, 2), elements=FINITE)),
        heading_rad=draw(hnp.arrays(float, n, elements=st.floats(-10.0, 10.0))),
        velocity_xy_m_s=draw(hnp.arrays(float, (n, 2), elements=st.floats(-20.0, 20.0))),
    )


@st.composite
def scene(draw: st.DrawFn) -> tuple[Track, list[Vessel], np.ndarray]:
    steps = draw(hnp.arrays(float, draw(st.integers(1, 40)), elements=st.floats(0.01, 5.0)))
    t_s = np.cumsum(steps)
    others = [
        Vessel(
            mmsi=211000000 + i,
            kind=draw(st.sampled_from([VesselKind.POWER, VesselKind.SAILING])),
            length_m=draw(st.floats(1.0, 300.0)),
            track=draw(random_track(t_s)),
        )
        for i in range(draw(st.integers(0, 3)))
    ]
    wind_shape = draw(st.sampled_from([(2,), (len(t_s), 2)]))
    wind = draw(hnp.arrays(float, wind_shape, elements=st.floats(-30.0, 30.0)))
    return draw(random_track(t_s)), others, wind


@pytest.mark.filterwarnings("error::RuntimeWarning")  # no overflow or 0/0 on the way to a verdict
@settings(max_examples=300, deadline=None)
@given(scene())
def test_judge_never_raises_and_the_least_range_is_finite(case: tuple[Track, list[Vessel], np.ndarray]) -> None:
    vehicle, others, wind = case
    verdicts = judge(vehicle, LENGTH_M, others, wind_xy_m_s=wind)
    assert [v.mmsi for v in verdicts] == [o.mmsi for o in others]
    for verdict in verdicts:
        assert math.isfinite(verdict.min_cpa_m) and verdict.min_cpa_m >= 0.0
        assert verdict.encounter in ENCOUNTERS
        assert verdict.vehicle_role in ("give-way", "stand-on", "none")
        assert (verdict.vehicle_role == "none") == (verdict.encounter == "none")
        if verdict.action_tcpa_s is not None:
            assert math.isfinite(verdict.action_tcpa_s)
