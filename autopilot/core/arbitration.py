"""Arbitration: which course the boat is given. The baseline guidance always runs (it is the fallback and
keeps the leg's state); a plan for this target, while it lasts, gives the course instead; then every course
goes through the safety layer (autopilot.safety), which may steer it clear of the fence or stop the boat."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from autopilot.colregs import held_course, movers_for_plan
from autopilot.core.fence_geometry import fence_table, fence_zones
from autopilot.core.plans import due_request, planned_course
from autopilot.core.requests import enter_mode
from autopilot.core.state import Event, VehicleState
from autopilot.core.traffic_picture import own_ship
from autopilot.estimation import Estimate
from autopilot.guidance import GuidanceOutput, GuidanceState, guide
from autopilot.params import Planner, VehicleParams
from autopilot.planner.problem import PlanRequest, clearance_along_table
from autopilot.safety import Guard, Motion, SafetyLimits, check_course
from autopilot.traffic_guard import check_traffic
from sailcommon.gcslink import Mode
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["Arbitration", "arbitrate", "mean_motion", "FENCE_GUARD_CLEAR_S", "PLAN_CHECK_MIN_S"]

XY = tuple[float, float]
FENCE_GUARD_CLEAR_S = 10.0
"""the guard reports "clear" once it has not been needed for this long (noise would make it chatter)"""
PLAN_CHECK_MIN_S = 3.0
"""a plan's present course is checked at least this far ahead, however soon its interval ends"""


def mean_motion(estimate: Estimate) -> Motion:
    """What the safety layer predicts from: the mean motion (in waves the instantaneous track swings with the
    orbital motion)."""
    return Motion(
        position_xy_m=estimate.position_xy_m,
        heading_rad=estimate.yaw_rad,
        speed_m_s=math.hypot(*estimate.mean_velocity_xy_m_s),
        leeway_rad=estimate.mean_leeway_rad,
    )


class Arbitration(NamedTuple):
    state: VehicleState
    course_rad: float
    """the course to steer (meaningless when stopped)"""
    guidance: GuidanceOutput
    guidance_state: GuidanceState
    plan_request: PlanRequest | None
    events: list[Event]
    stopped: bool
    """no safe course: the state is in HOLD, and the frame ends in the safe state"""


def arbitrate(state: VehicleState, target_xy: XY, start_xy: XY, t: float, vehicle: VehicleParams) -> Arbitration:
    estimate = state.estimate
    wind_toward = estimate.true_wind_toward_rad if estimate.true_wind_xy_m_s else 0.0
    guidance_out, guidance_state = guide(
        state.guidance,
        position_xy_m=estimate.position_xy_m,
        start_xy_m=start_xy,
        target_xy_m=target_xy,
        wind_toward_rad=wind_toward,
        heading_rad=estimate.yaw_rad,
        t_s=t,
        params=vehicle,
    )
    course = guidance_out.course_rad
    plan_request = None
    planned = False
    if int(vehicle.nav_planner) != Planner.BASELINE and estimate.true_wind_xy_m_s is not None:
        plan_request = due_request(state, target_xy, t, vehicle)
        if plan_request is not None:
            state = dataclasses.replace(state, plan_requested_s=t)
        plan_course = planned_course(state, target_xy, t)
        if plan_course is not None:
            course, planned = plan_course, True
    events: list[Event] = []
    if state.encounters or state.traffic.targets:
        state, course, events = _traffic_layer(state, course, t=t, wind_toward_rad=wind_toward, vehicle=vehicle)
    stopped = False
    if state.fence_local is not None:
        state, course, fence_events = _safety_layer(
            state, course, planned=planned, t=t, wind_toward_rad=wind_toward, vehicle=vehicle
        )
        events += fence_events
        stopped = state.mode == Mode.HOLD  # no safe course: the layer stopped short
    return Arbitration(state, course, guidance_out, guidance_state, plan_request, events, stopped)


def _traffic_layer(
    state: VehicleState, course_rad: float, *, t: float, wind_toward_rad: float, vehicle: VehicleParams
) -> tuple[VehicleState, float, list[Event]]:
    """The rules' course and the safety layer's check against the vessels (autopilot.colregs,
    autopilot.traffic_guard): standing on, the course held when the encounter began (rule 17(a)(i)), while it
    is sailable; then every course is checked over FENCE_LOOK_S against each vessel not stood on for, kept
    AIS_CLOSE_M off."""
    events: list[Event] = []
    estimate = state.estimate
    wind_from = wind_toward_rad + math.pi
    no_go = vehicle.nav_no_go_rad if estimate.true_wind_xy_m_s is not None else 0.0
    held = held_course(state.encounters)
    if held is not None and abs(math.remainder(held - wind_from, 2 * math.pi)) >= no_go:
        course_rad = held
    own = own_ship(state)
    close_m = min(vehicle.ais_close_m, vehicle.ais_pass_m)
    movers = movers_for_plan(state.encounters, state.traffic, own, t_s=t, vehicle=vehicle, close_only=True)
    verdict = check_traffic(
        motion=mean_motion(estimate),
        course_rad=course_rad,
        movers=movers,
        wind_from_rad=wind_from,
        no_go_rad=no_go,
        limits=SafetyLimits(
            margin_m=close_m, horizon_s=vehicle.fence_lookahead_s, turn_radius_m=vehicle.safe_turn_radius_m
        ),
    )
    if verdict.changed:
        if state.traffic_guard_s is None:
            events.append(Event(M.MAV_SEVERITY_WARNING, f"Traffic guard: steering clear of {verdict.mmsi}"))
        state = dataclasses.replace(state, traffic_guard_s=t)
        return state, verdict.course_rad, events
    if state.traffic_guard_s is not None and t - state.traffic_guard_s >= FENCE_GUARD_CLEAR_S:
        events.append(Event(M.MAV_SEVERITY_INFO, "Traffic guard: clear"))
        state = dataclasses.replace(state, traffic_guard_s=None)
    return state, course_rad, events


def _safety_layer(
    state: VehicleState, course_rad: float, *, planned: bool, t: float, wind_toward_rad: float, vehicle: VehicleParams
) -> tuple[VehicleState, float, list[Event]]:
    """Every commanded course through the safety layer (autopilot.safety): a plan's with the planners'
    tighter margin (SAFE_MARGIN_M), over what is left of its present interval while its path is clear, else
    (a stale plan) over FENCE_LOOK_S; any other (the baseline's, GUIDED's) with FENCE_MARGIN over
    FENCE_LOOK_S. -> (state, the course to steer, events). Where no safe course exists (or the layer cannot
    judge one), the vehicle stops short and says so: the state comes back in HOLD."""
    assert state.fence_local is not None
    estimate = state.estimate
    margin_m, horizon_s = vehicle.fence_margin_m, vehicle.fence_lookahead_s
    plan = state.plan if planned else None
    if plan is not None:
        margin_m = vehicle.safe_margin_m
        # A plan is judged by its path (clear by SAFE_MARGIN_M from the boat on: not stale, not made for
        # another fence), and its present course over what is left of its interval; its later courses are
        # not replayed by the clock from where the boat is: a boat behind its plan would turn too early
        # (measured: the layer took over a clear plan 10 m before the paper's obstacle and led it to 1.9 m).
        elapsed = t - state.plan_t_s
        index = plan.interval_at(elapsed)
        ahead = np.vstack([estimate.position_xy_m, plan.xy_m[index + 1 :]])
        if clearance_along_table(ahead, fence_table(state.fence_local)) >= vehicle.safe_margin_m:
            horizon_s = max(PLAN_CHECK_MIN_S, float(plan.t_s[min(index + 1, len(plan.t_s) - 1)]) - elapsed)
    verdict = check_course(
        motion=mean_motion(estimate),
        course_rad=course_rad,
        zones=fence_zones(state.fence_local),
        wind_from_rad=wind_toward_rad + math.pi,
        # No wind estimate yet: no no-go zone either (a made-up wind would rule out courses for nothing).
        no_go_rad=vehicle.nav_no_go_rad if estimate.true_wind_xy_m_s is not None else 0.0,
        limits=SafetyLimits(margin_m=margin_m, horizon_s=horizon_s, turn_radius_m=vehicle.safe_turn_radius_m),
        held_course_rad=state.course_ref_rad if state.fence_guard_s is not None else None,
    )
    course, events = verdict.course_rad, []
    if verdict.guard in (Guard.NO_SAFE_COURSE, Guard.REFUSED):
        why = "no safe course" if verdict.guard == Guard.NO_SAFE_COURSE else f"cannot judge ({verdict.reason})"
        events.append(Event(M.MAV_SEVERITY_CRITICAL, f"Fence guard: {why}, holding"))
        return dataclasses.replace(enter_mode(state, Mode.HOLD), fence_guard_s=t), course, events
    if verdict.changed:
        if state.fence_guard_s is None:
            text = _GUARD_TEXTS.get(verdict.guard, "steering clear of the fence")
            events.append(Event(M.MAV_SEVERITY_WARNING, f"Fence guard: {text}"))
        state = dataclasses.replace(state, fence_guard_s=t)
    elif state.fence_guard_s is not None and t - state.fence_guard_s >= FENCE_GUARD_CLEAR_S:
        events.append(Event(M.MAV_SEVERITY_INFO, "Fence guard: clear"))
        state = dataclasses.replace(state, fence_guard_s=None)
    return state, course, events


_GUARD_TEXTS = {
    Guard.RETURNING: "beyond the fence, steering back",
    Guard.UNAVOIDABLE: "no safe course (holding would drift onto the fence), steering the farthest off",
}
