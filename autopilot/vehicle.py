"""The vehicle's tick, without sockets: one sensor frame in, the step's output, the plans taken and what to
say out. The `autopilot` process (sockets, select, signing, the store) and the in-process backend
(runner.in_process) drive this same object, so the frame is handled one way (issue 23).

Planning goes through an injected executor: `InFramePlanning` plans inside the frame (lockstep and in
process: deterministic, the simulator waits); `ThreadedPlanning` hands the request to a worker thread with
a time budget and the frame goes on flying the previous plan, the plan being taken when it is done
(`Vehicle.collect`).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import logging
from collections.abc import Callable
from typing import Any, Protocol

from autopilot import core
from autopilot.control.heading import HeadingGains
from autopilot.core import Event, SensorFrame, StepOutput, VehicleState
from autopilot.params import ParameterTable
from autopilot.planner import PathPlanner
from autopilot.planner.problem import Plan, PlanRequest
from sailcommon.boat import BoatParams

__all__ = ["PlanTaken", "Tick", "InFramePlanning", "ThreadedPlanning", "Vehicle"]

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True, slots=True)
class PlanTaken:
    """A plan the vehicle took: made for the request at t_s, toward goal; the first of its leg or not."""

    plan: Plan
    t_s: float
    goal_xy_m: tuple[float, float]
    first_of_leg: bool


@dataclasses.dataclass(frozen=True, slots=True)
class Tick:
    """What one frame gave: the step's output (actuators, events, waypoints reached), the plans taken in it
    (in the frame, or a worker's finished one) and the events their taking raised, in the order they came."""

    output: StepOutput
    plans: tuple[PlanTaken, ...] = ()
    events: tuple[Event, ...] = ()


class Planning(Protocol):
    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None: ...

    def finished(self) -> PlanTaken | None: ...

    def close(self) -> None: ...


class InFramePlanning:
    """Plan inside the frame: the answer is taken before the frame's command goes out."""

    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None:
        plan = planner.plan(request, t_s=t_s, previous=previous)
        return PlanTaken(plan, t_s, request.goal_xy_m, previous is None)

    def finished(self) -> PlanTaken | None:
        return None

    def close(self) -> None:
        return None


class ThreadedPlanning:
    """Plan on one worker thread with a time budget (a request while one is in flight is dropped: the next
    re-plan asks again); the control loop flies the previous plan meanwhile."""

    def __init__(self, *, budget_s: float) -> None:
        self.budget_s = budget_s
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._in_flight: tuple[concurrent.futures.Future, float, tuple[float, float], bool] | None = None

    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None:
        if self._in_flight is None:
            future = self._pool.submit(planner.plan, request, t_s=t_s, previous=previous, budget_s=self.budget_s)
            self._in_flight = (future, t_s, request.goal_xy_m, previous is None)
        return None

    def finished(self) -> PlanTaken | None:
        if self._in_flight is None or not self._in_flight[0].done():
            return None
        future, t_s, goal, first = self._in_flight
        self._in_flight = None
        try:
            plan = future.result()
        except Exception as err:  # a solver crash must not take the vehicle down
            log.warning("planner failed: %s", err)
            return None
        return PlanTaken(plan, t_s, goal, first)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class Vehicle:
    """The vehicle core with its parameters, gains, planners and recording: `frame` is one tick."""

    def __init__(
        self,
        *,
        params: ParameterTable,
        gains: HeadingGains,
        boat: BoatParams,
        planner_for: Callable[[int], PathPlanner | None],
        planning: Planning,
        state: VehicleState | None = None,
        recording: Any = None,
    ) -> None:
        self.params, self.gains, self.boat = params, gains, boat
        self.state = state if state is not None else VehicleState()
        self.planner_for = planner_for
        self.planning = planning
        self.recording = recording

    def frame(self, frame: SensorFrame, *, gcs_lost: bool = False) -> Tick:
        self.state, output = core.step(
            self.state, frame, params=self.params, gains=self.gains, boat=self.boat, gcs_lost=gcs_lost
        )
        if self.recording is not None:
            self.recording.frame(self.state, output, self.params)
        taken: list[PlanTaken] = []
        events: list[Event] = []
        if output.plan_request is not None:
            planner = self.planner_for(int(self.params.vehicle.nav_planner))
            if planner is not None:
                request = output.plan_request
                previous = core.previous_plan(self.state, request.goal_xy_m)
                done = self.planning.request(planner, request, t_s=frame.time_s, previous=previous)
                if done is not None:
                    events.extend(self._take(done))
                    taken.append(done)
        return Tick(output=output, plans=tuple(taken), events=tuple(events))

    def collect(self) -> tuple[tuple[PlanTaken, ...], tuple[Event, ...]]:
        """A worker's finished plan, taken now (threaded planning; nothing in the frame's)."""
        done = self.planning.finished()
        if done is None:
            return (), ()
        return (done,), self._take(done)

    def _take(self, taken: PlanTaken) -> tuple[Event, ...]:
        self.state, events = core.set_plan(self.state, taken.plan, t_s=taken.t_s, target_xy=taken.goal_xy_m)
        if self.recording is not None:
            self.recording.plan(taken.t_s, taken.plan)
        return events

    def close(self) -> None:
        self.planning.close()
