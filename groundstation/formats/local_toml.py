"""The local-metres plan (TOML): waypoints and obstacles in metres East (x) and North (y)
of the home point, the way the seed paper states its targets. The scenario files
reuse it: their other tables (`[environment]`, `[start]`, `[run]`, ...) are not
the plan's and are skipped here. docs/groundstation.md documents every key.

    [home]                    # optional: default, the vehicle's home (HOME_POSITION)
    lat_deg = 47.2667
    lon_deg = 8.6667
    alt_m = 0.0

    [[waypoints]]             # in order; kind = "waypoint" (default), "loiter", "rtl" or "speed"
    x_m = 40.0
    y_m = 40.0
    acceptance_radius_m = 5.0 # optional, 0 or absent: the vehicle's default
    hold_s = 0.0              # optional

    [[waypoints]]             # a speed cap from here on (DO_CHANGE_SPEED: the sail depowers above it)
    kind = "speed"
    speed_m_s = 0.8           # > 0; -2: no cap (the sail law's full drive)

    [[obstacles]]             # circular exclusion zones (the paper's obstacles)
    x_m = 60.0
    y_m = 30.0
    radius_m = 5.0

    [[fence.polygons]]        # polygons: exclusion unless inclusion = true
    inclusion = true
    vertices_m = [[-20.0, -20.0], [120.0, -20.0], [120.0, 80.0], [-20.0, 80.0]]

    [[fence.circles]]         # circles with an explicit inclusion flag
    inclusion = true
    x_m = 0.0
    y_m = 0.0
    radius_m = 300.0

    [fence.return_point]      # optional: where to go on a breach
    x_m = 0.0
    y_m = 0.0

    [[rally]]                 # rally points
    x_m = 0.0
    y_m = -20.0
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable
from typing import Any

from groundstation.plan import FENCE_FRAME, WAYPOINT_FRAME, Plan, PlanFileError, float32, home_item, rally_item
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem, sailed_items
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["parse_local_toml", "format_local_toml", "HomeProvider", "SCENARIO_TABLES", "TableReader"]

HomeProvider = Callable[[], tuple[float, float, float]]
"""-> (lat_deg, lon_deg, alt_m) of the vehicle's home, asked only when the file gives none"""

PLAN_KEYS = ("home", "waypoints", "obstacles", "fence", "rally")
# Keys of the scenario format (docs/scenarios.md) that a plan reader passes over.
SCENARIO_TABLES = (
    "name",
    "description",
    "environment",
    "start",
    "run",
    "params",
    "vehicle",
    "pass",
    "expect",
    "vessels",
)
_KINDS = {
    "waypoint": M.MAV_CMD_NAV_WAYPOINT,
    "loiter": M.MAV_CMD_NAV_LOITER_UNLIM,
    "rtl": M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    "speed": M.MAV_CMD_DO_CHANGE_SPEED,
}
_GROUND_SPEED = 1.0  # DO_CHANGE_SPEED param1, as QGroundControl and MAVSDK send it for a rover or a boat
_NO_SPEED_CAP = -2.0  # DO_CHANGE_SPEED param2: back to the default
_KIND_NAMES = {command: name for name, command in _KINDS.items()}


class TableReader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> PlanFileError:
        return PlanFileError(f"{self.source}: {key}: {problem}")

    def keys(self, table: dict[str, Any], key: str, allowed: tuple[str, ...], required: tuple[str, ...] = ()) -> None:
        for name in table:
            if name not in allowed:
                close = difflib.get_close_matches(name, allowed, n=1, cutoff=0.5)
                hint = f" (did you mean {close[0]!r}?)" if close else f" (known: {', '.join(allowed)})"
                raise self.fail(f"{key}.{name}" if key else name, f"unknown key{hint}")
        for name in required:
            if name not in table:
                raise self.fail(key, f"{name} is missing")

    def table(self, value: Any, key: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, got {value!r}")
        return value

    def tables(self, value: Any, key: str) -> list[dict[str, Any]]:
        if not isinstance(value, list):
            raise self.fail(key, f"must be an array of tables ([[{key}]]), got {value!r}")
        return [self.table(entry, f"{key}[{index}]") for index, entry in enumerate(value)]

    def number(
        self,
        table: dict[str, Any],
        name: str,
        key: str,
        *,
        default: float | None = None,
        minimum: float | None = None,
        positive: bool = False,
        limit: float = 1e7,
    ) -> float:
        if name not in table:
            if default is None:
                raise self.fail(key, f"{name} is missing")
            return default
        value = table[name]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(f"{key}.{name}", f"must be a number, got {value!r}")
        value = float(value)
        if not math.isfinite(value) or abs(value) > limit:
            raise self.fail(f"{key}.{name}", f"{value!r} is not a finite number within +-{limit:g}")
        if positive and value <= 0:
            raise self.fail(f"{key}.{name}", f"must be positive, got {value:g}")
        if minimum is not None and value < minimum:
            raise self.fail(f"{key}.{name}", f"must be >= {minimum:g}, got {value:g}")
        return value

    def flag(self, table: dict[str, Any], name: str, key: str, default: bool) -> bool:
        value = table.get(name, default)
        if not isinstance(value, bool):
            raise self.fail(f"{key}.{name}", f"must be true or false, got {value!r}")
        return value


def parse_local_toml(text: str, *, source: str, home: HomeProvider | None = None) -> Plan:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise PlanFileError(f"{source}: not TOML: {err}") from None
    read = TableReader(source)
    read.keys(data, "", PLAN_KEYS + SCENARIO_TABLES)
    if "home" in data:
        table = read.table(data["home"], "home")
        read.keys(table, "home", ("lat_deg", "lon_deg", "alt_m"), ("lat_deg", "lon_deg"))
        lat = read.number(table, "lat_deg", "home", limit=89.999999)  # the local frame needs a pole-free home
        lon = read.number(table, "lon_deg", "home", limit=180)
        alt = read.number(table, "alt_m", "home", default=0.0, limit=1e5)
    elif home is not None:
        lat, lon, alt = home()
    else:
        raise read.fail(
            "home", "is missing, and there is no vehicle to ask for its home (give [home] lat_deg, lon_deg)"
        )
    try:
        frame = LocalFrame(lat, lon, alt)
    except ValueError as err:
        raise read.fail("home", str(err)) from None
    where: dict[tuple[int, int], str] = {(M.MAV_MISSION_TYPE_MISSION, 0): f"{source}: home"}

    def point(table: dict[str, Any], key: str) -> tuple[int, int]:
        x = read.number(table, "x_m", key, limit=1e6)
        y = read.number(table, "y_m", key, limit=1e6)
        lat_deg, lon_deg, _ = frame.to_geodetic(x, y, 0.0)
        return int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7))

    mission = [home_item(lat, lon, alt)]
    for index, entry in enumerate(read.tables(data.get("waypoints", []), "waypoints")):
        key = f"waypoints[{index}]"
        kind = entry.get("kind", "waypoint")
        if not isinstance(kind, str) or kind not in _KINDS:
            raise read.fail(f"{key}.kind", f"must be one of {', '.join(_KINDS)}, got {kind!r}")
        seq = len(mission)
        where[(M.MAV_MISSION_TYPE_MISSION, seq)] = f"{source}: {key}"
        if kind == "rtl":
            read.keys(entry, key, ("kind",))
            mission.append(MissionItem(seq=seq, frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_NAV_RETURN_TO_LAUNCH))
            continue
        if kind == "speed":
            read.keys(entry, key, ("kind", "speed_m_s"), ("speed_m_s",))
            speed = read.number(entry, "speed_m_s", key, limit=50.0)
            if not (speed > 0 or speed == _NO_SPEED_CAP):
                raise read.fail(f"{key}.speed_m_s", f"must be > 0 (a cap, m/s) or -2 (no cap), got {speed!r}")
            mission.append(
                MissionItem(
                    seq=seq,
                    frame=M.MAV_FRAME_MISSION,
                    command=M.MAV_CMD_DO_CHANGE_SPEED,
                    param1=_GROUND_SPEED,
                    param2=float32(speed),
                    param3=-1.0,
                )
            )
            continue
        allowed = ("kind", "x_m", "y_m", "z_m") + (
            ("acceptance_radius_m", "hold_s") if kind == "waypoint" else ("radius_m",)
        )
        read.keys(entry, key, allowed, ("x_m", "y_m"))
        x, y = point(entry, key)
        z = read.number(entry, "z_m", key, default=0.0, limit=1e5)
        if kind == "waypoint":
            p1 = read.number(entry, "hold_s", key, default=0.0, minimum=0.0)
            p2 = read.number(entry, "acceptance_radius_m", key, default=0.0, minimum=0.0)
            p3 = 0.0
        else:
            p1, p2 = 0.0, 0.0
            p3 = read.number(entry, "radius_m", key, default=0.0, minimum=0.0)
        mission.append(
            MissionItem(
                seq=seq,
                frame=WAYPOINT_FRAME,
                command=_KINDS[kind],
                param1=float32(p1),
                param2=float32(p2),
                param3=float32(p3),
                x=x,
                y=y,
                z=float32(z),
            )
        )

    fence: list[MissionItem] = []

    def add_fence(key: str, command: int, x: int, y: int, param1: float = 0.0) -> None:
        where[(M.MAV_MISSION_TYPE_FENCE, len(fence))] = f"{source}: {key}"
        fence.append(MissionItem(seq=len(fence), frame=FENCE_FRAME, command=command, param1=float32(param1), x=x, y=y))

    fence_table = read.table(data.get("fence", {}), "fence")
    read.keys(fence_table, "fence", ("polygons", "circles", "return_point"))
    for index, entry in enumerate(read.tables(fence_table.get("polygons", []), "fence.polygons")):
        key = f"fence.polygons[{index}]"
        read.keys(entry, key, ("inclusion", "vertices_m"), ("vertices_m",))
        inclusion = read.flag(entry, "inclusion", key, False)
        vertices = entry["vertices_m"]
        if not isinstance(vertices, list) or len(vertices) < 3:
            raise read.fail(f"{key}.vertices_m", f"a polygon needs at least 3 vertices [x_m, y_m], got {vertices!r}")
        command = (
            M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
        )
        for number, vertex in enumerate(vertices):
            vertex_key = f"{key}.vertices_m[{number}]"
            if not isinstance(vertex, list) or len(vertex) != 2:
                raise read.fail(vertex_key, f"must be [x_m, y_m], got {vertex!r}")
            add_fence(
                vertex_key,
                command,
                *point({"x_m": vertex[0], "y_m": vertex[1]}, vertex_key),
                param1=float(len(vertices)),
            )
    for index, entry in enumerate(read.tables(fence_table.get("circles", []), "fence.circles")):
        key = f"fence.circles[{index}]"
        read.keys(entry, key, ("inclusion", "x_m", "y_m", "radius_m"), ("x_m", "y_m", "radius_m"))
        inclusion = read.flag(entry, "inclusion", key, False)
        radius = read.number(entry, "radius_m", key, positive=True)
        add_fence(
            key,
            M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION if inclusion else M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            *point(entry, key),
            param1=radius,
        )
    for index, entry in enumerate(read.tables(data.get("obstacles", []), "obstacles")):
        key = f"obstacles[{index}]"
        read.keys(entry, key, ("x_m", "y_m", "radius_m"), ("x_m", "y_m", "radius_m"))
        radius = read.number(entry, "radius_m", key, positive=True)
        add_fence(key, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, *point(entry, key), param1=radius)
    if "return_point" in fence_table:
        entry = read.table(fence_table["return_point"], "fence.return_point")
        read.keys(entry, "fence.return_point", ("x_m", "y_m"), ("x_m", "y_m"))
        add_fence("fence.return_point", M.MAV_CMD_NAV_FENCE_RETURN_POINT, *point(entry, "fence.return_point"))

    rally = []
    for index, entry in enumerate(read.tables(data.get("rally", []), "rally")):
        key = f"rally[{index}]"
        read.keys(entry, key, ("x_m", "y_m", "z_m"), ("x_m", "y_m"))
        x, y = point(entry, key)
        where[(M.MAV_MISSION_TYPE_RALLY, index)] = f"{source}: {key}"
        rally.append(rally_item(index, x, y, read.number(entry, "z_m", key, default=0.0, limit=1e5)))
    return Plan(mission=tuple(mission), fence=tuple(fence), rally=tuple(rally), where=where)


# -- writing ------------------------------------------------------------------------------------


def _metres(frame: LocalFrame, item: MissionItem) -> tuple[str, str]:
    """x_m, y_m as the shortest decimals that convert back to the item's exact degE7 position."""
    x, y, _ = frame.to_local(item.lat_deg, item.lon_deg, 0.0)
    for decimals in range(2, 12):
        xr, yr = round(x, decimals), round(y, decimals)
        lat, lon, _ = frame.to_geodetic(xr, yr, 0.0)
        if (int(round(lat * 1e7)), int(round(lon * 1e7))) == (item.x, item.y):
            return _decimal(xr), _decimal(yr)
    return repr(x), repr(y)


def _decimal(value: float) -> str:
    text = repr(float(value))
    return "0.0" if text == "-0.0" else text


def _value(value: float) -> str:
    from groundstation.formats.wpl import number_text

    text = number_text(value)
    return text + ".0" if text.lstrip("-").isdigit() else text


def _unsupported(kind: str, item: MissionItem, why: str) -> PlanFileError:
    return PlanFileError(
        f"{kind} item {item.seq} (command {item.command}) cannot be written in local metres: {why}; "
        "save it as .plan or .waypoints instead"
    )


def format_local_toml(plan: Plan, *, name: str | None = None) -> str:
    if not plan.mission:
        raise PlanFileError("a local-metres file needs the home point (mission item 0); the mission is empty")
    home = plan.mission[0]
    frame = LocalFrame(home.lat_deg, home.lon_deg, home.z)
    lines = []
    if name:
        lines += [f"name = {_quote(name)}", ""]
    lines += ["[home]", f"lat_deg = {home.lat_deg!r}", f"lon_deg = {home.lon_deg!r}", f"alt_m = {_value(home.z)}"]
    for item in sailed_items(plan.mission):  # all of them when item 0 is no home (a MAVSDK upload)
        lines += ["", "[[waypoints]]"]
        if item.command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            lines.append('kind = "rtl"')
            continue
        if item.command == M.MAV_CMD_DO_CHANGE_SPEED:
            if (item.frame, item.param1, item.param3) != (M.MAV_FRAME_MISSION, _GROUND_SPEED, -1.0) or not (
                item.param2 > 0 or item.param2 == _NO_SPEED_CAP
            ):
                raise _unsupported("mission", item, "a speed change other than a ground-speed cap has no key here")
            lines += ['kind = "speed"', f"speed_m_s = {_value(item.param2)}"]
            continue
        if item.command not in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_UNLIM):
            raise _unsupported("mission", item, "only waypoints, loiter and RTL are")
        if (
            item.frame != WAYPOINT_FRAME
            or item.autocontinue != 1
            or item.param4 != 0
            or any(not math.isfinite(p) for p in (item.param1, item.param2, item.param3))
        ):
            raise _unsupported(
                "mission",
                item,
                f"frame {item.frame}, autocontinue {item.autocontinue} or its parameters have no key here",
            )
        x, y = _metres(frame, item)
        if item.command == M.MAV_CMD_NAV_LOITER_UNLIM:
            if item.param1 or item.param2:
                raise _unsupported("mission", item, "loiter parameters 1-2 have no key here")
            lines.append('kind = "loiter"')
        elif item.param3:
            raise _unsupported("mission", item, "waypoint parameter 3 has no key here")
        lines += [f"x_m = {x}", f"y_m = {y}"]
        if item.z:
            lines.append(f"z_m = {_value(item.z)}")
        if item.command == M.MAV_CMD_NAV_WAYPOINT:
            if item.param2:
                lines.append(f"acceptance_radius_m = {_value(item.param2)}")
            if item.param1:
                lines.append(f"hold_s = {_value(item.param1)}")
        elif item.param3:
            lines.append(f"radius_m = {_value(item.param3)}")
    polygons, circles, obstacles, return_point = [], [], [], []
    index = 0
    while index < len(plan.fence):
        item = plan.fence[index]
        if item.frame != FENCE_FRAME or item.z or item.param2 or item.param3 or item.param4:
            raise _unsupported("fence", item, f"frame {item.frame} or its extra parameters have no key here")
        if item.command in (M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION):
            count = int(item.param1) if math.isfinite(item.param1) and item.param1 >= 1 else 1
            run = plan.fence[index : index + count]
            vertices = ", ".join("[{}, {}]".format(*_metres(frame, v)) for v in run)
            inclusion = item.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
            polygons += [
                "",
                "[[fence.polygons]]",
                f"inclusion = {'true' if inclusion else 'false'}",
                f"vertices_m = [{vertices}]",
            ]
            index += count
            continue
        x, y = _metres(frame, item)
        if item.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION:
            circles += [
                "",
                "[[fence.circles]]",
                "inclusion = true",
                f"x_m = {x}",
                f"y_m = {y}",
                f"radius_m = {_value(item.param1)}",
            ]
        elif item.command == M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION:
            obstacles += ["", "[[obstacles]]", f"x_m = {x}", f"y_m = {y}", f"radius_m = {_value(item.param1)}"]
        elif item.command == M.MAV_CMD_NAV_FENCE_RETURN_POINT:
            return_point += ["", "[fence.return_point]", f"x_m = {x}", f"y_m = {y}"]
        else:
            raise _unsupported("fence", item, "not a fence command")
        index += 1
    lines += polygons + circles + obstacles + return_point
    for item in plan.rally:
        x, y = _metres(frame, item)
        lines += ["", "[[rally]]", f"x_m = {x}", f"y_m = {y}"] + ([f"z_m = {_value(item.z)}"] if item.z else [])
    return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
