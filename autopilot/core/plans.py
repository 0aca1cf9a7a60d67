"""The path planner's side of the core: when a plan is due and what it is asked (PlanRequest), the course
a plan gives now, and taking a planner's answer (set_plan), with the warm start it may use (previous_plan)."""

from __future__ import annotations

import dataclasses
import math

from autopilot.colregs import movers_for_plan
from autopilot.core.fence_geometry import fence_obstacles
from autopilot.core.navigator import next_point
from autopilot.core.state import Event, VehicleState
from autopilot.core.traffic_picture import own_ship
from autopilot.envelope import describe_bins
from autopilot.params import EnvelopeUse, Planner, VehicleParams
from autopilot.planner.problem import Plan, PlanRequest
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["due_request", "planned_course", "set_plan", "previous_plan", "same_goal"]

XY = tuple[float, float]
SAME_GOAL_M = 0.5
"""a plan is for the present target when its goal is this close to it"""
TRAFFIC_REPLAN_S = 1.0
"""with vessels to keep clear of, a plan is due at least this often (they move; a plan is a few ms)"""


def same_goal(state: VehicleState, goal_xy: XY) -> bool:
    return state.plan_target_xy is not None and math.dist(state.plan_target_xy, goal_xy) < SAME_GOAL_M


def due_request(state: VehicleState, target_xy: XY, t: float, vehicle: VehicleParams) -> PlanRequest | None:
    """The request for a new plan when one is due now (the planner is not the baseline, there is a wind
    estimate, and there is no plan yet, the target moved, or NAV_REPLAN_S has passed), else None."""
    estimate = state.estimate
    if int(vehicle.nav_planner) == Planner.BASELINE or estimate.true_wind_xy_m_s is None:
        return None
    # Due at once, after NAV_REPLAN_S, or with vessels to keep clear of after TRAFFIC_REPLAN_S (the vessels
    # are worked out only when that decides it, or for the plan: with hundreds tracked they cost a frame's work).
    since = math.inf if state.plan_requested_s is None else t - state.plan_requested_s
    due = not same_goal(state, target_xy) or since >= vehicle.nav_replan_s - 1e-9
    soon = bool(state.traffic.targets) and since >= min(vehicle.nav_replan_s, TRAFFIC_REPLAN_S) - 1e-9
    if not (due or soon):
        return None
    movers = (
        movers_for_plan(state.encounters, state.traffic, own_ship(state), t_s=t, vehicle=vehicle)
        if state.traffic.targets
        else ()
    )
    if not due and not movers:
        return None
    surge, sway = estimate.body_velocity_m_s
    return PlanRequest(
        x_m=estimate.position_xy_m[0],
        y_m=estimate.position_xy_m[1],
        yaw_rad=estimate.yaw_rad,
        surge_m_s=surge,
        sway_m_s=sway,
        wind_xy_m_s=estimate.true_wind_xy_m_s,
        goal_xy_m=target_xy,
        no_go_rad=vehicle.nav_no_go_rad,
        next_goal_xy_m=next_point(state),
        obstacles=fence_obstacles(state),
        movers=movers,
        course_ref_rad=state.course_ref_rad,
        use_envelope=int(vehicle.nav_envelope) != EnvelopeUse.OFF,
        sea_motion_rad_s=state.envelope.motion_rad_s,
        hold_evidence=state.envelope.evidence(),
        hold_limit_rad=vehicle.nav_hold_rms_rad if int(vehicle.nav_envelope) == EnvelopeUse.HELD else math.inf,
    )


def planned_course(state: VehicleState, target_xy: XY, t: float) -> float | None:
    """The course the plan in hand gives now: None without one for this target, or past its end."""
    plan = state.plan
    if plan is None or not same_goal(state, target_xy) or t - state.plan_t_s > plan.t_s[-1]:
        return None
    return plan.course_at(t - state.plan_t_s)


def set_plan(state: VehicleState, plan: Plan, *, t_s: float, target_xy: XY) -> tuple[VehicleState, tuple[Event, ...]]:
    """Take a planner's answer to the request made at t_s. A failed plan keeps the previous one (while it
    lasts); without any, the baseline guidance flies, and the switch is reported once each way."""
    if plan.success:
        events: tuple[Event, ...] = ()
        if state.planner_fallback:
            events += (Event(M.MAV_SEVERITY_INFO, "Planner: plan found, following it"),)
        held = "relaxed" if plan.envelope_relaxed else plan.held_bins
        if held != state.held_bins and held is not None:
            events += (_envelope_event(plan),)
        return dataclasses.replace(
            state, plan=plan, plan_t_s=t_s, plan_target_xy=target_xy, planner_fallback=False, held_bins=held
        ), events
    if state.planner_fallback:
        return state, ()
    return (
        dataclasses.replace(state, planner_fallback=True),
        (
            Event(
                M.MAV_SEVERITY_WARNING,
                f"Planner: no feasible plan ({plan.status}); keeping the last plan, then baseline guidance",
            ),
        ),
    )


def _envelope_event(plan: Plan) -> Event:
    """What the helm envelope the plan keeps to is, in true wind angles a sailor reads."""
    if plan.envelope_relaxed:
        return Event(
            M.MAV_SEVERITY_WARNING,
            "Planner: no course the helm holds in this sea leads to the goal; planning with the whole polar",
        )
    assert plan.held_bins is not None
    return Event(M.MAV_SEVERITY_INFO, f"Planner: helm holds TWA {describe_bins(plan.held_bins)} in this sea")


def previous_plan(state: VehicleState, goal_xy: XY) -> tuple[float, Plan] | None:
    """The plan to warm-start from: only one made for the same goal (another goal's plan is a trap)."""
    if state.plan is None or not same_goal(state, goal_xy):
        return None
    return state.plan_t_s, state.plan
