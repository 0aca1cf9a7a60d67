"""What the vehicle reports, folded into one snapshot: a pure function of the latest
message of each kind (and the link statistics), so `status`, `watch` and their
JSON all say the same thing. Only standard messages are read (HEARTBEAT,
GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, WIND, MISSION_CURRENT,
NAV_CONTROLLER_OUTPUT, SYS_STATUS, HOME_POSITION); the apparent wind comes from
the vehicle's AWA/AWS named values where it sends them, else from the true wind
and the boat's velocity.

Units at this boundary: degrees (compass, clockwise from North; wind "coming
from"), metres East (x) and North (y) of home, m/s.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from groundstation import modes
from sailcommon.frames import LocalFrame, wind_vector_from_compass
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.simlink import AWA_NAME, AWS_NAME
from sailcommon.wind_text import wind_from_text

__all__ = ["Status", "snapshot", "format_status", "status_json"]

_PLAN_STALE_S = 3.0  # the vehicle repeats its plan every second while one flies


@dataclasses.dataclass(frozen=True, slots=True)
class Status:
    mode: str | None = None
    armed: bool | None = None
    system_status: str | None = None
    vehicle: str | None = None
    lat_deg: float | None = None
    lon_deg: float | None = None
    x_m: float | None = None
    y_m: float | None = None
    home_lat_deg: float | None = None
    home_lon_deg: float | None = None
    heading_deg: float | None = None
    course_deg: float | None = None
    speed_m_s: float | None = None
    heel_deg: float | None = None
    true_wind_from_deg: float | None = None
    true_wind_speed_m_s: float | None = None
    true_wind_angle_deg: float | None = None
    """where the true wind comes from relative to the bow, clockwise positive (from starboard)"""
    apparent_wind_angle_deg: float | None = None
    apparent_wind_speed_m_s: float | None = None
    tack: str | None = None
    waypoint_seq: int | None = None
    waypoint_total: int | None = None
    mission_state: str | None = None
    waypoint_distance_m: float | None = None
    cross_track_m: float | None = None
    fence: str | None = None
    plan_xy_m: tuple[tuple[float, float], ...] | None = None
    """the plan being flown (TRAJECTORY_REPRESENTATION_WAYPOINTS): where the boat is on it, its corners, its end;
    metres East, North of home"""
    last_statustext: str | None = None
    heartbeat_age_s: float | None = None
    message_rate_hz: float | None = None
    packet_loss_percent: float | None = None


def _wrap_deg(angle: float) -> float:
    return (angle + 180.0) % 360.0 - 180.0


def _enum_short(enum: str, value: int, prefix: str) -> str:
    entry = M.enums.get(enum, {}).get(value)
    return entry.name.removeprefix(prefix) if entry is not None else str(value)


def snapshot(
    last: dict[str, Any],
    *,
    now_s: float,
    heard_s: dict[str, float],
    vehicle_type: int | None,
    autopilot: int | None,
    last_text: str | None = None,
    rate_hz: float | None = None,
    loss_percent: float | None = None,
) -> Status:
    values: dict[str, Any] = {
        "last_statustext": last_text,
        "message_rate_hz": rate_hz,
        "packet_loss_percent": loss_percent,
    }
    heartbeat = last.get("HEARTBEAT")
    if heartbeat is not None:
        values["mode"] = modes.name_of(int(heartbeat.custom_mode), vehicle_type=vehicle_type, autopilot=autopilot)
        values["armed"] = bool(heartbeat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        values["system_status"] = _enum_short("MAV_STATE", int(heartbeat.system_status), "MAV_STATE_")
        values["vehicle"] = (
            f"{_enum_short('MAV_TYPE', int(heartbeat.type), 'MAV_TYPE_')} "
            f"({_enum_short('MAV_AUTOPILOT', int(heartbeat.autopilot), 'MAV_AUTOPILOT_')})"
        )
        values["heartbeat_age_s"] = now_s - heard_s["HEARTBEAT"] if "HEARTBEAT" in heard_s else None
    home = last.get("HOME_POSITION")
    frame = None
    if home is not None:
        values["home_lat_deg"], values["home_lon_deg"] = home.latitude * 1e-7, home.longitude * 1e-7
        try:
            frame = LocalFrame(values["home_lat_deg"], values["home_lon_deg"], home.altitude * 1e-3)
        except ValueError:
            frame = None
    north = east = None
    position = last.get("GLOBAL_POSITION_INT")
    if position is not None:
        lat, lon = position.lat * 1e-7, position.lon * 1e-7
        values["lat_deg"], values["lon_deg"] = lat, lon
        if frame is not None and -90 <= lat <= 90 and -180 <= lon <= 180:
            x, y, _ = frame.to_local(lat, lon, 0.0)
            values["x_m"], values["y_m"] = x, y
        north, east = position.vx * 0.01, position.vy * 0.01
        values["speed_m_s"] = math.hypot(north, east)
        if values["speed_m_s"] > 0.05:
            values["course_deg"] = math.degrees(math.atan2(east, north)) % 360.0
        if position.hdg != 65535:
            values["heading_deg"] = position.hdg * 0.01
    hud = last.get("VFR_HUD")
    if hud is not None:
        values["heading_deg"] = float(hud.heading) if values.get("heading_deg") is None else values["heading_deg"]
        values["speed_m_s"] = float(hud.groundspeed)
    attitude = last.get("ATTITUDE")
    if attitude is not None:
        values["heel_deg"] = math.degrees(attitude.roll)
        if values.get("heading_deg") is None:
            values["heading_deg"] = math.degrees(attitude.yaw) % 360.0
    wind = last.get("WIND")
    heading = values.get("heading_deg")
    if wind is not None:
        values["true_wind_from_deg"] = float(wind.direction) % 360.0
        values["true_wind_speed_m_s"] = float(wind.speed)
        if heading is not None:
            twa = _wrap_deg(values["true_wind_from_deg"] - heading)
            values["true_wind_angle_deg"] = twa
            values["tack"] = "starboard" if twa > 0 else "port"
            if abs(twa) < 30.0:
                values["tack"] = f"head to wind ({values['tack']})"
    awa, aws = last.get(f"NAMED_VALUE_FLOAT:{AWA_NAME}"), last.get(f"NAMED_VALUE_FLOAT:{AWS_NAME}")
    if awa is not None and aws is not None:
        values["apparent_wind_angle_deg"] = _wrap_deg(math.degrees(awa.value))
        values["apparent_wind_speed_m_s"] = float(aws.value)
    elif wind is not None and heading is not None and north is not None and east is not None:
        # Apparent = true wind relative to the moving boat (vectors blowing toward, ENU).
        wind_x, wind_y = wind_vector_from_compass(float(wind.speed), math.radians(float(wind.direction)))
        apparent_x, apparent_y = wind_x - east, wind_y - north
        speed = math.hypot(apparent_x, apparent_y)
        values["apparent_wind_speed_m_s"] = speed
        if speed > 0:
            from_deg = math.degrees(math.atan2(-apparent_x, -apparent_y)) % 360.0
            values["apparent_wind_angle_deg"] = _wrap_deg(from_deg - heading)
    current = last.get("MISSION_CURRENT")
    if current is not None:
        values["waypoint_seq"] = int(current.seq)
        total = getattr(current, "total", 65535)
        values["waypoint_total"] = None if total == 65535 else int(total)
        state = getattr(current, "mission_state", 0)
        values["mission_state"] = _enum_short("MISSION_STATE", int(state), "MISSION_STATE_") if state else None
    nav = last.get("NAV_CONTROLLER_OUTPUT")
    if nav is not None:
        values["waypoint_distance_m"] = float(nav.wp_dist)
        values["cross_track_m"] = float(nav.xtrack_error)
    trajectory = last.get("TRAJECTORY_REPRESENTATION_WAYPOINTS")
    fresh = now_s - heard_s.get("TRAJECTORY_REPRESENTATION_WAYPOINTS", -math.inf) < _PLAN_STALE_S
    if trajectory is not None and home is not None and fresh:
        # Local NED of the vehicle's origin; HOME_POSITION x, y is home in that frame.
        count = min(int(trajectory.valid_points), len(trajectory.pos_x))
        values["plan_xy_m"] = tuple(
            (float(trajectory.pos_y[i]) - home.y, float(trajectory.pos_x[i]) - home.x)
            for i in range(count)
            if math.isfinite(trajectory.pos_x[i]) and math.isfinite(trajectory.pos_y[i])
        )
    sys_status = last.get("SYS_STATUS")
    if sys_status is not None:
        fence_bit = M.MAV_SYS_STATUS_GEOFENCE
        if not sys_status.onboard_control_sensors_present & fence_bit:
            values["fence"] = "none"
        elif sys_status.onboard_control_sensors_health & fence_bit:
            values["fence"] = "inside"
        else:
            values["fence"] = "BREACHED"
    return Status(**values)


def _fmt(value: float | None, spec: str, unit: str = "") -> str:
    return "n/a" if value is None else f"{value:{spec}}{unit}"


def _plan_text(points: tuple[tuple[float, float], ...] | None) -> str:
    if not points:
        return "none (baseline guidance, or not sailing)"
    route = " -> ".join(f"({x:.0f}, {y:.0f})" for x, y in points)
    return f"{len(points) - 1} legs: {route} m"


def format_status(status: Status) -> list[tuple[str, str]]:
    """(label, value) rows for people."""
    s = status
    armed = "n/a" if s.armed is None else ("ARMED" if s.armed else "disarmed")
    local = "n/a (home unknown)" if s.x_m is None else f"x {s.x_m:.1f} m East, y {s.y_m:.1f} m North of home"
    where = "n/a" if s.lat_deg is None else f"{s.lat_deg:.7f}, {s.lon_deg:.7f}"
    waypoint = "n/a"
    if s.waypoint_total == 0:
        waypoint = "none (no mission)"
    elif s.waypoint_seq is not None:
        waypoint = f"#{s.waypoint_seq}" + (f" of {s.waypoint_total}" if s.waypoint_total is not None else "")
        if s.mission_state:
            waypoint += f" ({s.mission_state.lower().replace('_', ' ')})"
        if s.waypoint_distance_m is not None:
            waypoint += f", {s.waypoint_distance_m:.0f} m to go"
        if s.cross_track_m is not None:
            waypoint += f", cross-track {s.cross_track_m:+.1f} m"
    true_wind = "n/a"
    if s.true_wind_speed_m_s is not None and s.true_wind_from_deg is not None:
        true_wind = wind_from_text(s.true_wind_speed_m_s, s.true_wind_from_deg)
        if s.true_wind_angle_deg is not None:
            true_wind += f", TWA {s.true_wind_angle_deg:+.0f} deg"
    apparent = (
        "n/a"
        if s.apparent_wind_speed_m_s is None
        else (
            f"{s.apparent_wind_speed_m_s:.1f} m/s from {_fmt(s.apparent_wind_angle_deg, '+.0f', ' deg')} off the bow "
            "(+ starboard)"
        )
    )
    link = (
        "n/a"
        if s.heartbeat_age_s is None
        else (
            f"heartbeat {s.heartbeat_age_s:.1f} s ago, {_fmt(s.message_rate_hz, '.0f', ' msg/s')}, "
            f"{_fmt(s.packet_loss_percent, '.1f', ' % lost')}"
        )
    )
    return [
        ("vehicle", s.vehicle or "n/a"),
        ("mode", f"{s.mode or 'n/a'}, {armed}" + (f", {s.system_status.lower()}" if s.system_status else "")),
        ("position", local),
        ("lat, lon", where),
        ("heading", _fmt(s.heading_deg, ".0f", " deg") + f", course over ground {_fmt(s.course_deg, '.0f', ' deg')}"),
        ("speed", _fmt(s.speed_m_s, ".2f", " m/s") + f", heel {_fmt(s.heel_deg, '+.1f', ' deg')}"),
        ("true wind", true_wind),
        ("apparent wind", apparent),
        ("tack", s.tack or "n/a"),
        ("waypoint", waypoint),
        ("plan", _plan_text(s.plan_xy_m)),
        ("fence", s.fence or "n/a"),
        ("last text", s.last_statustext or "(none heard)"),
        ("link", link),
    ]


def status_json(status: Status, **extra: Any) -> str:
    data = {
        key: ((round(value, 7) if math.isfinite(value) else None) if isinstance(value, float) else value)
        for key, value in dataclasses.asdict(status).items()
    }
    data.update(extra)
    return json.dumps(data, allow_nan=False, default=str)
