"""Other vessels on the water (issue 26): what a scenario's `[[vessels]]` declare, how they move, and when
the vehicle's AIS receiver hears them.

Pure: the traffic is a value, the wind, the vehicle's truth and the loss draws are inputs; the shell
(`sitl.server`, the in-process backend) owns the random generator (`TRAFFIC_SEED_SALT`) and the link.

Power vessels hold a course and speed or steer from waypoint to waypoint (at most 3 deg/s; speed changes
with a 10 s time constant); with `follows_rules` one gives way to the vehicle, a sailing vessel, as COLREG
rule 18 says, unless the vehicle is overtaking it (rule 13). Sailing vessels sail kinematically by the
boat's polar (its speed at their true wind angle, 8 s lag, no way in the no-go zone, 10 deg/s turns); to a
waypoint closer to the wind than the best-VMG angle they beat, tacking at the layline or at the edge of a
corridor about the wind axis through the waypoint; likewise they run at the best downwind angle and gybe.
With `follows_rules` a sailing vessel keeps clear of the vehicle where rules 12 and 13 say it must.

Frames as everywhere inside: ENU metres, angles counter-clockwise from East; the reports (AisReport) are in
the wire's NED, converted here once.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sailcommon.ais import (
    AIS_TYPE_POWER_DEFAULT,
    AIS_TYPE_SAILING,
    MMSI_RANGE,
    NAV_STATUS_UNDER_WAY_ENGINE,
    NAV_STATUS_UNDER_WAY_SAILING,
    AisClass,
    AisReport,
    VesselKind,
    report_interval_s,
)
from sailcommon.angles import wrap_pi
from sailcommon.cpa import cpa_tcpa
from sailcommon.frames import LocalFrame, compass_rad, wind_vector_toward_enu, yaw_ned_from_enu
from sailcommon.polar import Polar
from sitl.environment import WindParams, mean_wind

__all__ = [
    "MAX_VESSELS",
    "TRAFFIC_SEED_SALT",
    "TrafficError",
    "TrafficState",
    "VesselSpec",
    "VesselState",
    "advance_traffic",
    "due_reports",
    "give_way_distance_m",
    "initial_traffic",
    "load_traffic_file",
    "parse_vessels",
    "traffic_wind_xy",
    "vmg_angles_rad",
]

TRAFFIC_SEED_SALT = 26
"""the loss draws come from np.random.default_rng((seed, TRAFFIC_SEED_SALT)): one U[0,1) a vessel a frame"""
MAX_VESSELS = 500
MAX_WAYPOINTS = 1000
MAX_LENGTH_M = 400.0
MAX_POWER_SPEED_M_S = 25.0
MAX_OFFSET_M = 1e6
"""vessels start and steer within 1000 km of home (as the boat's start)"""

POWER_TURN_RATE_RAD_S = math.radians(3.0)
POWER_SPEED_TAU_S = 10.0
SAILING_TURN_RATE_RAD_S = math.radians(10.0)
SAILING_SPEED_TAU_S = 8.0
MIN_ACCEPT_RADIUS_M = 10.0
"""a waypoint is reached within max(this, the vessel's length)"""
TURNING_RATE_RAD_S = math.radians(1.0)
"""turning faster than this: a class A transponder reports at its turning interval"""

GIVE_WAY_MIN_M = 50.0
GIVE_WAY_LENGTHS = 4.0
GIVE_WAY_HORIZON_S = 180.0
GIVE_WAY_ALTERATIONS_RAD = tuple(math.radians(a) for a in (30.0, 45.0, 60.0, 90.0))
OVERTAKING_ABAFT_RAD = math.radians(90.0 + 22.5)
"""rule 13: coming up from more than 22.5 deg abaft the beam"""

NO_GO_MARGIN_RAD = math.radians(10.0)
"""the no-go zone: closer to the wind than the best-VMG upwind angle less this (no way is made there)"""
LAYLINE_HYSTERESIS_RAD = math.radians(5.0)
"""a beat (or run) tacks (gybes) for the waypoint only this far past its layline, so it does not chatter"""
CORRIDOR_MIN_M = 50.0
CORRIDOR_LENGTHS = 10.0
CORRIDOR_RANGE_FRACTION = 0.25
"""a beat or run stays within max(50 m, 10 lengths, a quarter of the range) of the wind axis through the
waypoint: it tacks (gybes) at that edge if it has not met the layline first"""
_VMG_GRID_RAD = np.radians(np.arange(0.0, 180.0 + 1e-9, 0.25))
_DEFAULT_UPWIND_RAD = math.radians(45.0)
_DEFAULT_DOWNWIND_RAD = math.radians(150.0)
_DUE_EPSILON_S = 1e-9

_DIRECT, _BEAT, _RUN = 0, 1, 2


class TrafficError(ValueError):
    """A traffic declaration that cannot be simulated: the message names the file and the key."""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class VesselSpec:
    mmsi: int
    """nine digits, unique in the file"""
    kind: VesselKind
    """POWER or SAILING"""
    name: str = ""
    length_m: float
    beam_m: float
    ship_type: int
    """AIS ship type: 36 sailing; a power vessel's default AIS_TYPE_POWER_DEFAULT (70)"""
    ais_class: AisClass
    ais_loss: float = 0.0
    """probability each report is lost, [0, 1)"""
    start_xy_m: tuple[float, float]
    course_rad: float | None
    """ENU, counter-clockwise from East: the course held (power without waypoints), or the initial one"""
    speed_m_s: float | None
    """power: its speed; sailing: None (the polar gives its speed)"""
    waypoints_xy_m: tuple[tuple[float, float], ...] = ()
    """followed in order; after the last: the last leg's course (power), the last course (sailing)"""
    follows_rules: bool = False
    give_way_s: float = GIVE_WAY_HORIZON_S
    """following the rules: it gives way once the closest approach is this near in time"""
    """power only: gives way to the vehicle (rule 18) unless the vehicle is overtaking it (rule 13)"""


@dataclasses.dataclass(frozen=True, slots=True)
class VesselState:
    x_m: float
    y_m: float
    course_rad: float
    """ENU track over ground (also its heading: the vessels are kinematic, without leeway)"""
    speed_m_s: float
    turn_rate_rad_s: float = 0.0
    """over the last step (a class A transponder reports faster while turning)"""
    leg: int = 0
    """index of the waypoint steered to (== len(waypoints): past the last)"""
    hold_course_rad: float = 0.0
    """the course held with no waypoint to steer to"""
    sail_mode: int = _DIRECT
    """sailing: 0 straight for the waypoint, 1 beating, 2 running"""
    side: int = 1
    """sailing, beating or running: the tack (gybe) it sails, the sign of its true wind angle (+1 starboard
    tack: the heading counter-clockwise of where the wind comes from, the wind over the starboard side)"""
    giving_way: bool = False
    give_way_course_rad: float = 0.0
    last_report_s: float = 0.0
    """when its last report was due (its first is due at a per-vessel offset)"""
    reports: int = 0
    """reports it has transmitted (heard or lost)"""
    lost: int = 0
    """of which lost"""


@dataclasses.dataclass(frozen=True, slots=True)
class TrafficState:
    specs: tuple[VesselSpec, ...]
    vessels: tuple[VesselState, ...]


# -- parsing ------------------------------------------------------------------------------------------------

_KEYS = frozenset(
    {
        "mmsi",
        "kind",
        "name",
        "length_m",
        "beam_m",
        "ship_type",
        "ais_class",
        "ais_loss",
        "x_m",
        "y_m",
        "course_deg",
        "speed_m_s",
        "waypoints",
        "follows_rules",
        "give_way_s",
    }
)
_AIS_CHARACTERS = frozenset(chr(code) for code in range(0x20, 0x60))
"""AIS's six-bit text: space to underscore (upper case letters, digits, punctuation)"""


def parse_vessels(tables: object, *, source: str) -> tuple[VesselSpec, ...]:
    """The vessels of a TOML `vessels` array (docs/protocol.md, "Simulated traffic")."""
    if not isinstance(tables, list):
        raise TrafficError(f"{source}: vessels: must be an array of tables ([[vessels]]), got {_kind(tables)}")
    if len(tables) > MAX_VESSELS:
        raise TrafficError(f"{source}: vessels: at most {MAX_VESSELS} vessels, got {len(tables)}")
    specs: list[VesselSpec] = []
    seen: dict[int, int] = {}
    for index, table in enumerate(tables):
        spec = _vessel(table, where=f"{source}: vessels[{index}]")
        if spec.mmsi in seen:
            raise TrafficError(
                f"{source}: vessels[{index}].mmsi: {spec.mmsi} is vessels[{seen[spec.mmsi]}]'s already: "
                "each vessel needs its own MMSI"
            )
        seen[spec.mmsi] = index
        specs.append(spec)
    return tuple(specs)


def load_traffic_file(path: str | Path) -> tuple[VesselSpec, ...]:
    """The `vessels` array of a TOML file (its other keys are ignored, so a scenario file works as is)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise TrafficError(f"{path}: cannot read the traffic file: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise TrafficError(f"{path}: not a text file (UTF-8): {err.reason} at byte {err.start}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise TrafficError(f"{path}: not TOML: {err}") from None
    if "vessels" not in data:
        raise TrafficError(f"{path}: vessels: no [[vessels]] tables in the file")
    return parse_vessels(data["vessels"], source=str(path))


def _vessel(table: object, *, where: str) -> VesselSpec:
    if not isinstance(table, Mapping):
        raise TrafficError(f"{where}: must be a table, got {_kind(table)}")
    unknown = sorted(set(table) - _KEYS)
    if unknown:
        raise TrafficError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(sorted(_KEYS))})")

    def required(key: str) -> object:
        if key not in table:
            raise TrafficError(f"{where}.{key}: required")
        return table[key]

    mmsi = required("mmsi")
    low, high = MMSI_RANGE
    if not (_is_int(mmsi) and low <= mmsi <= high):  # type: ignore[operator]
        raise TrafficError(f"{where}.mmsi: must be a nine-digit integer ({low}-{high}), got {mmsi!r}")
    assert isinstance(mmsi, int)
    kind_text = required("kind")
    if kind_text not in ("power", "sailing"):
        raise TrafficError(f'{where}.kind: must be "power" or "sailing", got {kind_text!r}')
    sailing = kind_text == "sailing"
    kind = VesselKind.SAILING if sailing else VesselKind.POWER

    name = table.get("name", "")
    if not isinstance(name, str):
        raise TrafficError(f"{where}.name: must be a string, got {_kind(name)}")
    name = name.upper()
    if len(name) > 20 or not set(name) <= _AIS_CHARACTERS:
        raise TrafficError(
            f"{where}.name: must be at most 20 characters of AIS's alphabet (letters, digits, space, "
            f"punctuation), got {table['name']!r}"
        )
    length = _number(table, "length_m", where, required=True, low=0.0, high=MAX_LENGTH_M, low_open=True)
    assert length is not None
    beam = _number(table, "beam_m", where, low=0.0, high=length, low_open=True, high_text="its length")
    if beam is None:
        beam = length / 3.0 if sailing else length / 4.0
    ship_type = table.get("ship_type", AIS_TYPE_SAILING if sailing else AIS_TYPE_POWER_DEFAULT)
    if not (_is_int(ship_type) and 1 <= ship_type <= 99):
        raise TrafficError(f"{where}.ship_type: must be an AIS ship type, an integer 1-99, got {ship_type!r}")
    assert isinstance(ship_type, int)
    if not sailing and ship_type == AIS_TYPE_SAILING:
        raise TrafficError(f"{where}.ship_type: {AIS_TYPE_SAILING} is a sailing vessel's type, not a power vessel's")
    class_text = table.get("ais_class", "B" if sailing else "A")
    if class_text not in ("A", "B"):
        raise TrafficError(f'{where}.ais_class: must be "A" or "B", got {class_text!r}')
    loss = _number(table, "ais_loss", where, low=0.0, high=1.0, high_open=True)
    x = _number(table, "x_m", where, required=True, low=-MAX_OFFSET_M, high=MAX_OFFSET_M)
    y = _number(table, "y_m", where, required=True, low=-MAX_OFFSET_M, high=MAX_OFFSET_M)
    assert x is not None and y is not None
    course_deg = _number(table, "course_deg", where, low=-3600.0, high=3600.0)
    waypoints = _waypoints(table.get("waypoints", []), where)
    speed = _number(table, "speed_m_s", where, low=0.0, high=MAX_POWER_SPEED_M_S)
    follows = table.get("follows_rules", False)
    if not isinstance(follows, bool):
        raise TrafficError(f"{where}.follows_rules: must be true or false, got {follows!r}")
    if sailing:
        if speed is not None:
            raise TrafficError(f"{where}.speed_m_s: a sailing vessel sails at its polar's speed: leave it out")
    elif speed is None:
        raise TrafficError(f"{where}.speed_m_s: required for a power vessel (0-{MAX_POWER_SPEED_M_S:g} m/s)")
    give_way_s = _number(table, "give_way_s", where, low=1.0, high=3600.0)
    if give_way_s is not None and not follows:
        raise TrafficError(f"{where}.give_way_s: only a vessel that follows_rules gives way (set follows_rules)")
    if course_deg is None and not waypoints:
        raise TrafficError(f"{where}.course_deg: a vessel needs course_deg or waypoints (it has neither)")
    return VesselSpec(
        mmsi=mmsi,
        kind=kind,
        name=name,
        length_m=length,
        beam_m=beam,
        ship_type=ship_type,
        ais_class=AisClass(class_text),
        ais_loss=loss or 0.0,
        start_xy_m=(x, y),
        course_rad=None if course_deg is None else wrap_pi(math.radians(course_deg)),
        speed_m_s=speed,
        waypoints_xy_m=waypoints,
        follows_rules=follows,
        give_way_s=GIVE_WAY_HORIZON_S if give_way_s is None else give_way_s,
    )


def _waypoints(value: object, where: str) -> tuple[tuple[float, float], ...]:
    key = f"{where}.waypoints"
    if not isinstance(value, list):
        raise TrafficError(f"{key}: must be an array of [x_m, y_m] pairs, got {_kind(value)}")
    if len(value) > MAX_WAYPOINTS:
        raise TrafficError(f"{key}: at most {MAX_WAYPOINTS} waypoints, got {len(value)}")
    points: list[tuple[float, float]] = []
    for index, point in enumerate(value):
        if not (isinstance(point, list) and len(point) == 2 and all(_is_number(v) for v in point)):
            raise TrafficError(f"{key}[{index}]: must be [x_m, y_m], two numbers, got {point!r}")
        x, y = float(point[0]), float(point[1])
        if not all(math.isfinite(v) and abs(v) <= MAX_OFFSET_M for v in (x, y)):
            raise TrafficError(
                f"{key}[{index}]: must be finite metres within {MAX_OFFSET_M:g} m of home, got {point!r}"
            )
        points.append((x, y))
    return tuple(points)


def _number(
    table: Mapping[str, object],
    key: str,
    where: str,
    *,
    required: bool = False,
    low: float,
    high: float,
    low_open: bool = False,
    high_open: bool = False,
    high_text: str | None = None,
) -> float | None:
    if key not in table:
        if required:
            raise TrafficError(f"{where}.{key}: required")
        return None
    value = table[key]
    if not _is_number(value):
        raise TrafficError(f"{where}.{key}: must be a number, got {_kind(value)}")
    number = float(value)  # type: ignore[arg-type]
    above = number > low if low_open else number >= low
    below = number < high if high_open else number <= high
    if not (math.isfinite(number) and above and below):
        interval = f"{'(' if low_open else '['}{low:g}, {high_text or f'{high:g}'}{')' if high_open else ']'}"
        raise TrafficError(f"{where}.{key}: must be a finite number in {interval}, got {value!r}")
    return number


def _is_number(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _kind(value: object) -> str:
    return {dict: "a table", list: "an array", str: "a string", bool: "a boolean"}.get(
        type(value), type(value).__name__
    )


# -- the polar ---------------------------------------------------------------------------------------------


def _speed_by_angle(polar: Polar, tws_m_s: float) -> np.ndarray:
    """The polar's speed at every one of its true wind angles at this wind speed: the column that
    Polar.boat_speed_m_s interpolates in angle (bilinear interpolation is separable, so this is the same)."""
    table, tws = polar.speed_m_s, polar.tws_m_s
    if tws_m_s <= tws[0]:
        return table[:, 0] * (max(tws_m_s, 0.0) / tws[0])
    if tws_m_s >= tws[-1]:
        return table[:, -1]
    upper = int(np.searchsorted(tws, tws_m_s, side="right"))
    lower = upper - 1
    fraction = (tws_m_s - tws[lower]) / (tws[upper] - tws[lower])
    return table[:, lower] + fraction * (table[:, upper] - table[:, lower])


def vmg_angles_rad(polar: Polar, tws_m_s: float) -> tuple[float, float]:
    """(best-VMG upwind, best-VMG downwind) true wind angles in (0, pi] of the polar at this wind speed
    (on a 0.25 deg grid); 45 and 150 deg when the polar makes no way at all (calm)."""
    column = _speed_by_angle(polar, tws_m_s)
    speeds = np.interp(_VMG_GRID_RAD, polar.twa_rad, column)
    if not np.max(speeds) > 0.0:
        return _DEFAULT_UPWIND_RAD, _DEFAULT_DOWNWIND_RAD
    vmg = speeds * np.cos(_VMG_GRID_RAD)
    return float(_VMG_GRID_RAD[int(np.argmax(vmg))]), float(_VMG_GRID_RAD[int(np.argmin(vmg))])


@dataclasses.dataclass(frozen=True, slots=True)
class _Wind:
    """What a sailing vessel needs of the wind this step (computed once for all of them)."""

    from_rad: float
    """ENU direction the wind comes from"""
    column: np.ndarray
    twa_rad: np.ndarray
    upwind_rad: float
    downwind_rad: float

    def speed_m_s(self, twa_rad: float) -> float:
        angle = abs(twa_rad)
        if angle < self.upwind_rad - NO_GO_MARGIN_RAD:
            return 0.0
        return float(np.interp(angle, self.twa_rad, self.column))

    def twa(self, course_rad: float) -> float:
        """The true wind angle of a heading: 0 head to wind, positive with the heading counter-clockwise of
        the wind's direction (the wind on the starboard bow: starboard tack)."""
        return wrap_pi(course_rad - self.from_rad)


def _wind(polar: Polar, wind_xy_m_s: tuple[float, float]) -> _Wind:
    wx, wy = wind_xy_m_s
    tws = math.hypot(wx, wy)
    upwind, downwind = vmg_angles_rad(polar, tws)
    from_rad = math.atan2(-wy, -wx) if tws > 0 else 0.0
    return _Wind(from_rad, _speed_by_angle(polar, tws), polar.twa_rad, upwind, downwind)


# -- motion ------------------------------------------------------------------------------------------------


def initial_traffic(specs: Sequence[VesselSpec], *, wind_xy_m_s: tuple[float, float], polar: Polar) -> TrafficState:
    """The vessels at their starts, under way (a sailing vessel at its polar speed), each one's first report
    due at its own offset."""
    wind = _wind(polar, wind_xy_m_s) if any(s.kind == VesselKind.SAILING for s in specs) else None
    vessels = []
    for spec in specs:
        x, y = spec.start_xy_m
        if spec.course_rad is not None:
            course = spec.course_rad
        else:
            wx, wy = spec.waypoints_xy_m[0]
            course = math.atan2(wy - y, wx - x)
        if spec.kind == VesselKind.SAILING:
            assert wind is not None
            course = _sailable(course, wind)
            speed = wind.speed_m_s(wind.twa(course))
        else:
            assert spec.speed_m_s is not None
            speed = spec.speed_m_s
        interval = report_interval_s(spec.ais_class, speed)
        offset = _offset_fraction(spec.mmsi) * interval
        side = 1 if (wind is None or wind.twa(course) >= 0.0) else -1
        vessels.append(
            VesselState(
                x_m=x,
                y_m=y,
                course_rad=course,
                speed_m_s=speed,
                hold_course_rad=course,
                side=side,
                # Heard in the first frame (the receiver was on before the run, and a vessel under way has been
                # reporting), then at its own phase: a class B boat under 2 kn reports every 3 min, and a first
                # report up to 3 min in left the vehicle blind to it (the crossing scenario heard it at 55 s).
                last_report_s=offset - 2 * interval,
            )
        )
    return TrafficState(tuple(specs), tuple(vessels))


def traffic_wind_xy(wind: WindParams, t_s: float) -> tuple[float, float]:
    """The wind the vessels sail by: the mean wind at t_s (its shifts, not its gusts), wherever they are. Both
    backends use it, so the vessels' motion is the same in both and does not depend on the gusts' draws."""
    speed, toward = mean_wind(wind, t_s)
    return wind_vector_toward_enu(speed, toward)


def give_way_distance_m(spec: VesselSpec, own_length_m: float) -> float:
    return max(GIVE_WAY_MIN_M, GIVE_WAY_LENGTHS * max(own_length_m, spec.length_m))


def advance_traffic(
    traffic: TrafficState,
    *,
    dt_s: float,
    wind_xy_m_s: tuple[float, float],
    own_xy_m: tuple[float, float],
    own_velocity_xy_m_s: tuple[float, float],
    own_length_m: float,
    polar: Polar,
) -> TrafficState:
    """Every vessel dt_s on; the vehicle (own_*, its truth) is what a rule-following vessel gives way to."""
    if not traffic.specs:
        return traffic
    wind = _wind(polar, wind_xy_m_s) if any(s.kind == VesselKind.SAILING for s in traffic.specs) else None
    vessels = []
    for spec, vessel in zip(traffic.specs, traffic.vessels, strict=True):
        if spec.kind == VesselKind.SAILING:
            assert wind is not None
            vessels.append(
                _advance_sailing(
                    spec,
                    vessel,
                    dt_s=dt_s,
                    wind=wind,
                    own_xy_m=own_xy_m,
                    own_velocity_xy_m_s=own_velocity_xy_m_s,
                    own_length_m=own_length_m,
                )
            )
        else:
            vessels.append(
                _advance_power(
                    spec,
                    vessel,
                    dt_s=dt_s,
                    own_xy_m=own_xy_m,
                    own_velocity_xy_m_s=own_velocity_xy_m_s,
                    own_length_m=own_length_m,
                )
            )
    return TrafficState(traffic.specs, tuple(vessels))


def _next_leg(spec: VesselSpec, vessel: VesselState) -> tuple[int, float]:
    """(the leg, the hold course) once the waypoints within reach are accepted."""
    leg, hold = vessel.leg, vessel.hold_course_rad
    radius = max(MIN_ACCEPT_RADIUS_M, spec.length_m)
    points = spec.waypoints_xy_m
    while leg < len(points) and math.hypot(points[leg][0] - vessel.x_m, points[leg][1] - vessel.y_m) <= radius:
        if spec.kind == VesselKind.SAILING:
            hold = vessel.course_rad
        else:
            fx, fy = points[leg - 1] if leg > 0 else spec.start_xy_m
            tx, ty = points[leg]
            hold = math.atan2(ty - fy, tx - fx) if (tx, ty) != (fx, fy) else vessel.course_rad
        leg += 1
    return leg, hold


def _bearing(vessel: VesselState, point: tuple[float, float]) -> float:
    return math.atan2(point[1] - vessel.y_m, point[0] - vessel.x_m)


def _turned(course_rad: float, target_rad: float, max_rate_rad_s: float, dt_s: float) -> float:
    step = max_rate_rad_s * dt_s
    return wrap_pi(course_rad + min(max(wrap_pi(target_rad - course_rad), -step), step))


def _moved(
    vessel: VesselState, *, course_rad: float, target_speed_m_s: float, tau_s: float, dt_s: float, **rest: Any
) -> VesselState:
    speed = vessel.speed_m_s + (target_speed_m_s - vessel.speed_m_s) * (1.0 - math.exp(-dt_s / tau_s))
    return dataclasses.replace(
        vessel,
        x_m=vessel.x_m + speed * math.cos(course_rad) * dt_s,
        y_m=vessel.y_m + speed * math.sin(course_rad) * dt_s,
        course_rad=course_rad,
        speed_m_s=speed,
        turn_rate_rad_s=wrap_pi(course_rad - vessel.course_rad) / dt_s if dt_s > 0 else 0.0,
        **rest,
    )


def _advance_power(
    spec: VesselSpec,
    vessel: VesselState,
    *,
    dt_s: float,
    own_xy_m: tuple[float, float],
    own_velocity_xy_m_s: tuple[float, float],
    own_length_m: float,
) -> VesselState:
    assert spec.speed_m_s is not None
    leg, hold = _next_leg(spec, vessel)
    base = _bearing(vessel, spec.waypoints_xy_m[leg]) if leg < len(spec.waypoints_xy_m) else hold
    giving_way, give_way_course = vessel.giving_way, vessel.give_way_course_rad
    if spec.follows_rules:
        giving_way, give_way_course = _give_way(
            spec,
            vessel,
            base_course_rad=base,
            own_xy_m=own_xy_m,
            own_velocity_xy_m_s=own_velocity_xy_m_s,
            distance_m=give_way_distance_m(spec, own_length_m),
        )
    target = give_way_course if giving_way else base
    return _moved(
        vessel,
        course_rad=_turned(vessel.course_rad, target, POWER_TURN_RATE_RAD_S, dt_s),
        target_speed_m_s=spec.speed_m_s,
        tau_s=POWER_SPEED_TAU_S,
        dt_s=dt_s,
        leg=leg,
        hold_course_rad=hold,
        giving_way=giving_way,
        give_way_course_rad=give_way_course,
    )


def _encounter(
    vessel: VesselState, course_rad: float, speed_m_s: float, own_xy_m: tuple[float, float], own_v: tuple[float, float]
) -> tuple[float, float, float]:
    """(CPA m, TCPA s, range rate m/s) of the vehicle seen from the vessel sailing course_rad at speed_m_s."""
    rx, ry = own_xy_m[0] - vessel.x_m, own_xy_m[1] - vessel.y_m
    vx, vy = own_v[0] - speed_m_s * math.cos(course_rad), own_v[1] - speed_m_s * math.sin(course_rad)
    cpa, tcpa = cpa_tcpa((rx, ry), (vx, vy))
    distance = math.hypot(rx, ry)
    return cpa, tcpa, (rx * vx + ry * vy) / distance if distance > 0 else 0.0


def _still_giving_way(
    spec: VesselSpec,
    vessel: VesselState,
    base_course_rad: float,
    back_speed_m_s: float,
    own: tuple[tuple[float, float], tuple[float, float]],
    distance_m: float,
) -> bool:
    """A vessel giving way goes on until past and opening, and then until the way back (its base course at
    back_speed_m_s) would not close in again (else it would chatter)."""
    _, tcpa, opening = _encounter(vessel, vessel.course_rad, vessel.speed_m_s, *own)
    if not (tcpa < 0.0 and opening > 0.0):
        return True
    cpa_back, tcpa_back, _ = _encounter(vessel, base_course_rad, back_speed_m_s, *own)
    return not (cpa_back >= distance_m or not 0.0 < tcpa_back <= spec.give_way_s)


def _give_way(
    spec: VesselSpec,
    vessel: VesselState,
    *,
    base_course_rad: float,
    own_xy_m: tuple[float, float],
    own_velocity_xy_m_s: tuple[float, float],
    distance_m: float,
) -> tuple[bool, float]:
    """(giving way, the course it holds meanwhile): rule 18 (a power-driven vessel keeps out of the way of a
    sailing one) unless rule 13 (the vehicle overtaking) says the vehicle keeps clear."""
    speed = spec.speed_m_s or 0.0
    own = own_xy_m, own_velocity_xy_m_s
    if vessel.giving_way:
        return _still_giving_way(spec, vessel, base_course_rad, speed, own, distance_m), vessel.give_way_course_rad
    cpa, tcpa, _ = _encounter(vessel, vessel.course_rad, vessel.speed_m_s, *own)
    if not (cpa < distance_m and 0.0 < tcpa <= spec.give_way_s):
        return False, vessel.give_way_course_rad
    if _overtaking(vessel, own_xy_m, own_velocity_xy_m_s):
        return False, vessel.give_way_course_rad
    for alteration in GIVE_WAY_ALTERATIONS_RAD:
        course = wrap_pi(base_course_rad - alteration)  # to starboard: clockwise, a smaller ENU angle
        cpa_new, tcpa_new, _ = _encounter(vessel, course, speed, *own)
        if cpa_new >= distance_m or tcpa_new <= 0.0:
            return True, course
    return True, wrap_pi(base_course_rad - GIVE_WAY_ALTERATIONS_RAD[-1])


def _overtaking(vessel: VesselState, own_xy_m: tuple[float, float], own_v: tuple[float, float]) -> bool:
    """Rule 13: the vehicle comes up from more than 22.5 deg abaft the vessel's beam, faster than it."""
    bearing = math.atan2(own_xy_m[1] - vessel.y_m, own_xy_m[0] - vessel.x_m)
    abaft = abs(wrap_pi(bearing - vessel.course_rad)) > OVERTAKING_ABAFT_RAD
    return abaft and math.hypot(*own_v) > vessel.speed_m_s


def _sailable(course_rad: float, wind: _Wind) -> float:
    """The nearest course outside the zone it would not sail: no closer to the wind than the best-VMG upwind
    angle (it sails close-hauled there)."""
    twa = wind.twa(course_rad)
    if abs(twa) >= wind.upwind_rad:
        return course_rad
    side = 1.0 if twa >= 0.0 else -1.0
    return wrap_pi(wind.from_rad + side * wind.upwind_rad)


def _advance_sailing(
    spec: VesselSpec,
    vessel: VesselState,
    *,
    dt_s: float,
    wind: _Wind,
    own_xy_m: tuple[float, float] = (0.0, 0.0),
    own_velocity_xy_m_s: tuple[float, float] = (0.0, 0.0),
    own_length_m: float = 0.0,
) -> VesselState:
    leg, hold = _next_leg(spec, vessel)
    mode, side = vessel.sail_mode, vessel.side
    if leg < len(spec.waypoints_xy_m):
        if leg != vessel.leg:
            mode = _DIRECT  # a new leg: choose afresh
        target, mode, side = _sail_to(spec, vessel, spec.waypoints_xy_m[leg], wind, mode, side)
    else:
        target, mode = _sailable(hold, wind), _DIRECT
    giving_way, give_way_course = vessel.giving_way, vessel.give_way_course_rad
    if spec.follows_rules:
        giving_way, give_way_course = _sailing_give_way(
            spec,
            vessel,
            base_course_rad=target,
            own=(own_xy_m, own_velocity_xy_m_s),
            wind=wind,
            distance_m=give_way_distance_m(spec, own_length_m),
        )
        if giving_way:
            target = give_way_course
    course = _turned(vessel.course_rad, target, SAILING_TURN_RATE_RAD_S, dt_s)
    return _moved(
        vessel,
        course_rad=course,
        target_speed_m_s=wind.speed_m_s(wind.twa(course)),
        tau_s=SAILING_SPEED_TAU_S,
        dt_s=dt_s,
        leg=leg,
        hold_course_rad=hold,
        sail_mode=mode,
        side=side,
        giving_way=giving_way,
        give_way_course_rad=give_way_course,
    )


def _keeps_clear_of_the_vehicle(
    vessel: VesselState, own: tuple[tuple[float, float], tuple[float, float]], wind: _Wind
) -> bool:
    """Whether this sailing vessel must keep out of the vehicle's way (a sailing vessel too): rule 13 (it is
    overtaking the vehicle; the vehicle overtaking it keeps clear instead), else rule 12: on opposite tacks the
    one on the port tack, on the same tack the one to windward, and with the vehicle's tack unknown (barely
    moving) this one."""
    (own_xy, own_v), speed = own, math.hypot(*own[1])
    bearing_of_it = math.atan2(vessel.y_m - own_xy[1], vessel.x_m - own_xy[0])
    if speed > 0.3:
        own_heading = math.atan2(own_v[1], own_v[0])
        if abs(wrap_pi(bearing_of_it - own_heading)) > OVERTAKING_ABAFT_RAD and vessel.speed_m_s > speed:
            return True  # it comes up from abaft the vehicle's beam: overtaking
    if _overtaking(vessel, own_xy, own_v):
        return False
    if speed <= 0.3:
        return True
    starboard = wind.twa(vessel.course_rad) >= 0.0
    own_starboard = wind.twa(math.atan2(own_v[1], own_v[0])) >= 0.0
    if starboard != own_starboard:
        return not starboard
    upwind = (vessel.x_m - own_xy[0]) * math.cos(wind.from_rad) + (vessel.y_m - own_xy[1]) * math.sin(wind.from_rad)
    return upwind > 0.0


def _sailing_give_way(
    spec: VesselSpec,
    vessel: VesselState,
    *,
    base_course_rad: float,
    own: tuple[tuple[float, float], tuple[float, float]],
    wind: _Wind,
    distance_m: float,
) -> tuple[bool, float]:
    """(giving way, the heading it holds meanwhile): a sailing vessel that follows the rules keeps clear of the
    vehicle where rule 12 or 13 says it must, by the smallest sailable alteration of 30, 45, 60 or 90 deg,
    bearing away first (away from the wind: behind the other), that opens the predicted CPA to distance_m."""
    own_xy, own_v = own
    if vessel.giving_way:
        back_speed = wind.speed_m_s(wind.twa(base_course_rad))
        return _still_giving_way(spec, vessel, base_course_rad, back_speed, own, distance_m), vessel.give_way_course_rad
    cpa, tcpa, _ = _encounter(vessel, vessel.course_rad, vessel.speed_m_s, own_xy, own_v)
    if not (cpa < distance_m and 0.0 < tcpa <= spec.give_way_s) or not _keeps_clear_of_the_vehicle(vessel, own, wind):
        return False, vessel.give_way_course_rad
    away = 1.0 if wind.twa(base_course_rad) >= 0.0 else -1.0  # a larger |TWA| on its own side: bearing away
    for alteration in GIVE_WAY_ALTERATIONS_RAD:
        for direction in (away, -away):
            course = wrap_pi(base_course_rad + direction * alteration)
            if _sailable(course, wind) != course:
                continue
            speed = wind.speed_m_s(wind.twa(course))
            cpa_new, tcpa_new, _ = _encounter(vessel, course, speed, own_xy, own_v)
            if cpa_new >= distance_m or tcpa_new <= 0.0:
                return True, course
    return True, wrap_pi(base_course_rad + away * GIVE_WAY_ALTERATIONS_RAD[-1])


def _sail_to(
    spec: VesselSpec, vessel: VesselState, point: tuple[float, float], wind: _Wind, mode: int, side: int
) -> tuple[float, int, int]:
    """(the heading to steer, the mode, the side) toward a waypoint: straight when it can be laid, else a beat
    (or run) on one tack (gybe), changing at the layline (with hysteresis) or at the corridor's edge."""
    bearing = _bearing(vessel, point)
    twa = wind.twa(bearing)
    angle, bearing_side = abs(twa), (1 if twa >= 0.0 else -1)
    up, down = wind.upwind_rad, wind.downwind_rad
    if mode == _DIRECT:
        if angle < up:
            mode, side = _BEAT, bearing_side  # the tack nearer the bearing
        elif angle > down:
            mode, side = _RUN, bearing_side
        else:
            return bearing, _DIRECT, side
    limit = up if mode == _BEAT else down
    # The waypoint can be laid: on this tack's side (the bearing freed), or past the other tack's layline by
    # the hysteresis (then it tacks, or gybes, and fetches it).
    if mode == _BEAT:
        fetched = angle >= up + (0.0 if bearing_side == side else LAYLINE_HYSTERESIS_RAD)
    else:
        fetched = angle <= down - (0.0 if bearing_side == side else LAYLINE_HYSTERESIS_RAD)
    if fetched:
        return bearing, _DIRECT, side
    if side * _cross_track_m(vessel, point, wind) > _corridor_m(spec, vessel, point):
        side = -side
    return wrap_pi(wind.from_rad + side * limit), mode, side


def _cross_track_m(vessel: VesselState, point: tuple[float, float], wind: _Wind) -> float:
    """The vessel's offset from the wind axis through the waypoint, positive where a positive true wind angle
    takes it."""
    ux, uy = math.cos(wind.from_rad), math.sin(wind.from_rad)
    px, py = vessel.x_m - point[0], vessel.y_m - point[1]
    return ux * py - uy * px


def _corridor_m(spec: VesselSpec, vessel: VesselState, point: tuple[float, float]) -> float:
    distance = math.hypot(point[0] - vessel.x_m, point[1] - vessel.y_m)
    return max(CORRIDOR_MIN_M, CORRIDOR_LENGTHS * spec.length_m, CORRIDOR_RANGE_FRACTION * distance)


# -- reports -----------------------------------------------------------------------------------------------


def _offset_fraction(mmsi: int) -> float:
    """A fraction in [0, 1) from the MMSI (Knuth's multiplicative hash), so vessels do not report together."""
    return ((mmsi * 2654435761) % 2**32) / 2**32


def due_reports(
    traffic: TrafficState, *, t_s: float, frame: LocalFrame, uniforms: np.ndarray
) -> tuple[TrafficState, tuple[tuple[int, AisReport], ...]]:
    """The reports heard at t_s: (index into specs, report) of each vessel whose report is due and not lost
    (uniforms: one U[0,1) draw a vessel; lost when below its ais_loss). A vessel reports every
    report_interval_s of its class, speed and turning now; the schedule moves on whether heard or lost."""
    if len(uniforms) != len(traffic.specs):
        raise ValueError(f"one uniform draw a vessel: {len(traffic.specs)} vessels, {len(uniforms)} draws")
    heard: list[tuple[int, AisReport]] = []
    vessels = list(traffic.vessels)
    for index, (spec, vessel) in enumerate(zip(traffic.specs, traffic.vessels, strict=True)):
        interval = report_interval_s(
            spec.ais_class, vessel.speed_m_s, turning=abs(vessel.turn_rate_rad_s) > TURNING_RATE_RAD_S
        )
        due_at = vessel.last_report_s + interval
        if t_s + _DUE_EPSILON_S < due_at:
            continue
        # More than an interval behind (the interval has just shortened): the schedule starts again now.
        scheduled = due_at if t_s - due_at < interval else t_s
        lost = bool(uniforms[index] < spec.ais_loss)
        vessels[index] = dataclasses.replace(
            vessel, last_report_s=scheduled, reports=vessel.reports + 1, lost=vessel.lost + int(lost)
        )
        if not lost:
            heard.append((index, _report(spec, vessel, frame)))
    return TrafficState(traffic.specs, tuple(vessels)), tuple(heard)


def _report(spec: VesselSpec, vessel: VesselState, frame: LocalFrame) -> AisReport:
    lat, lon, _ = frame.to_geodetic(vessel.x_m, vessel.y_m, 0.0)
    course_ned = compass_rad(yaw_ned_from_enu(vessel.course_rad))
    sailing = spec.kind == VesselKind.SAILING
    return AisReport(
        mmsi=spec.mmsi,
        lat_deg=float(lat),
        lon_deg=float(lon),
        cog_ned_rad=course_ned,
        sog_m_s=vessel.speed_m_s,
        heading_ned_rad=course_ned,
        ship_type=spec.ship_type,
        navigational_status=NAV_STATUS_UNDER_WAY_SAILING if sailing else NAV_STATUS_UNDER_WAY_ENGINE,
        length_m=spec.length_m,
        beam_m=spec.beam_m,
        name=spec.name,
    )
