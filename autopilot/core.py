"""The vehicle's core: modes, arming, mission progress, guidance, control, failsafes.

A pure step function of (vehicle state, one sensor frame, parameters, link
status) -> (vehicle state, actuator commands and events), and pure request
handlers for what a ground station asks (arm, mode, mission, fence, target).
It runs on sensor time only. The MAVLink process (`autopilot.process`) is a
thin shell around it, and the same core runs in one process with the model
for fast tests and batch runs.

Modes (ArduPilot Rover numbers, so MAVProxy and QGroundControl name them):
HOLD 4 (sail eased, rudder centred), LOITER 5 (sail a short reach back and
forth across the wind around a point: a sailboat cannot stop), AUTO 10 (fly
the mission), RTL 11 (back to the launch point, then loiter), GUIDED 15 (go
to the point sent by the ground station, then loiter).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from typing import NamedTuple

import numpy as np

from autopilot.control.heading import (
    HeadingCommand,
    HeadingControllerState,
    HeadingGains,
    update_heading,
)
from autopilot.control.params import ControlParams
from autopilot.control.sail_law import update_sheet
from autopilot.envelope import EnvelopeState, describe_bins, update_envelope
from autopilot.estimation import Estimate, update_attitude, update_gps, update_wind
from autopilot.guidance import GuidanceState, guide
from autopilot.mission import (
    POSITIONLESS_COMMANDS,
    Fence,
    ItemError,
    LocalFence,
    MissionItem,
    fence_from_items,
    validate_mission,
)
from autopilot.params import (
    ArmingCheck,
    EnvelopeUse,
    FenceAction,
    GcsLossAction,
    ParameterTable,
    Planner,
    VehicleParams,
)
from autopilot.planner.problem import (
    CircleObstacle,
    Obstacle,
    Plan,
    PlanRequest,
    WallObstacle,
    capsule_table,
    clearance_along_table,
)
from autopilot.safety import Guard, Motion, SafetyLimits, Zones, check_course
from sailcommon.boat import BoatParams
from sailcommon.gcslink import Mode
from sailcommon.manoeuvres import COMMITTED_RAD, through_bow, wind_side
from sailcommon.mavlink_setup import mavlink
from sailcommon.simlink import ApparentWind, Attitude, GpsFix

__all__ = [
    "Mode",
    "SensorFrame",
    "VehicleState",
    "StepOutput",
    "Event",
    "step",
    "request_arm",
    "request_mode",
    "set_mission",
    "set_fence",
    "commit_plan",
    "set_current",
    "set_guided_target",
    "set_plan",
    "previous_plan",
    "fence_obstacles",
]

M = mavlink


@dataclasses.dataclass(frozen=True, slots=True)
class SensorFrame:
    attitude: Attitude
    gps: GpsFix | None = None
    wind: ApparentWind | None = None

    @property
    def time_s(self) -> float:
        return self.attitude.time_usec * 1e-6


@dataclasses.dataclass(frozen=True, slots=True)
class Event:
    severity: int
    text: str


@dataclasses.dataclass(frozen=True, slots=True)
class VehicleState:
    mode: Mode = Mode.HOLD
    armed: bool = False
    estimate: Estimate = Estimate()
    controller: HeadingControllerState = HeadingControllerState()
    sail_ref_rad: float = math.pi / 2
    next_sail_update_s: float = 0.0
    heading_updated_s: float | None = None
    """sensor time of the last heading-controller update (None: the next frame updates it)"""
    last_frame_s: float | None = None
    mission: tuple[MissionItem, ...] = ()
    fence: Fence = Fence()
    fence_local: LocalFence | None = None
    current_seq: int = 1
    leg_start_xy: tuple[float, float] | None = None
    guidance: GuidanceState = GuidanceState()
    home_xy: tuple[float, float] | None = None
    guided_target_deg: tuple[float, float] | None = None
    loiter_center_xy: tuple[float, float] | None = None
    loiter_leg: int = 1
    hold_until_s: float | None = None
    mission_complete: bool = False
    failsafe: str | None = None
    fence_breach: str | None = None
    gcs_lost: bool = False
    course_ref_rad: float | None = None
    target_xy: tuple[float, float] | None = None
    plan: Plan | None = None
    plan_t_s: float = 0.0
    plan_target_xy: tuple[float, float] | None = None
    plan_requested_s: float | None = None
    planner_fallback: bool = False
    fence_guard_s: float | None = None
    """when the baseline course was last turned away from a fence (None: clear for FENCE_GUARD_CLEAR_S)"""
    course_side: int = 0
    """the side of the wind the commanded course last held (sailcommon.manoeuvres.wind_side; 0: none yet)"""
    committed_course_rad: float | None = None
    """the last commanded course that held a side: a change of side is a tack or a gybe from it"""
    envelope: EnvelopeState = EnvelopeState()
    """the sea's motion and the courses held, measured from the frames (autopilot.envelope)"""
    held_bins: tuple[bool, ...] | str | None = None
    """the helm envelope of the last plan taken, "relaxed" when it used the whole polar (reported on change)"""


@dataclasses.dataclass(frozen=True, slots=True)
class StepOutput:
    rudder_rad: float
    sail_rad: float
    events: tuple[Event, ...] = ()
    reached_seq: tuple[int, ...] = ()
    distance_m: float = 0.0
    bearing_rad: float = 0.0
    cross_track_m: float = 0.0
    plan_request: PlanRequest | None = None
    """set when the planner should produce a new plan now (give it to set_plan)"""


# -- requests from the ground station ---------------------------------------------


def prearm_failures(state: VehicleState, params: ParameterTable, *, mode: Mode | None = None) -> list[str]:
    """The failed pre-arm checks that ARMING_CHECK enables (1: all; else its ArduPilot bits)."""
    estimate, now = state.estimate, state.last_frame_s
    enabled = int(params.vehicle.arming_check)

    def checked(bit: int) -> bool:
        return bool(enabled & (ArmingCheck.ALL | bit))

    problems = []
    gps_stale = (
        now is None or estimate.gps_time_s is None or now - estimate.gps_time_s > params.vehicle.fs_gps_timeout_s
    )
    if checked(ArmingCheck.GPS) and gps_stale:
        problems.append("no GPS fix")
    wind_stale = (
        now is None or estimate.wind_time_s is None or now - estimate.wind_time_s > params.vehicle.fs_wind_timeout_s
    )
    if checked(ArmingCheck.WIND) and wind_stale:
        problems.append("wind sensor not alive")
    if checked(ArmingCheck.MISSION) and (mode or state.mode) == Mode.AUTO and not _nav_items(state.mission):
        problems.append("AUTO needs a mission with at least one waypoint")
    if checked(ArmingCheck.FENCE) and state.fence_breach:
        problems.append(f"fence breached ({state.fence_breach})")
    return problems


def request_arm(
    state: VehicleState, *, arm: bool, force: bool, params: ParameterTable
) -> tuple[VehicleState, int, str]:
    """(state, MAV_RESULT, text). Pre-arm checks refuse with the reason; force (21196) skips them."""
    if not arm:
        return dataclasses.replace(state, armed=False), M.MAV_RESULT_ACCEPTED, "Disarmed"
    if state.armed:
        return state, M.MAV_RESULT_ACCEPTED, "Already armed"
    problems = [] if force else prearm_failures(state, params)
    if problems:
        return state, M.MAV_RESULT_DENIED, "PreArm: " + "; ".join(problems)
    home = state.estimate.position_xy_m if state.estimate.gps_time_s is not None else (0.0, 0.0)
    armed = dataclasses.replace(
        state,
        armed=True,
        home_xy=home,
        controller=HeadingControllerState(),
        heading_updated_s=None,
        mission_complete=False,
    )
    armed = _enter_mode(armed, armed.mode)
    return armed, M.MAV_RESULT_ACCEPTED, "Armed"


def request_mode(state: VehicleState, mode: int, params: ParameterTable) -> tuple[VehicleState, int, str]:
    try:
        new_mode = Mode(mode)
    except ValueError:
        return state, M.MAV_RESULT_UNSUPPORTED, f"Mode {mode} is not supported (HOLD, LOITER, AUTO, RTL, GUIDED)"
    if new_mode == Mode.AUTO and not _nav_items(state.mission):
        return state, M.MAV_RESULT_DENIED, "AUTO needs a mission with at least one waypoint"
    return _enter_mode(state, new_mode), M.MAV_RESULT_ACCEPTED, f"Mode {new_mode.name}"


def set_mission(state: VehicleState, items: tuple[MissionItem, ...]) -> VehicleState:
    return dataclasses.replace(
        state,
        mission=items,
        current_seq=1,
        mission_complete=False,
        leg_start_xy=None,
        guidance=GuidanceState(),
        hold_until_s=None,
    )


def set_fence(state: VehicleState, fence: Fence) -> VehicleState:
    return dataclasses.replace(state, fence=fence, fence_local=None, fence_breach=None)


def commit_plan(
    state: VehicleState, mission_type: int, items: tuple[MissionItem, ...], params: ParameterTable
) -> tuple[VehicleState, int, str]:
    """A complete uploaded mission or fence, checked against the other one; -> (state, MAV_MISSION_RESULT,
    text). A rejected plan leaves the state (and the last good plan) as it was."""
    origin = state.estimate.origin
    try:
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            fence = fence_from_items(items)
            validate_mission(state.mission, fence, origin)
        else:
            fence = state.fence
            validate_mission(items, fence, origin)
    except ItemError as err:
        return state, err.result, f"Plan rejected: {err}"
    if mission_type == M.MAV_MISSION_TYPE_FENCE:
        return set_fence(state, fence), M.MAV_MISSION_ACCEPTED, f"Fence of {len(items)} items stored"
    state = set_mission(state, items)
    if state.mode == Mode.AUTO and not items[1:]:
        state = request_mode(state, Mode.HOLD, params)[0]
    return state, M.MAV_MISSION_ACCEPTED, f"Mission of {len(items)} items stored"


def set_current(state: VehicleState, seq: int) -> tuple[VehicleState, bool]:
    if not 1 <= seq < len(state.mission):
        return state, False
    return dataclasses.replace(
        state, current_seq=seq, mission_complete=False, leg_start_xy=None, guidance=GuidanceState(), hold_until_s=None
    ), True


def set_guided_target(state: VehicleState, lat_deg: float, lon_deg: float) -> tuple[VehicleState, int, str]:
    if not (math.isfinite(lat_deg) and math.isfinite(lon_deg) and -90 <= lat_deg <= 90 and -180 <= lon_deg <= 180):
        return state, M.MAV_RESULT_DENIED, f"Guided target {lat_deg!r}, {lon_deg!r} is not a position"
    if state.estimate.origin is not None and state.fence.breached_by(lat_deg, lon_deg, state.estimate.origin):
        return state, M.MAV_RESULT_DENIED, "Guided target is outside the fence"
    moved = dataclasses.replace(
        state, guided_target_deg=(lat_deg, lon_deg), leg_start_xy=None, guidance=GuidanceState()
    )
    return _enter_mode(moved, Mode.GUIDED), M.MAV_RESULT_ACCEPTED, "Guided target set"


def _nav_items(mission: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
    return mission[1:]


def _enter_mode(state: VehicleState, mode: Mode) -> VehicleState:
    # LOITER circles the point where it began; the other modes set their own centre when they loiter.
    return dataclasses.replace(
        state,
        mode=mode,
        leg_start_xy=None,
        guidance=GuidanceState(),
        loiter_center_xy=state.estimate.position_xy_m if mode == Mode.LOITER else None,
        mission_complete=False if mode == Mode.AUTO else state.mission_complete,
    )


# -- the step -------------------------------------------------------------------------------


def step(
    state: VehicleState,
    frame: SensorFrame,
    *,
    params: ParameterTable,
    gains: HeadingGains,
    boat: BoatParams,
    gcs_lost: bool = False,
) -> tuple[VehicleState, StepOutput]:
    vehicle, control = params.vehicle, params.control
    events: list[Event] = []
    reached: list[int] = []
    t = frame.time_s
    dt = 0.0 if state.last_frame_s is None else max(0.0, t - state.last_frame_s)

    estimate = update_attitude(state.estimate, frame.attitude)
    if frame.gps is not None:
        estimate = update_gps(estimate, frame.gps)
    if frame.wind is not None:
        estimate = update_wind(estimate, frame.wind, tau_s=vehicle.wind_filter_tau_s)
    envelope = state.envelope
    if int(vehicle.nav_envelope) != EnvelopeUse.OFF:  # measured while it is used (5 % of a frame's work)
        envelope = update_envelope(
            envelope,
            t_s=t,
            roll_rate_rad_s=frame.attitude.roll_rate_rad_s,
            pitch_rate_rad_s=frame.attitude.pitch_rate_rad_s,
            course_ref_rad=state.course_ref_rad if state.armed and state.mode != Mode.HOLD else None,
            course_rad=math.atan2(estimate.mean_heading_xy[1], estimate.mean_heading_xy[0]) + estimate.mean_leeway_rad,
            wind_from_rad=estimate.true_wind_toward_rad + math.pi if estimate.true_wind_xy_m_s else None,
            velocity_xy_m_s=estimate.mean_velocity_xy_m_s,
        )
    state = dataclasses.replace(state, estimate=estimate, last_frame_s=t, envelope=envelope)

    # Failsafes.
    gps_ok = estimate.gps_time_s is not None and t - estimate.gps_time_s <= vehicle.fs_gps_timeout_s
    if not gps_ok and state.failsafe is None and state.armed:
        state = dataclasses.replace(state, failsafe="GPS lost")
        events.append(Event(M.MAV_SEVERITY_CRITICAL, "Failsafe: GPS lost, holding (sail eased, rudder centred)"))
    elif gps_ok and state.failsafe == "GPS lost":
        state = dataclasses.replace(state, failsafe=None, leg_start_xy=None)
        events.append(Event(M.MAV_SEVERITY_INFO, f"GPS back: resuming {state.mode.name}"))
    if gcs_lost != state.gcs_lost:
        state = dataclasses.replace(state, gcs_lost=gcs_lost)
        if gcs_lost:
            action = int(vehicle.fs_gcs_action)
            text = {GcsLossAction.CONTINUE: "continuing", GcsLossAction.RTL: "RTL", GcsLossAction.HOLD: "HOLD"}[action]
            events.append(Event(M.MAV_SEVERITY_WARNING, f"Failsafe: ground station lost, {text}"))
            if state.armed and action == GcsLossAction.RTL:
                state = _enter_mode(state, Mode.RTL)
            elif state.armed and action == GcsLossAction.HOLD:
                state = _enter_mode(state, Mode.HOLD)
        else:
            events.append(Event(M.MAV_SEVERITY_INFO, "Ground station back"))
    if gps_ok and estimate.origin is not None and not state.fence.empty:
        fence_local = state.fence_local
        if fence_local is None:
            fence_local = state.fence.localized(estimate.origin)
            state = dataclasses.replace(state, fence_local=fence_local)
        breach = fence_local.breached_by_xy(*estimate.position_xy_m)
        if breach and not state.fence_breach:
            action = int(vehicle.fence_action)
            events.append(
                Event(
                    M.MAV_SEVERITY_CRITICAL,
                    f"Fence breach: {breach}"
                    + {FenceAction.REPORT: "", FenceAction.RTL: ", RTL", FenceAction.HOLD: ", HOLD"}[action],
                )
            )
            state = dataclasses.replace(state, fence_breach=breach)
            if state.armed and action == FenceAction.RTL and state.mode != Mode.RTL:
                state = _enter_mode(state, Mode.RTL)
            elif state.armed and action == FenceAction.HOLD:
                state = _enter_mode(state, Mode.HOLD)
        elif not breach and state.fence_breach:
            state = dataclasses.replace(state, fence_breach=None)
            events.append(Event(M.MAV_SEVERITY_INFO, "Fence: back inside"))

    if not state.armed or state.mode == Mode.HOLD or state.failsafe:
        return _safe_state(state, control, events, reached)

    # Navigation target for the mode.
    state, target, start, nav_events, nav_reached = _navigate(state, t, params)
    events.extend(nav_events)
    reached.extend(nav_reached)
    if target is None or start is None:  # (a target always comes with its leg's start)
        return _safe_state(state, control, events, reached)

    wind_toward = estimate.true_wind_toward_rad if estimate.true_wind_xy_m_s else 0.0
    guidance_out, guidance_state = guide(
        state.guidance,
        position_xy_m=estimate.position_xy_m,
        start_xy_m=start,
        target_xy_m=target,
        wind_toward_rad=wind_toward,
        heading_rad=estimate.yaw_rad,
        t_s=t,
        params=vehicle,
    )
    course = guidance_out.course_rad
    plan_request = None
    if int(vehicle.nav_planner) != Planner.BASELINE and estimate.true_wind_xy_m_s is not None:
        same_target = state.plan_target_xy is not None and math.dist(state.plan_target_xy, target) < 0.5
        due = (
            state.plan_requested_s is None
            or not same_target
            or t - state.plan_requested_s >= vehicle.nav_replan_s - 1e-9
        )
        if due:
            surge, sway = estimate.body_velocity_m_s
            plan_request = PlanRequest(
                x_m=estimate.position_xy_m[0],
                y_m=estimate.position_xy_m[1],
                yaw_rad=estimate.yaw_rad,
                surge_m_s=surge,
                sway_m_s=sway,
                wind_xy_m_s=estimate.true_wind_xy_m_s,
                goal_xy_m=target,
                no_go_rad=vehicle.nav_no_go_rad,
                next_goal_xy_m=_next_point(state),
                obstacles=fence_obstacles(state),
                course_ref_rad=state.course_ref_rad,
                use_envelope=int(vehicle.nav_envelope) != EnvelopeUse.OFF,
                sea_motion_rad_s=state.envelope.motion_rad_s,
                hold_evidence=state.envelope.evidence(),
                hold_limit_rad=vehicle.nav_hold_rms_rad if int(vehicle.nav_envelope) == EnvelopeUse.HELD else math.inf,
            )
            state = dataclasses.replace(state, plan_requested_s=t)
        plan = state.plan
        planned = plan is not None and same_target and t - state.plan_t_s <= plan.t_s[-1]
        if planned and plan is not None:  # (planned implies a plan; the test narrows its type)
            course = plan.course_at(t - state.plan_t_s)
    else:
        planned = False
    if state.fence_local is not None:
        state, course, guard_events = _safety_layer(
            state, course, planned=planned, t=t, wind_toward_rad=wind_toward, vehicle=vehicle
        )
        events.extend(guard_events)
        if state.mode == Mode.HOLD:  # no safe course: the layer stopped short (HOLD's safe state from now)
            return _safe_state(state, control, events, reached)
    state, manoeuvre = _announced_manoeuvre(state, course, estimate)
    if manoeuvre is not None:
        events.append(Event(M.MAV_SEVERITY_INFO, manoeuvre))

    # The heading loop runs every CTL_PERIOD_S of sensor time; between its updates the rudder holds.
    heading_due = state.heading_updated_s is None or t >= state.heading_updated_s + control.heading_period_s - 1e-9
    heading_dt = dt if state.heading_updated_s is None else max(0.0, t - state.heading_updated_s)
    command = (
        update_heading(
            state.controller,
            heading_ref_rad=course,
            heading_rad=estimate.yaw_rad,
            yaw_rate_rad_s=estimate.yaw_rate_rad_s,
            speed_m_s=estimate.speed_m_s,
            roll_rad=estimate.roll_rad,
            drift_rad=estimate.drift_rad,
            dt_s=heading_dt,
            gains=gains,
            params=control,
            apparent_wind_angle_rad=estimate.apparent_wind_angle_rad if estimate.wind_time_s is not None else math.nan,
        )
        if heading_due
        else HeadingCommand(
            state.controller.rudder_ref_rad, state.controller, valid=True, saturated=False, heading_error_rad=math.nan
        )
    )
    sail, next_sail = state.sail_ref_rad, state.next_sail_update_s
    if estimate.wind_time_s is not None:
        sheet = update_sheet(
            sail,
            next_sail,
            t_s=t,
            apparent_wind_angle_rad=estimate.apparent_wind_angle_rad,
            apparent_wind_speed_m_s=estimate.apparent_wind_speed_m_s,
            sail_stretching=boat.sail_stretching,
            params=control,
            relief_rad=command.state.sail_relief_rad,
        )
        sail, next_sail = sheet.sail_ref_rad, sheet.next_update_s
    state = dataclasses.replace(
        state,
        controller=command.state,
        heading_updated_s=t if heading_due else state.heading_updated_s,
        guidance=guidance_state,
        sail_ref_rad=sail,
        next_sail_update_s=next_sail,
        course_ref_rad=course,
        target_xy=target,
    )
    return state, StepOutput(
        rudder_rad=command.rudder_ref_rad,
        sail_rad=sail,
        events=tuple(events),
        reached_seq=tuple(reached),
        distance_m=guidance_out.distance_m,
        bearing_rad=guidance_out.bearing_rad,
        cross_track_m=guidance_out.cross_track_m,
        plan_request=plan_request,
    )


def _safe_state(
    state: VehicleState, control: ControlParams, events: list[Event], reached: list[int]
) -> tuple[VehicleState, StepOutput]:
    """The safe state (disarmed, HOLD, a failsafe, nowhere to go, no safe course): sail eased, rudder
    centred, no course commanded."""
    return (
        dataclasses.replace(state, course_ref_rad=None, target_xy=None, course_side=0),
        StepOutput(rudder_rad=0.0, sail_rad=control.sail_max_rad, events=tuple(events), reached_seq=tuple(reached)),
    )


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
        if clearance_along_table(ahead, _table_of(state.fence_local)) >= vehicle.safe_margin_m:
            horizon_s = max(PLAN_CHECK_MIN_S, float(plan.t_s[min(index + 1, len(plan.t_s) - 1)]) - elapsed)
    verdict = check_course(
        motion=Motion(  # the mean motion: in waves the instantaneous track swings with the orbital motion
            position_xy_m=estimate.position_xy_m,
            heading_rad=estimate.yaw_rad,
            speed_m_s=math.hypot(*estimate.mean_velocity_xy_m_s),
            leeway_rad=estimate.mean_leeway_rad,
        ),
        course_rad=course_rad,
        zones=_zones_of(state.fence_local),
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
        return dataclasses.replace(_enter_mode(state, Mode.HOLD), fence_guard_s=t), course, events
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


@functools.lru_cache(maxsize=4)
def _zones_of(local: LocalFence) -> Zones:
    return Zones.of(circles=local.circles, polygons=local.polygons)


def _announced_manoeuvre(state: VehicleState, course_rad: float, estimate: Estimate) -> tuple[VehicleState, str | None]:
    """ "Tack" or "Gybe" when the commanded course, whatever guidance made it, takes the other side of the
    wind (committed: COMMITTED_RAD off head to wind and dead downwind), as the results count the boat's."""
    if estimate.true_wind_xy_m_s is None:
        return state, None
    wind_from = estimate.true_wind_toward_rad + math.pi
    side = wind_side(course_rad, wind_from, committed_rad=COMMITTED_RAD)
    if side == 0:
        return state, None
    before_side, before_course = state.course_side, state.committed_course_rad
    if not before_side:
        # No course commanded yet: the boat's own heading is the side it is on (as the results count it),
        # so a first course across the wind is announced as the tack or gybe it is.
        before_side = wind_side(estimate.yaw_rad, wind_from, committed_rad=COMMITTED_RAD)
        before_course = estimate.yaw_rad
    manoeuvre = None
    if before_side and side != before_side and before_course is not None:
        manoeuvre = "Tack" if through_bow(before_course, course_rad, wind_from) else "Gybe"
    return dataclasses.replace(state, course_side=side, committed_course_rad=course_rad), manoeuvre


def set_plan(
    state: VehicleState, plan: Plan, *, t_s: float, target_xy: tuple[float, float]
) -> tuple[VehicleState, tuple[Event, ...]]:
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


def previous_plan(state: VehicleState, goal_xy: tuple[float, float]) -> tuple[float, Plan] | None:
    """The plan to warm-start from: only one made for the same goal (another goal's plan is a trap)."""
    if state.plan is None or state.plan_target_xy is None or math.dist(state.plan_target_xy, goal_xy) >= 0.5:
        return None
    return state.plan_t_s, state.plan


FENCE_GUARD_CLEAR_S = 10.0
"""the guard reports "clear" once it has not been needed for this long (noise would make it chatter)"""
PLAN_CHECK_MIN_S = 3.0
"""a plan's present course is checked at least this far ahead, however soon its interval ends"""
INCLUSION_CIRCLE_SIDES = 16
"""an inclusion circle is kept by the walls of its inscribed polygon (conservative by 2 % of its radius)"""


def fence_obstacles(state: VehicleState) -> tuple[Obstacle, ...]:
    """The fence as planner obstacles: exclusion circles as circles, every polygon edge (inclusion or
    exclusion) as a wall, inclusion circles by the walls of their inscribed polygon. The boat starts on
    the allowed side of each wall and a plan never comes within the margin of one, so it stays there."""
    return () if state.fence_local is None else _obstacles_of(state.fence_local)


@functools.lru_cache(maxsize=4)
def _table_of(local: LocalFence) -> np.ndarray:
    return capsule_table(_obstacles_of(local))


@functools.lru_cache(maxsize=4)
def _obstacles_of(local: LocalFence) -> tuple[Obstacle, ...]:
    # The fence changes only on upload, the guard asks at every control step: build the walls once.
    obstacles: list[Obstacle] = []
    for x, y, radius, inclusion in local.circles:
        if not inclusion:
            obstacles.append(CircleObstacle(x, y, radius))
            continue
        angles = np.linspace(0.0, 2 * math.pi, INCLUSION_CIRCLE_SIDES + 1)
        corners = [(x + radius * math.cos(a), y + radius * math.sin(a)) for a in angles]
        obstacles.extend(WallObstacle(*a, *b) for a, b in itertools.pairwise(corners))
    for vertices, _ in local.polygons:
        obstacles.extend(WallObstacle(*vertices[i], *vertices[(i + 1) % len(vertices)]) for i in range(len(vertices)))
    return tuple(obstacles)


def _local(state: VehicleState, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    origin = state.estimate.origin
    if origin is None:  # never: there is no navigation target without an origin (see _navigate)
        raise ValueError("no local frame yet: the estimate has no origin")
    east, north, _ = origin.to_local(lat_deg, lon_deg, 0.0)
    return east, north


def _loiter_target(state: VehicleState, t: float, params: ParameterTable):
    """Reach back and forth across the wind through the loiter centre."""
    center = state.loiter_center_xy or state.estimate.position_xy_m
    toward = state.estimate.true_wind_toward_rad
    ux, uy = -math.sin(toward), math.cos(toward)  # across the wind
    radius = params.vehicle.loiter_radius_m
    leg = state.loiter_leg
    target = (center[0] + leg * radius * ux, center[1] + leg * radius * uy)
    start = (center[0] - leg * radius * ux, center[1] - leg * radius * uy)
    px, py = state.estimate.position_xy_m
    if math.hypot(target[0] - px, target[1] - py) < params.vehicle.nav_acceptance_m:
        leg = -leg
        target, start = start, target
    return dataclasses.replace(state, loiter_center_xy=center, loiter_leg=leg), target, start


class Navigation(NamedTuple):
    """What the current mode steers for (core._navigate)."""

    state: VehicleState
    target_xy: tuple[float, float] | None
    """None: nothing to steer for (no position yet, or no target): the safe state"""
    start_xy: tuple[float, float] | None
    """the leg's start (the line the guidance keeps to): set whenever target_xy is"""
    events: list[Event]
    reached: list[int]
    """mission sequence numbers reached in this frame"""


def _navigate(state: VehicleState, t: float, params: ParameterTable) -> Navigation:
    """Where the current mode steers (Navigation)."""
    events: list[Event] = []
    reached: list[int] = []
    estimate = state.estimate
    if estimate.origin is None:
        return Navigation(state, None, None, events, reached)
    position = estimate.position_xy_m
    accept_default = params.vehicle.nav_acceptance_m

    if state.mode == Mode.LOITER or (state.mode == Mode.AUTO and state.mission_complete):
        state, target, start = _loiter_target(state, t, params)
        return Navigation(state, target, start, events, reached)

    if state.mode in (Mode.RTL, Mode.GUIDED):
        if state.mode == Mode.RTL:
            target = state.home_xy or (0.0, 0.0)
        elif state.guided_target_deg is None:
            return _navigate(_enter_mode(state, Mode.LOITER), t, params)
        else:
            target = _local(state, *state.guided_target_deg)
        start = state.leg_start_xy or position
        state = dataclasses.replace(state, leg_start_xy=start)
        if math.hypot(target[0] - position[0], target[1] - position[1]) < accept_default:
            events.append(Event(M.MAV_SEVERITY_INFO, f"{state.mode.name}: arrived, loitering"))
            state = dataclasses.replace(_enter_mode(state, Mode.LOITER), loiter_center_xy=target)
            state, target, start = _loiter_target(state, t, params)
        return Navigation(state, target, start, events, reached)

    # AUTO
    mission = state.mission
    seq = state.current_seq
    while seq < len(mission):
        item = mission[seq]
        if item.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            events.append(Event(M.MAV_SEVERITY_INFO, f"Mission: item {seq} return to launch"))
            state = dataclasses.replace(_enter_mode(state, Mode.RTL), current_seq=seq)
            return _navigate(state, t, params)._replace(events=events, reached=reached)
        target = _local(state, item.lat_deg, item.lon_deg)
        if item.command == M.MAV_CMD_NAV_LOITER_UNLIM:
            state = dataclasses.replace(state, loiter_center_xy=target, current_seq=seq)
            state, loiter_target, start = _loiter_target(state, t, params)
            return Navigation(state, loiter_target, start, events, reached)
        start = state.leg_start_xy or _previous_point(state, seq) or position
        radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else accept_default
        distance = math.hypot(target[0] - position[0], target[1] - position[1])
        if state.hold_until_s is not None:
            if t < state.hold_until_s:
                state = dataclasses.replace(state, loiter_center_xy=target, current_seq=seq)
                state, loiter_target, start = _loiter_target(state, t, params)
                return Navigation(state, loiter_target, start, events, reached)
            state = dataclasses.replace(state, hold_until_s=None, leg_start_xy=target, guidance=GuidanceState())
            seq += 1
            state = dataclasses.replace(state, current_seq=seq)
            continue
        passed = distance < params.vehicle.nav_pass_m and _passed(position, start, target)
        if distance < radius or passed:
            reached.append(seq)
            how = " (passed abeam)" if distance >= radius else ""
            events.append(Event(M.MAV_SEVERITY_INFO, f"Reached waypoint #{seq} dist {distance:.1f} m{how}"))
            hold = item.param1 if math.isfinite(item.param1) else 0.0
            if hold > 0:
                state = dataclasses.replace(state, hold_until_s=t + hold, current_seq=seq)
                continue
            seq += 1
            state = dataclasses.replace(state, current_seq=seq, leg_start_xy=target, guidance=state.guidance)
            continue
        state = dataclasses.replace(state, current_seq=seq, leg_start_xy=start)
        return Navigation(state, target, start, events, reached)
    # Past the last item: done, loiter at the last waypoint.
    last = next((i for i in reversed(mission[1:]) if i.command not in POSITIONLESS_COMMANDS), None)
    center = _local(state, last.lat_deg, last.lon_deg) if last else position
    events.append(Event(M.MAV_SEVERITY_INFO, "Mission complete, loitering"))
    state = dataclasses.replace(
        state, mission_complete=True, current_seq=max(1, len(mission) - 1), loiter_center_xy=center
    )
    state, target, start = _loiter_target(state, t, params)
    return Navigation(state, target, start, events, reached)


def _passed(position: tuple[float, float], start: tuple[float, float], target: tuple[float, float]) -> bool:
    """Past the line through the target square to the leg start -> target (ArduPilot's location_passed_point);
    a leg shorter than 1 m has no direction, so no line."""
    leg_x, leg_y = target[0] - start[0], target[1] - start[1]
    if math.hypot(leg_x, leg_y) < 1.0:
        return False
    return (position[0] - target[0]) * leg_x + (position[1] - target[1]) * leg_y > 0.0


def _next_point(state: VehicleState) -> tuple[float, float] | None:
    """Where the boat goes after the waypoint it sails for in AUTO (None: it stops or loiters there)."""
    mission, seq = state.mission, state.current_seq
    if state.mode != Mode.AUTO or state.mission_complete or state.hold_until_s is not None or seq >= len(mission):
        return None
    item = mission[seq]
    if item.command != M.MAV_CMD_NAV_WAYPOINT or (math.isfinite(item.param1) and item.param1 > 0):
        return None  # a hold time: the boat loiters at it first
    for following in mission[seq + 1 :]:
        if following.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return state.home_xy or (0.0, 0.0)
        return (
            _local(state, following.lat_deg, following.lon_deg) if following.command == M.MAV_CMD_NAV_WAYPOINT else None
        )
    return None


def _previous_point(state: VehicleState, seq: int) -> tuple[float, float] | None:
    for item in reversed(state.mission[1:seq]):
        if item.command not in POSITIONLESS_COMMANDS:
            return _local(state, item.lat_deg, item.lon_deg)
    return None
