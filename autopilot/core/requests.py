"""What a ground station asks of the core (arm, mode, mission, fence, current item, guided target): pure
handlers of (state, request, parameters) -> state and the answer."""

from __future__ import annotations

import dataclasses
import math

from autopilot.control.heading import HeadingControllerState
from autopilot.core.state import VehicleState
from autopilot.guidance import GuidanceState
from autopilot.mission import (
    DO_COMMANDS,
    SPEED_DEFAULT,
    SPEED_NO_CHANGE,
    Fence,
    ItemError,
    MissionItem,
    fence_from_items,
    speed_cap_problem,
    validate_mission,
)
from autopilot.params import ArmingCheck, ParameterTable
from sailcommon.gcslink import Mode, first_sailed_seq, sailed_items
from sailcommon.mavlink_setup import mavlink as M

__all__ = [
    "prearm_failures",
    "request_arm",
    "request_mode",
    "set_mission",
    "set_fence",
    "commit_plan",
    "set_current",
    "set_guided_target",
    "set_speed_cap",
    "enter_mode",
    "nav_items",
]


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
    if checked(ArmingCheck.MISSION) and (mode or state.mode) == Mode.AUTO and not nav_items(state.mission):
        problems.append("AUTO needs a mission with at least one waypoint")
    if checked(ArmingCheck.FENCE) and state.fence_breach:
        problems.append(f"fence breached ({state.fence_breach})")
    return problems


def request_arm(
    state: VehicleState, *, arm: bool, force: bool, params: ParameterTable
) -> tuple[VehicleState, int, str]:
    """(state, MAV_RESULT, text). Pre-arm checks refuse with the reason; force (21196) skips them."""
    if not arm:
        return dataclasses.replace(state, armed=False, speed_cap_m_s=None), M.MAV_RESULT_ACCEPTED, "Disarmed"
    if state.armed:
        return state, M.MAV_RESULT_ACCEPTED, "Already armed"
    problems = [] if force else prearm_failures(state, params)
    if problems:
        return state, M.MAV_RESULT_DENIED, "PreArm: " + "; ".join(problems)
    home = state.estimate.position_xy_m if state.estimate.gps_time_s is not None else (0.0, 0.0)
    armed = dataclasses.replace(
        state,
        armed=True,
        flights=state.flights + 1,
        home_xy=home,
        controller=HeadingControllerState(),
        heading_updated_s=None,
        mission_complete=False,
    )
    armed = enter_mode(armed, armed.mode)
    return armed, M.MAV_RESULT_ACCEPTED, "Armed"


def request_mode(state: VehicleState, mode: int, params: ParameterTable) -> tuple[VehicleState, int, str]:
    try:
        new_mode = Mode(mode)
    except ValueError:
        return state, M.MAV_RESULT_UNSUPPORTED, f"Mode {mode} is not supported (HOLD, LOITER, AUTO, RTL, GUIDED)"
    if new_mode == Mode.AUTO and not nav_items(state.mission):
        return state, M.MAV_RESULT_DENIED, "AUTO needs a mission with at least one waypoint"
    return enter_mode(state, new_mode), M.MAV_RESULT_ACCEPTED, f"Mode {new_mode.name}"


def set_mission(state: VehicleState, items: tuple[MissionItem, ...]) -> VehicleState:
    return dataclasses.replace(
        state,
        mission=items,
        current_seq=first_sailed_seq(items),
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
    if state.mode == Mode.AUTO and not nav_items(items):
        state = request_mode(state, Mode.HOLD, params)[0]
    return state, M.MAV_MISSION_ACCEPTED, f"Mission of {len(items)} items stored"


def set_current(state: VehicleState, seq: int) -> tuple[VehicleState, bool]:
    if not first_sailed_seq(state.mission) <= seq < len(state.mission):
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
    return enter_mode(moved, Mode.GUIDED), M.MAV_RESULT_ACCEPTED, "Guided target set"


def set_speed_cap(state: VehicleState, speed_type: float, speed_m_s: float) -> tuple[VehicleState, int, str]:
    """DO_CHANGE_SPEED, as a command or a mission item: cap the boat's speed by depowering the sail (the
    inner loop eases the sheet while the boat is faster). -> (state, MAV_RESULT, text). speed_m_s -1: no
    change; -2: no cap (the sail law's full trim). The cap lasts until changed, the mode changes or the
    boat disarms, as ArduPilot Rover's speed returns to its default on a mode change."""
    problem = speed_cap_problem(speed_type, speed_m_s)
    if problem is not None:
        return state, M.MAV_RESULT_DENIED, f"Change speed: {problem[1]}"
    if speed_m_s == SPEED_NO_CHANGE:
        return state, M.MAV_RESULT_ACCEPTED, "Speed cap unchanged"
    if speed_m_s == SPEED_DEFAULT:
        return dataclasses.replace(state, speed_cap_m_s=None), M.MAV_RESULT_ACCEPTED, "Speed cap off"
    capped = dataclasses.replace(state, speed_cap_m_s=float(speed_m_s))
    return capped, M.MAV_RESULT_ACCEPTED, f"Speed cap {speed_m_s:.2f} m/s (the sail depowers above it)"


def nav_items(mission: tuple[MissionItem, ...]) -> tuple[MissionItem, ...]:
    """The items the boat sails to (after home, if item 0 is one; not the DO_ commands between them)."""
    return tuple(item for item in sailed_items(mission) if item.command not in DO_COMMANDS)


def enter_mode(state: VehicleState, mode: Mode) -> VehicleState:
    # LOITER circles the point where it began; the other modes set their own centre when they loiter.
    return dataclasses.replace(
        state,
        mode=mode,
        speed_cap_m_s=state.speed_cap_m_s if mode == state.mode else None,
        leg_start_xy=None,
        guidance=GuidanceState(),
        loiter_center_xy=state.estimate.position_xy_m if mode == Mode.LOITER else None,
        mission_complete=False if mode == Mode.AUTO else state.mission_complete,
    )
