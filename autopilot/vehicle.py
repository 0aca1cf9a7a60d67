"""The vehicle's tick, without sockets: one sensor frame in, the step's output, the plans taken and what to
say out; one ground-station message in (a command, the mission and fence protocols, parameters), the
answers to send and what to store. The `autopilot` process (sockets, select, signing, link-loss timers, the
store's file) and the in-process backend (runner.in_process) drive this same object, so a frame and a
message are handled one way (issue 23).

Planning goes through an injected executor: `InFramePlanning` plans inside the frame (lockstep and in
process: deterministic, the simulator waits); `ThreadedPlanning` hands the request to a worker thread with
a time budget and the frame goes on flying the previous plan, the plan being taken when it is done
(`Vehicle.collect`).
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import logging
import time
from collections.abc import Callable
from typing import Any, Protocol

from autopilot import core
from autopilot.command_protocol import CommandContext, handle_command, is_command
from autopilot.control.heading import HeadingGains
from autopilot.core import Event, SensorFrame, StepOutput, VehicleState
from autopilot.mission import ItemError, MissionItem, StoredPlans, fence_from_items
from autopilot.mission_protocol import MissionProtocol
from autopilot.outgoing import Outgoing
from autopilot.outgoing import text as text_only
from autopilot.param_protocol import PARAM_MESSAGES, handle_param
from autopilot.params import ParameterTable
from autopilot.planner import PathPlanner
from autopilot.planner.problem import Plan, PlanRequest
from sailcommon.boat import BoatParams
from sailcommon.mavlink_setup import mavlink
from sailcommon.simlink import AUTOPILOT_COMPONENT_ID

__all__ = ["PlanTaken", "Tick", "Reply", "InFramePlanning", "ThreadedPlanning", "Vehicle"]

M = mavlink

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


@dataclasses.dataclass(frozen=True, slots=True)
class Reply:
    """What a ground-station message gave: the answers to send in order (an Outgoing's text before its
    message), what to store now (None: nothing changed), and a telemetry interval to change."""

    outgoing: tuple[Outgoing, ...] = ()
    store: StoredPlans | None = None
    intervals_s: tuple[tuple[str, float], ...] = ()
    """(telemetry message, its new interval in s; inf: off) for each one to start at once"""


DEADLINE_BUDGETS = 2.5
"""a threaded plan is dropped when it comes back later than this many budgets after it was asked for"""


class Planning(Protocol):
    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None: ...

    def finished(self) -> PlanTaken | None: ...

    def dropped(self) -> tuple[str, ...]:
        """Why plans were dropped since the last call (each a STATUSTEXT)."""
        ...

    def close(self) -> None: ...


class InFramePlanning:
    """Plan inside the frame: the answer is taken before the frame's command goes out."""

    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None:
        plan = planner.plan(request, t_s=t_s, previous=previous)
        return PlanTaken(plan, t_s, request.goal_xy_m, previous is None)

    def finished(self) -> PlanTaken | None:
        return None

    def dropped(self) -> tuple[str, ...]:
        return ()

    def close(self) -> None:
        return None


class ThreadedPlanning:
    """Plan on one worker thread with a time budget (a request while one is in flight is dropped: the next
    re-plan asks again); the control loop flies the previous plan meanwhile. A plan that comes back later than
    deadline_s after it was asked for (a starved CPU) is dropped: it starts where the boat was, and the last
    valid plan flies on until the next re-plan; dropped() says so."""

    def __init__(
        self, *, budget_s: float, deadline_s: float | None = None, clock: Callable[[], float] = time.monotonic
    ) -> None:
        self.budget_s = budget_s
        self.deadline_s = deadline_s if deadline_s is not None else DEADLINE_BUDGETS * budget_s
        self.clock = clock
        self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._in_flight: tuple[concurrent.futures.Future, float, tuple[float, float], bool, float] | None = None
        self._dropped: list[str] = []
        self.dropped_count = 0

    def request(self, planner: PathPlanner, request: PlanRequest, *, t_s: float, previous) -> PlanTaken | None:
        if self._in_flight is None:
            future = self._pool.submit(planner.plan, request, t_s=t_s, previous=previous, budget_s=self.budget_s)
            self._in_flight = (future, t_s, request.goal_xy_m, previous is None, self.clock())
        return None

    def finished(self) -> PlanTaken | None:
        if self._in_flight is None or not self._in_flight[0].done():
            return None
        future, t_s, goal, first, asked_s = self._in_flight
        self._in_flight = None
        try:
            plan = future.result()
        except Exception as err:  # a solver crash must not take the vehicle down
            log.warning("planner failed: %s", err)
            return None
        took_s = self.clock() - asked_s
        if took_s > self.deadline_s:
            self.dropped_count += 1
            self._dropped.append(
                f"Planner: a plan came {took_s * 1e3:.0f} ms after it was asked for, past its "
                f"{self.deadline_s * 1e3:.0f} ms deadline: dropped, the last plan flies on"
            )
            return None
        return PlanTaken(plan, t_s, goal, first)

    def dropped(self) -> tuple[str, ...]:
        said, self._dropped = tuple(self._dropped), []
        return said

    def beside(self, work: Callable[..., Any], *args: Any) -> concurrent.futures.Future:
        """Run other work on the planner's worker (a planner's build: CasADi set-up stays on one thread)."""
        return self._pool.submit(work, *args)

    def close(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)


class Vehicle:
    """The vehicle core with its parameters, gains, planners, plans and recording: `frame` is one sensor tick,
    `message` one ground-station message, `poll` the protocols' timeouts."""

    def __init__(
        self,
        *,
        params: ParameterTable,
        gains: HeadingGains,
        boat: BoatParams,
        planner_for: Callable[[int], PathPlanner | None],
        planning: Planning,
        link: mavlink.MAVLink,
        version: str = "0.0.0",
        state: VehicleState | None = None,
        recording: Any = None,
    ) -> None:
        self.params, self.gains, self.boat = params, gains, boat
        self.state = state if state is not None else VehicleState()
        self.planner_for = planner_for
        self.planning = planning
        self.recording = recording
        self.link = link
        """the encoder of the answers (its system id is the vehicle's)"""
        self.version = version
        self.last_output: StepOutput | None = None
        """the last frame's output (what telemetry reports, and the answer to a re-sent frame)"""
        self.mission_items: tuple[MissionItem, ...] = ()
        self.fence_items: tuple[MissionItem, ...] = ()
        self.protocol = MissionProtocol(link, commit=self._commit_plan, stored=self._stored_items)
        self._said: list[Outgoing] = []
        self._store = False

    # -- sensor frames --------------------------------------------------------------------------

    def frame(self, frame: SensorFrame, *, gcs_lost: bool = False) -> Tick:
        self.state, output = core.step(
            self.state, frame, params=self.params, gains=self.gains, boat=self.boat, gcs_lost=gcs_lost
        )
        self.last_output = output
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
        """A worker's finished plan, taken now (threaded planning; nothing in the frame's), and what was said
        of a plan dropped as too late."""
        done = self.planning.finished()
        late = tuple(Event(M.MAV_SEVERITY_WARNING, words) for words in self.planning.dropped())
        if done is None:
            return (), late
        return (done,), (*late, *self._take(done))

    def _take(self, taken: PlanTaken) -> tuple[Event, ...]:
        self.state, events = core.set_plan(self.state, taken.plan, t_s=taken.t_s, target_xy=taken.goal_xy_m)
        if self.recording is not None:
            self.recording.plan(taken.t_s, taken.plan)
        return events

    # -- ground-station messages ----------------------------------------------------------------

    def addressed(self, message: mavlink.MAVLink_message) -> bool:
        """For this vehicle's autopilot: not our own echo, and to our system (or all) and our component (or
        all), not to another component of this system (a camera, a gimbal)."""
        system = self.link.srcSystem
        if message.get_srcSystem() == system and message.get_srcComponent() == AUTOPILOT_COMPONENT_ID:
            return False
        if getattr(message, "target_system", None) not in (None, 0, system):
            return False
        return getattr(message, "target_component", None) in (None, 0, AUTOPILOT_COMPONENT_ID)

    def message(self, message: mavlink.MAVLink_message, *, now_s: float) -> Reply:
        """A ground station's command, mission or fence protocol message or parameter message (anything
        else, HEARTBEAT and SETUP_SIGNING among them, is the shell's: an empty reply). now_s: the protocols'
        clock (their timeouts), not sensor time."""
        kind = message.get_type()
        intervals: tuple[tuple[str, float], ...] = ()
        if is_command(message):
            context = CommandContext(
                link=self.link, params=self.params, last_output=self.last_output, version=self.version
            )
            outcome = handle_command(message, self.state, context=context)
            self.state, intervals = outcome.state, outcome.intervals_s
            answers: tuple[Outgoing, ...] | list[Outgoing] = outcome.replies
        elif kind.startswith("MISSION_"):
            answers = self.protocol.handle(message, now_s)
        elif kind in PARAM_MESSAGES:
            changed = handle_param(message, self.params, boat=self.boat, link=self.link)
            if changed.gains is not None:
                self.params, self.gains = changed.params, changed.gains
                self._store = True
            answers = changed.replies
        else:
            return Reply()
        return self._reply(answers, intervals)

    def poll(self, now_s: float) -> Reply:
        """The protocols' timeouts (an upload's lost item asked again, an upload given up)."""
        return self._reply(self.protocol.poll(now_s), ())

    def _reply(self, answers, intervals: tuple[tuple[str, float], ...]) -> Reply:
        # What a commit said goes before the protocol's ACK, so the reason is there when the ACK is read.
        said, self._said = tuple(self._said), []
        store = self.stored() if self._store else None
        self._store = False
        return Reply(outgoing=(*said, *answers), store=store, intervals_s=intervals)

    def _commit_plan(self, mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
        """Validate a complete plan against the other one; keep it (and ask for it to be stored) only when
        it is good."""
        self.state, result, words = core.commit_plan(self.state, mission_type, items, self.params)
        if result != M.MAV_MISSION_ACCEPTED:
            return result, words
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            self.fence_items = items
        else:
            self.mission_items = items
        self._store = True
        self._said.append(text_only(words, severity=M.MAV_SEVERITY_INFO))
        return M.MAV_MISSION_ACCEPTED, "accepted"

    def _stored_items(self, mission_type: int) -> tuple[MissionItem, ...]:
        return self.fence_items if mission_type == M.MAV_MISSION_TYPE_FENCE else self.mission_items

    # -- the store ---------------------------------------------------------------------------------

    def stored(self) -> StoredPlans:
        """What survives a restart: the mission, the fence and the parameters."""
        return StoredPlans(mission=self.mission_items, fence_items=self.fence_items, parameters=self.params.as_dict())

    def restore(self, stored: StoredPlans) -> str | None:
        """Take the plans kept from the last run (parameters are the caller's: they are loaded with the
        table); a stored fence that no longer validates is dropped, and the reason returned."""
        warning = None
        try:
            fence = fence_from_items(stored.fence_items)
        except ItemError as err:
            warning = f"stored fence ignored: {err}"
            fence, stored = fence_from_items(()), dataclasses.replace(stored, fence_items=())
        self.fence_items, self.mission_items = stored.fence_items, stored.mission
        self.state = core.set_fence(core.set_mission(self.state, stored.mission), fence)
        return warning

    def close(self) -> None:
        self.planning.close()
