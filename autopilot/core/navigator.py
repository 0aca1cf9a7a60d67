"""The navigator: where the current mode steers (AUTO's mission items, RTL, GUIDED, LOITER), and the
mission's progress (waypoints reached, passed abeam, held at, the mission completed)."""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

from autopilot.core.requests import enter_mode, set_speed_cap
from autopilot.core.state import Event, VehicleState, replace_state
from autopilot.guidance import GuidanceState
from autopilot.mission import DO_COMMANDS, POSITIONLESS_COMMANDS
from autopilot.params import ParameterTable
from sailcommon.gcslink import Mode, first_sailed_seq
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["Navigation", "navigate", "next_point"]

XY = tuple[float, float]


class Navigation(NamedTuple):
    """What the current mode steers for (navigate)."""

    state: VehicleState
    target_xy: XY | None
    """None: nothing to steer for (no position yet, or no target): the safe state"""
    start_xy: XY | None
    """the leg's start (the line the guidance keeps to): set whenever target_xy is"""
    events: list[Event]
    reached: list[int]
    """mission sequence numbers reached in this frame"""


def navigate(state: VehicleState, t: float, params: ParameterTable) -> Navigation:
    """Where the current mode steers (Navigation)."""
    events: list[Event] = []
    reached: list[int] = []
    estimate = state.estimate
    if estimate.origin is None:
        return Navigation(state, None, None, events, reached)
    position = estimate.position_xy_m
    accept_default = params.vehicle.nav_acceptance_m

    if state.mode == Mode.LOITER or (state.mode == Mode.AUTO and state.mission_complete):
        state, target, start = _loiter_target(state, params)
        return Navigation(state, target, start, events, reached)

    if state.mode in (Mode.RTL, Mode.GUIDED):
        if state.mode == Mode.RTL:
            target = state.home_xy or (0.0, 0.0)
        elif state.guided_target_deg is None:
            return navigate(enter_mode(state, Mode.LOITER), t, params)
        else:
            target = _local(state, *state.guided_target_deg)
        start = state.leg_start_xy or position
        state = _on_leg(state, state.current_seq, start)
        if math.hypot(target[0] - position[0], target[1] - position[1]) < accept_default:
            events.append(Event(M.MAV_SEVERITY_INFO, f"{state.mode.name}: arrived, loitering"))
            state = dataclasses.replace(enter_mode(state, Mode.LOITER), loiter_center_xy=target)
            state, target, start = _loiter_target(state, params)
        return Navigation(state, target, start, events, reached)

    # AUTO
    mission = state.mission
    seq = state.current_seq
    while seq < len(mission):
        item = mission[seq]
        if item.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            events.append(Event(M.MAV_SEVERITY_INFO, f"Mission: item {seq} return to launch"))
            state = dataclasses.replace(enter_mode(state, Mode.RTL), current_seq=seq)
            return navigate(state, t, params)._replace(events=events, reached=reached)
        if item.command == M.MAV_CMD_DO_CHANGE_SPEED:
            state, _, words = set_speed_cap(state, item.param1, item.param2)  # (validated at the upload)
            events.append(Event(M.MAV_SEVERITY_INFO, f"Mission: item {seq} {words}"))
            seq += 1
            state = dataclasses.replace(state, current_seq=seq)
            continue
        target = _local(state, item.lat_deg, item.lon_deg)
        if item.command == M.MAV_CMD_NAV_LOITER_UNLIM:
            state = dataclasses.replace(state, loiter_center_xy=target, current_seq=seq)
            state, loiter_target, start = _loiter_target(state, params)
            return Navigation(state, loiter_target, start, events, reached)
        start = state.leg_start_xy or _previous_point(state, seq) or position
        radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else accept_default
        distance = math.hypot(target[0] - position[0], target[1] - position[1])
        if state.hold_until_s is not None:
            if t < state.hold_until_s:
                state = dataclasses.replace(state, loiter_center_xy=target, current_seq=seq)
                state, loiter_target, start = _loiter_target(state, params)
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
            state = dataclasses.replace(state, current_seq=seq, leg_start_xy=target)
            continue
        state = _on_leg(state, seq, start)
        return Navigation(state, target, start, events, reached)
    # Past the last item: done, loiter at the last waypoint.
    first = first_sailed_seq(mission)
    last = next((i for i in reversed(mission[first:]) if i.command not in POSITIONLESS_COMMANDS), None)
    center = _local(state, last.lat_deg, last.lon_deg) if last else position
    events.append(Event(M.MAV_SEVERITY_INFO, "Mission complete, loitering"))
    state = dataclasses.replace(
        state, mission_complete=True, current_seq=max(first, len(mission) - 1), loiter_center_xy=center
    )
    state, target, start = _loiter_target(state, params)
    return Navigation(state, target, start, events, reached)


def _on_leg(state: VehicleState, seq: int, start: XY) -> VehicleState:
    # Most frames sail on the same leg: the state is copied only when the leg changes.
    if seq == state.current_seq and start == state.leg_start_xy:
        return state
    return replace_state(state, current_seq=seq, leg_start_xy=start)


def _loiter_target(state: VehicleState, params: ParameterTable) -> tuple[VehicleState, XY, XY]:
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
    if center != state.loiter_center_xy or leg != state.loiter_leg:
        state = dataclasses.replace(state, loiter_center_xy=center, loiter_leg=leg)
    return state, target, start


def _local(state: VehicleState, lat_deg: float, lon_deg: float) -> XY:
    origin = state.estimate.origin
    if origin is None:  # never: there is no navigation target without an origin (see navigate)
        raise ValueError("no local frame yet: the estimate has no origin")
    east, north, _ = origin.to_local(lat_deg, lon_deg, 0.0)
    return east, north


def _passed(position: XY, start: XY, target: XY) -> bool:
    """Past the line through the target square to the leg start -> target (ArduPilot's location_passed_point);
    a leg shorter than 1 m has no direction, so no line."""
    leg_x, leg_y = target[0] - start[0], target[1] - start[1]
    if math.hypot(leg_x, leg_y) < 1.0:
        return False
    return (position[0] - target[0]) * leg_x + (position[1] - target[1]) * leg_y > 0.0


def next_point(state: VehicleState) -> XY | None:
    """Where the boat goes after the waypoint it sails for in AUTO (None: it stops or loiters there)."""
    mission, seq = state.mission, state.current_seq
    if state.mode != Mode.AUTO or state.mission_complete or state.hold_until_s is not None or seq >= len(mission):
        return None
    item = mission[seq]
    if item.command != M.MAV_CMD_NAV_WAYPOINT or (math.isfinite(item.param1) and item.param1 > 0):
        return None  # a hold time: the boat loiters at it first
    for following in mission[seq + 1 :]:
        if following.command in DO_COMMANDS:
            continue
        if following.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return state.home_xy or (0.0, 0.0)
        return (
            _local(state, following.lat_deg, following.lon_deg) if following.command == M.MAV_CMD_NAV_WAYPOINT else None
        )
    return None


def _previous_point(state: VehicleState, seq: int) -> XY | None:
    for item in reversed(state.mission[first_sailed_seq(state.mission) : seq]):
        if item.command not in POSITIONLESS_COMMANDS:
            return _local(state, item.lat_deg, item.lon_deg)
    return None
