"""The vehicle's tick's planning executors (autopilot.vehicle): in the frame, or on a worker thread whose
failures never reach the vehicle. The tick itself runs in every in-process run and every autopilot process
(tests/test_scenarios.py holds the two to the same result)."""

import math
import threading
import time

import numpy as np

from autopilot.planner.problem import Plan, PlanRequest
from autopilot.vehicle import InFramePlanning, ThreadedPlanning

REQUEST = PlanRequest(
    x_m=0.0,
    y_m=0.0,
    yaw_rad=0.0,
    surge_m_s=1.0,
    sway_m_s=0.0,
    wind_xy_m_s=(5.0, 0.0),
    goal_xy_m=(50.0, 0.0),
    no_go_rad=math.radians(45.0),
)


class StubPlanner:
    def __init__(self, *, fail: bool = False, wait: threading.Event | None = None) -> None:
        self.fail, self.wait, self.budgets = fail, wait, []

    def plan(self, request, *, t_s=0.0, previous=None, budget_s=None) -> Plan:
        self.budgets.append(budget_s)
        if self.wait is not None:
            self.wait.wait(5.0)
        if self.fail:
            raise RuntimeError("solver crashed")
        return Plan(np.arange(3.0), np.zeros((3, 2)), np.zeros(2), True, "ok", 0.001)


def _finished(planning: ThreadedPlanning):
    for _ in range(500):
        done = planning.finished()
        if done is not None:
            return done
        time.sleep(0.01)
    return None


def test_in_the_frame_the_plan_is_taken_at_once_without_a_budget():
    planner = StubPlanner()
    taken = InFramePlanning().request(planner, REQUEST, t_s=12.0, previous=None)
    assert taken is not None and taken.t_s == 12.0 and taken.goal_xy_m == (50.0, 0.0) and taken.first_of_leg
    assert planner.budgets == [None]  # lockstep: nothing depends on the clock


def test_on_a_thread_the_frame_goes_on_and_the_plan_is_taken_when_done():
    release = threading.Event()
    planner = StubPlanner(wait=release)
    planning = ThreadedPlanning(budget_s=0.2)
    try:
        assert planning.request(planner, REQUEST, t_s=3.0, previous=(0.0, None)) is None
        assert planning.request(planner, REQUEST, t_s=4.0, previous=None) is None  # one in flight: dropped
        assert planning.finished() is None
        release.set()
        taken = _finished(planning)
        assert taken is not None and taken.t_s == 3.0 and not taken.first_of_leg
        assert planner.budgets == [0.2]
    finally:
        planning.close()


def test_a_planner_that_raises_on_the_thread_leaves_no_plan_and_the_next_request_is_taken():
    planning = ThreadedPlanning(budget_s=0.2)
    try:
        planning.request(StubPlanner(fail=True), REQUEST, t_s=1.0, previous=None)
        for _ in range(100):
            time.sleep(0.01)
            if planning.finished() is None and planning._in_flight is None:
                break
        assert planning._in_flight is None
        planning.request(StubPlanner(), REQUEST, t_s=2.0, previous=None)
        taken = _finished(planning)
        assert taken is not None and taken.t_s == 2.0
    finally:
        planning.close()
