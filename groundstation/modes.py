"""Flight-mode names by vehicle: ArduPilot's tables (by MAV_TYPE) and PX4's (main and sub mode),
as pymavlink's mavutil defines them, so `mode AUTO` means what MAVProxy means by it."""

from __future__ import annotations

from pymavlink import mavutil

from sailcommon.gcslink import Mode
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["names", "request", "name_of"]


def _ardupilot_table(vehicle_type: int | None) -> dict[str, int]:
    table = mavutil.mode_mapping_byname(vehicle_type) if vehicle_type is not None else None
    # Before the heartbeat says otherwise: our own vehicle's modes (ArduPilot Rover numbers).
    return dict(table) if table else {mode.name: int(mode) for mode in Mode}


def names(vehicle_type: int | None, autopilot: int | None) -> tuple[str, ...]:
    if autopilot == M.MAV_AUTOPILOT_PX4:
        return tuple(mavutil.px4_map)
    return tuple(_ardupilot_table(vehicle_type))


def request(name: str, *, vehicle_type: int | None, autopilot: int | None) -> tuple[float, float, float] | None:
    """MAV_CMD_DO_SET_MODE (param1 base mode, param2 custom (main) mode, param3 sub mode), None if unknown."""
    key = name.strip().upper()
    if autopilot == M.MAV_AUTOPILOT_PX4:
        if key not in mavutil.px4_map:
            return None
        base, main, sub = mavutil.px4_map[key]
        return float(base), float(main), float(sub)
    table = _ardupilot_table(vehicle_type)
    if key not in table:
        return None
    return float(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(table[key]), 0.0


def name_of(custom_mode: int, *, vehicle_type: int | None, autopilot: int | None) -> str:
    if autopilot == M.MAV_AUTOPILOT_PX4:
        return str(mavutil.interpret_px4_mode(0, custom_mode))
    for mode_name, number in _ardupilot_table(vehicle_type).items():
        if number == custom_mode:
            return mode_name
    return f"MODE {custom_mode}"
