"""What the vehicle reports, folded into one snapshot: a pure function of the latest
message of each kind (and the link statistics), so `status`, `watch` and their
JSON all say the same thing. Only standard messages are read (HEARTBEAT,
GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, WIND, MISSION_CURRENT,
NAV_CONTROLLER_OUTPUT, SYS_STATUS, HOME_POSITION); the apparent wind comes from
the vehicle's AWA/AWS named values where it sends them, else from the true wind
and the boat's velocity.

AIS_VESSEL is the one kind whose every message counts (one a vessel), so it is
folded separately: `AisTargets.hear` keeps each vessel's latest report, and the
snapshot turns them into `Target`s with their range, bearing and closest point
of approach.

Units at this boundary: degrees (compass, clockwise from North; wind "coming
from"), metres East (x) and North (y) of home, m/s.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

from groundstation import modes
from sailcommon.ais import AisReport, decode_ais_vessel
from sailcommon.cpa import cpa_tcpa
from sailcommon.frames import LocalFrame, compass_rad, wind_vector_from_compass
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.simlink import AWA_NAME, AWS_NAME
from sailcommon.wind_text import wind_from_text

__all__ = [
    "AIS_MAX_TARGETS",
    "AIS_STALE_S",
    "AisTargets",
    "Status",
    "TRAFFIC_COLUMNS",
    "Target",
    "format_status",
    "format_traffic",
    "snapshot",
    "status_json",
    "target_json",
    "traffic_rows",
]

_PLAN_STALE_S = 3.0  # the vehicle repeats its plan every second while one flies
AIS_MAX_TARGETS = 100
"""targets kept at most: a busy harbour's worth; a flood of MMSIs (a faulty or hostile feed) costs no more"""
AIS_STALE_S = 60.0
"""a target unheard this long (its report's age, tslc, plus the time since it came) is dropped"""


class AisTargets:
    """The AIS targets the vehicle forwards (AIS_VESSEL), folded one message at a time: by MMSI the latest
    report and when it was heard (the same clock as the snapshot's `now_s`). Bounded: at most `limit`
    targets, the oldest (largest age; of equal ages the one heard first) dropped to make room, and none
    older than `stale_s`. An impossible report (`decode_ais_vessel`'s reason) is counted, never shown."""

    def __init__(self, *, limit: int = AIS_MAX_TARGETS, stale_s: float = AIS_STALE_S) -> None:
        self.limit = limit
        self.stale_s = stale_s
        self.impossible = 0
        """impossible reports heard, in all"""
        self._heard: dict[int, tuple[AisReport, float]] = {}
        """MMSI -> (report, heard_s), in the order last heard"""

    def hear(self, message: Any, now_s: float) -> None:
        """Fold one AIS_VESSEL heard at now_s."""
        report = decode_ais_vessel(message)
        if isinstance(report, str):
            self.impossible += 1
            return
        # Re-inserted at the end: dict order stays "last heard", which breaks ties of age below.
        self._heard.pop(report.mmsi, None)
        self._heard[report.mmsi] = (report, now_s)
        self._drop_stale(now_s)
        while len(self._heard) > self.limit:
            # max() keeps the first of equal ages: the one heard longest ago goes.
            oldest = max(self._heard, key=lambda mmsi: _age_s(*self._heard[mmsi], now_s))
            del self._heard[oldest]

    def _drop_stale(self, now_s: float) -> None:
        for mmsi in [m for m, (report, heard) in self._heard.items() if _age_s(report, heard, now_s) > self.stale_s]:
            del self._heard[mmsi]

    def current(self, now_s: float) -> list[tuple[AisReport, float]]:
        """(report, age_s) of each target not yet stale at now_s (without dropping any: a snapshot only reads)."""
        aged = ((report, _age_s(report, heard, now_s)) for report, heard in self._heard.values())
        return [(report, age) for report, age in aged if age <= self.stale_s]

    def __len__(self) -> int:
        return len(self._heard)


def _age_s(report: AisReport, heard_s: float, now_s: float) -> float:
    return report.age_s + max(0.0, now_s - heard_s)


@dataclasses.dataclass(frozen=True, slots=True)
class Target:
    """One AIS target as the snapshot shows it. Range, bearing, CPA and TCPA need our own position (None
    without it); they are computed with the target dead-reckoned to now along its course (its report is
    `age_s` old), both boats on steady courses from there."""

    mmsi: int
    name: str
    kind: str
    """"sailing", "power" or "unknown" (COLREG rule 18, sailcommon.ais.VesselKind)"""
    lat_deg: float
    lon_deg: float
    """where it reported itself"""
    cog_compass_rad: float
    """course over ground, clockwise from North, [0, 2 pi)"""
    sog_m_s: float
    age_s: float
    """since its transponder reported (tslc) plus since the vehicle's message came"""
    range_m: float | None = None
    bearing_compass_rad: float | None = None
    """where it is from us, clockwise from North, [0, 2 pi)"""
    cpa_m: float | None = None
    """closest point of approach (the range now when it is opening)"""
    tcpa_s: float | None = None
    """time to it: > 0 closing, <= 0 opening (or no relative motion)"""

    @property
    def closing(self) -> bool:
        return self.tcpa_s is not None and self.tcpa_s > 0.0


def _targets(heard: list[tuple[AisReport, float]], own: tuple[float, float, float, float] | None) -> tuple[Target, ...]:
    """own: (lat_deg, lon_deg, north_m_s, east_m_s) from GLOBAL_POSITION_INT, None when unknown."""
    frame = None
    if own is not None:
        try:
            # A tangent plane about our own position: horizontal distances in it are within 2e-6 of the
            # geodesic's to 20 km (R sin(d/R)), and pymap3d's WGS84 arithmetic leaves no flat-earth error.
            frame = LocalFrame(own[0], own[1], 0.0)
        except ValueError:
            frame = None  # a position off the Earth (no fix yet): the targets without CPA
    targets = []
    for report, age in heard:
        cog = compass_rad(report.cog_ned_rad)
        values: dict[str, Any] = {}
        if frame is not None and own is not None:
            east, north, _ = frame.to_local(report.lat_deg, report.lon_deg, 0.0)
            target_east, target_north = report.sog_m_s * math.sin(cog), report.sog_m_s * math.cos(cog)
            # Our position is of now, its report `age` old: compare both at the same instant.
            east, north = east + target_east * age, north + target_north * age
            cpa, tcpa = cpa_tcpa((east, north), (target_east - own[3], target_north - own[2]))
            values = {
                "range_m": math.hypot(east, north),
                "bearing_compass_rad": compass_rad(math.atan2(east, north)),
                "cpa_m": cpa,
                "tcpa_s": tcpa,
            }
        targets.append(
            Target(
                mmsi=report.mmsi,
                name=report.name,
                kind=report.kind.name.lower(),
                lat_deg=report.lat_deg,
                lon_deg=report.lon_deg,
                cog_compass_rad=cog,
                sog_m_s=report.sog_m_s,
                age_s=age,
                **values,
            )
        )
    return tuple(sorted(targets, key=_traffic_order))


def _traffic_order(target: Target) -> tuple[int, float]:
    """Closing targets first, soonest first; then the rest nearest first; then (no own position) by MMSI."""
    if target.closing:
        return 0, float(target.tcpa_s or 0.0)
    if target.range_m is not None:
        return 1, target.range_m
    return 2, float(target.mmsi)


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
    targets: tuple[Target, ...] = ()
    """the AIS targets the vehicle forwards (AIS_VESSEL), closing first (see Target)"""
    ais_impossible_reports: int = 0
    """AIS_VESSEL reports that could not be (an MMSI that is not nine digits, a position off the Earth ...)"""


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
    ais: AisTargets | None = None,
) -> Status:
    """ais: the AIS targets heard (AisTargets.hear each AIS_VESSEL), with the same clock as now_s."""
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
    if ais is not None:
        own = None
        if position is not None and north is not None and east is not None:
            own = (values["lat_deg"], values["lon_deg"], north, east)
        values["targets"] = _targets(ais.current(now_s), own)
        values["ais_impossible_reports"] = ais.impossible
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
        *_traffic_summary(s),
    ]


def _traffic_summary(status: Status) -> list[tuple[str, str]]:
    """The "traffic" row: nothing at all until the vehicle forwards AIS (the output stays as it was)."""
    count, impossible = len(status.targets), status.ais_impossible_reports
    if not count and not impossible:
        return []
    text = f"{count} AIS target{'s' if count != 1 else ''}"
    if count and status.targets[0].range_m is None:
        text += " (no own position yet: no range or CPA)"
    if impossible:
        text += f"; {impossible} impossible report{'s' if impossible != 1 else ''} ignored"
    return [("traffic", text)]


TRAFFIC_COLUMNS = (
    "MMSI",
    "name",
    "kind",
    "range m",
    "bearing deg (compass)",
    "COG deg (compass)",
    "SOG m/s",
    "CPA m",
    "TCPA s",
    "age s",
)
"""the Traffic table's headings; angles in degrees clockwise from North"""


def _cell(value: float | None) -> str:
    return "-" if value is None else f"{value:.0f}"


def _compass_text(angle_rad: float | None) -> str:
    if angle_rad is None:
        return "-"
    return f"{round(math.degrees(angle_rad)) % 360:03d}"  # 359.6 is 000, not 360


def _tcpa_text(target: Target) -> str:
    if target.tcpa_s is None:
        return "-"
    return f"{target.tcpa_s:.0f}" if target.closing else "opening"


def traffic_rows(status: Status) -> list[tuple[str, ...]]:
    """One row of TRAFFIC_COLUMNS a target, in the snapshot's order (closing first, soonest first)."""
    return [
        (
            str(t.mmsi),
            t.name or "-",
            t.kind,
            _cell(t.range_m),
            _compass_text(t.bearing_compass_rad),
            _compass_text(t.cog_compass_rad),
            f"{t.sog_m_s:.1f}",
            _cell(t.cpa_m),
            _tcpa_text(t),
            f"{t.age_s:.0f}",
        )
        for t in status.targets
    ]


def format_traffic(status: Status) -> list[str]:
    """The Traffic table as lines of plain text (`status`); none when no target is known."""
    rows = traffic_rows(status)
    if not rows:
        return []
    widths = [max(len(cell) for cell in column) for column in zip(TRAFFIC_COLUMNS, *rows, strict=True)]
    # Numbers right-aligned, words (MMSI, name, kind) left, as a table of figures reads.
    lines = []
    for row in (TRAFFIC_COLUMNS, *rows):
        cells = [cell.ljust(w) if i < 3 else cell.rjust(w) for i, (cell, w) in enumerate(zip(row, widths, strict=True))]
        lines.append("  ".join(cells).rstrip())
    return ["Traffic", *lines]


def _json_number(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else round(value, 7)


def _degrees(angle_rad: float | None) -> float | None:
    # After rounding: a hair West of North is 0, not 360.
    return None if angle_rad is None else round(math.degrees(angle_rad), 3) % 360.0


def target_json(target: Target) -> dict[str, Any]:
    """A target for scripts: SI units and radians, with the compass degrees people read beside them."""
    t = target
    return {
        "mmsi": t.mmsi,
        "name": t.name,
        "kind": t.kind,
        "lat_deg": _json_number(t.lat_deg),
        "lon_deg": _json_number(t.lon_deg),
        "range_m": _json_number(t.range_m),
        "bearing_compass_rad": _json_number(t.bearing_compass_rad),
        "bearing_compass_deg": _degrees(t.bearing_compass_rad),
        "cog_compass_rad": _json_number(t.cog_compass_rad),
        "cog_compass_deg": _degrees(t.cog_compass_rad),
        "sog_m_s": _json_number(t.sog_m_s),
        "cpa_m": _json_number(t.cpa_m),
        "tcpa_s": _json_number(t.tcpa_s),
        "age_s": _json_number(t.age_s),
    }


def status_json(status: Status, **extra: Any) -> str:
    data = {
        key: _json_number(value) if isinstance(value, float) else value
        for key, value in dataclasses.asdict(status).items()
        if key not in ("targets", "ais_impossible_reports")
    }
    # Only once the vehicle forwards AIS: without it the object stays as it was.
    if status.targets:
        data["targets"] = [target_json(target) for target in status.targets]
    if status.ais_impossible_reports:
        data["ais_impossible_reports"] = status.ais_impossible_reports
    data.update(extra)
    return json.dumps(data, allow_nan=False, default=str)
