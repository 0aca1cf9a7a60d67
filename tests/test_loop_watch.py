"""When the vehicle falls behind (issue 25): late and skipped frames counted and said, rate-limited; a plan
that comes back past its deadline dropped for the last one, and said."""

import time

import pytest

from autopilot.loop_watch import REPORT_INTERVAL_S, LoopWatch
from autopilot.vehicle import ThreadedPlanning


def test_on_time_frames_are_neither_late_nor_skipped():
    watch = LoopWatch()
    for i in range(100):
        watch.frame(0.1 * i + 0.002 * (i % 3), 0.1 * i)
    summary = watch.summary()
    assert (summary.late, summary.skipped) == (0, 0) and watch.report(20.0) is None
    assert summary.p50_ms == pytest.approx(100.0, abs=3.0) and summary.max_ms < 105.0


def test_a_stall_is_late_a_gap_in_sensor_time_is_skipped_and_both_are_said_once_in_a_while():
    watch = LoopWatch()
    for i in range(10):
        watch.frame(0.1 * i, 0.1 * i)
    watch.frame(1.4, 1.0)  # the loop stalled 0.5 s: late
    watch.frame(1.5, 1.4)  # sensor time jumped 0.4 s: three frames never came
    assert (watch.late, watch.skipped) == (1, 3)
    said = watch.report(1.5)
    assert said is not None and "1 late and 3 skipped" in said and "safety layer" in said
    watch.frame(2.4, 1.5)  # late again, but within the report interval: counted, not said
    assert watch.late == 2 and watch.report(2.4) is None
    assert "1 late and 0 skipped" in (watch.report(1.5 + REPORT_INTERVAL_S) or "")
    assert watch.summary().max_ms == pytest.approx(900.0)  # the 0.9 s the last frame waited


class _SlowPlanner:
    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def plan(self, request, *, t_s, previous, budget_s):
        time.sleep(self.seconds)
        return "a plan"


class _Request:
    goal_xy_m = (10.0, 0.0)


def _wait(planning: ThreadedPlanning):
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        if (taken := planning.finished()) is not None or planning.dropped_count:
            return taken
        time.sleep(0.005)
    raise AssertionError("the worker never finished")


def test_a_plan_past_its_deadline_is_dropped_and_said_one_in_time_is_taken():
    planning = ThreadedPlanning(budget_s=0.02, deadline_s=0.05)
    try:
        planning.request(_SlowPlanner(0.0), _Request(), t_s=0.0, previous=None)
        assert _wait(planning).plan == "a plan" and planning.dropped() == ()
        planning.request(_SlowPlanner(0.15), _Request(), t_s=5.0, previous=None)
        assert _wait(planning) is None
        (said,) = planning.dropped()
        assert "past its 50 ms deadline: dropped, the last plan flies on" in said
        assert planning.dropped() == () and planning.dropped_count == 1
    finally:
        planning.close()
