"""A scenario's `[[vessels]]` as the simulator takes them (sitl.traffic): each vessel given outright (a start,
a course and speed or waypoints), or by how it meets the vehicle (`approach`), which is worked out here.

    [[vessels]]
    mmsi = 235000001
    kind = "power"
    length_m = 10.0
    follows_rules = false
    [vessels.approach]
    course_rel_deg = 90.0   # its course, clockwise from the vehicle's expected course (180: head-on)
    speed_m_s = 3.0
    meet_s = 120.0          # seconds after the run begins (the release) at which the two would meet
    offset_m = 0.0          # where it is then: this far to the vehicle's starboard (negative: port)

The vehicle's expected track is a straight one from the start toward the first waypoint at the polar's
speed (a waypoint in the no-go zone: close-hauled, on the tack the start heading is nearer), with no
manoeuvre: the vessel is placed so that, with neither giving way, it would be `offset_m` to starboard of
the vehicle `meet_s` after the release. A sailing vessel met this way sails a course (course_deg) at the
polar's speed; `speed_m_s` is only for power vessels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from sailcommon.polar import Polar, reference_polar

__all__ = ["APPROACH_KEYS", "TrafficSetupError", "expected_track", "resolve_vessels"]

APPROACH_KEYS = ("course_rel_deg", "speed_m_s", "meet_s", "offset_m")
DEFAULT_NO_GO_RAD = math.radians(40.0)
"""the vehicle's NAV_NOGO_RAD default: a course closer to the wind than this is not expected"""


class TrafficSetupError(ValueError):
    """An approach that cannot be met: the message names the vessel and the key."""


def expected_track(
    *,
    start_xy_m: tuple[float, float],
    start_yaw_rad: float,
    goal_xy_m: tuple[float, float],
    wind_toward_rad: float,
    wind_speed_m_s: float,
    polar: Polar | None = None,
    no_go_rad: float = DEFAULT_NO_GO_RAD,
) -> tuple[float, float]:
    """(course rad ENU, speed m/s) the vehicle is expected to sail from its start toward the goal."""
    polar = polar or reference_polar()
    wind_from = wind_toward_rad + math.pi
    bearing = math.atan2(goal_xy_m[1] - start_xy_m[1], goal_xy_m[0] - start_xy_m[0])
    off_wind = math.remainder(bearing - wind_from, 2 * math.pi)
    course = bearing
    if abs(off_wind) < no_go_rad:  # a beat: the tack nearer the start heading
        candidates = (wind_from + no_go_rad + math.radians(5.0), wind_from - no_go_rad - math.radians(5.0))
        course = min(candidates, key=lambda c: abs(math.remainder(c - start_yaw_rad, 2 * math.pi)))
    return math.remainder(course, 2 * math.pi), _polar_speed(polar, course, wind_toward_rad, wind_speed_m_s)


def resolve_vessels(
    tables: object,
    *,
    where: str,
    start_xy_m: tuple[float, float],
    start_yaw_rad: float,
    goal_xy_m: tuple[float, float],
    wind_toward_rad: float,
    wind_speed_m_s: float,
    release_s: float,
) -> list[dict[str, Any]]:
    """The vessel tables with every `approach` worked out into x_m, y_m, course_deg (and speed_m_s for a power
    vessel); the rest is left to sitl.traffic.parse_vessels to check."""
    if not isinstance(tables, list):
        return tables  # type: ignore[return-value]  # parse_vessels says what is wrong
    resolved: list[dict[str, Any]] = []
    track: tuple[float, float] | None = None
    for index, table in enumerate(tables):
        if not isinstance(table, Mapping) or "approach" not in table:
            resolved.append(table)  # type: ignore[arg-type]
            continue
        here = f"{where}: vessels[{index}]"
        clash = sorted({"x_m", "y_m", "course_deg", "waypoints"} & set(table))
        if clash:
            raise TrafficSetupError(f"{here}.approach: give an approach or {clash[0]}, not both")
        if track is None:
            track = expected_track(
                start_xy_m=start_xy_m,
                start_yaw_rad=start_yaw_rad,
                goal_xy_m=goal_xy_m,
                wind_toward_rad=wind_toward_rad,
                wind_speed_m_s=wind_speed_m_s,
            )
        approach = table["approach"]
        if not isinstance(approach, Mapping):
            raise TrafficSetupError(f"{here}.approach: must be a table of {', '.join(APPROACH_KEYS)}")
        unknown = sorted(set(approach) - set(APPROACH_KEYS))
        if unknown:
            raise TrafficSetupError(f"{here}.approach.{unknown[0]}: unknown key (known: {', '.join(APPROACH_KEYS)})")
        numbers = {key: _number(approach, key, f"{here}.approach") for key in APPROACH_KEYS if key in approach}
        for key in ("course_rel_deg", "meet_s"):
            if key not in numbers:
                raise TrafficSetupError(f"{here}.approach.{key}: required")
        if not 0.0 < numbers["meet_s"] <= 86400.0:
            raise TrafficSetupError(f"{here}.approach.meet_s: must be > 0 and <= 86400 s, got {numbers['meet_s']}")
        kind = table.get("kind")
        if kind == "power":
            if "speed_m_s" not in numbers:
                raise TrafficSetupError(f"{here}.approach.speed_m_s: required for a power vessel")
            speed = numbers["speed_m_s"]
        elif "speed_m_s" in numbers:
            raise TrafficSetupError(f"{here}.approach.speed_m_s: a sailing vessel sails at its polar's speed")
        else:
            # the reference polar: sitl sails its sailing vessels by the same one
            course = track[0] - math.radians(numbers["course_rel_deg"])
            speed = _polar_speed(reference_polar(), course, wind_toward_rad, wind_speed_m_s)
        own_course, own_speed = track
        course = own_course - math.radians(numbers["course_rel_deg"])  # clockwise from ours: ENU subtracts
        meet_t = release_s + numbers["meet_s"]
        meet_x = start_xy_m[0] + own_speed * numbers["meet_s"] * math.cos(own_course)
        meet_y = start_xy_m[1] + own_speed * numbers["meet_s"] * math.sin(own_course)
        offset = numbers.get("offset_m", 0.0)
        meet_x += offset * math.sin(own_course)  # starboard of a course theta, ENU: (sin, -cos)
        meet_y -= offset * math.cos(own_course)
        x = meet_x - speed * meet_t * math.cos(course)
        y = meet_y - speed * meet_t * math.sin(course)
        explicit = {key: value for key, value in table.items() if key != "approach"}
        explicit.update(x_m=x, y_m=y, course_deg=math.degrees(math.remainder(course, 2 * math.pi)))
        if kind == "power":
            explicit["speed_m_s"] = speed
        resolved.append(explicit)
    return resolved


def _polar_speed(polar: Polar, course_rad: float, wind_toward_rad: float, wind_speed_m_s: float) -> float:
    """The polar's speed on a course (ENU) in this wind, at most the polar's strongest wind."""
    twa = abs(math.remainder(course_rad - (wind_toward_rad + math.pi), 2 * math.pi))
    return float(polar.boat_speed_m_s(twa_rad=twa, tws_m_s=min(wind_speed_m_s, float(polar.tws_m_s[-1]))))


def _number(table: Mapping[str, Any], key: str, where: str) -> float:
    value = table[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TrafficSetupError(f"{where}.{key}: must be a finite number, got {value!r}")
    if abs(value) > 1e6:
        raise TrafficSetupError(f"{where}.{key}: must be within 1e6, got {value!r}")
    return float(value)
