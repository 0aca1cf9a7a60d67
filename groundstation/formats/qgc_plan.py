"""QGroundControl's `.plan` (JSON, version 1): the mission's SimpleItems and planned home
position, the geoFence (polygons and circles, each inclusion or exclusion, and a
breach return point) and the rally points, as QGroundControl saves them.

Item 0 of a vehicle's mission is home: it is the file's `plannedHomePosition`,
the items after it are `mission.items`. Complex items (surveys, corridor scans)
are QGroundControl's own and are refused with their key: QGroundControl
expands them into simple items when it uploads.
"""

from __future__ import annotations

import json
import math
from typing import Any

from groundstation.plan import FENCE_FRAME, Plan, PlanFileError, float32, home_item, rally_item
from sailcommon.gcslink import MissionItem, sailed_items
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["parse_qgc_plan", "format_qgc_plan"]

_INCLUSION = {True: M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, False: M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
_CIRCLE = {True: M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, False: M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION}


def _e7(value: float) -> int:
    return int(round(value * 1e7))


class _Reader:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, key: str, problem: str) -> PlanFileError:
        return PlanFileError(f"{self.source}: {key}: {problem}")

    def table(self, data: Any, key: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(key, f"must be an object, got {type(data).__name__}")
        return data

    def array(self, data: Any, key: str) -> list[Any]:
        if not isinstance(data, list):
            raise self.fail(key, f"must be an array, got {type(data).__name__}")
        return data

    def number(self, value: Any, key: str, *, allow_null: bool = False) -> float:
        if value is None and allow_null:
            return math.nan  # QGroundControl writes a NaN parameter ("unchanged") as null
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {json.dumps(value)}")
        return float(value)

    def whole(self, value: Any, key: str, limit: int) -> int:
        number = self.number(value, key)
        if number != int(number) or not 0 <= number <= limit:
            raise self.fail(key, f"must be a whole number 0..{limit}, got {json.dumps(value)}")
        return int(number)

    def flag(self, table: dict[str, Any], name: str, key: str, default: bool) -> bool:
        value = table.get(name, default)
        if not isinstance(value, bool):  # "false" or 0 must not silently flip a fence's meaning
            raise self.fail(f"{key}.{name}", f"must be true or false, got {json.dumps(value)}")
        return value

    def degrees_e7(self, value: float, key: str) -> int:
        """A MISSION_ITEM_INT x or y: degrees x 1e7 in an int32."""
        if not (math.isfinite(value) and abs(value) <= 214.0):
            raise self.fail(key, f"{value:g} does not fit MISSION_ITEM_INT (degrees x 1e7, within +-214)")
        return _e7(value)

    def position(self, value: Any, key: str, *, altitude: bool) -> tuple[float, float, float]:
        values = self.array(value, key)
        wanted = (3,) if altitude else (2, 3)
        if len(values) not in wanted:
            raise self.fail(key, f"must be [lat, lon{', alt' if altitude else ''}], got {json.dumps(values)}")
        lat = self.number(values[0], f"{key}[0]")
        lon = self.number(values[1], f"{key}[1]")
        alt = self.number(values[2], f"{key}[2]") if len(values) == 3 else 0.0
        if not (math.isfinite(lat) and -90 <= lat <= 90):
            raise self.fail(f"{key}[0]", f"latitude {lat:g} deg is outside -90..90")
        if not (math.isfinite(lon) and -180 <= lon <= 180):
            raise self.fail(f"{key}[1]", f"longitude {lon:g} deg is outside -180..180")
        if not math.isfinite(alt):
            raise self.fail(f"{key}[2]", "altitude must be finite")
        return lat, lon, alt


def _unique_keys(source: str) -> Any:
    def build(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        table: dict[str, Any] = {}
        for key, value in pairs:
            if key in table:
                raise PlanFileError(f"{source}: key {key!r} is given twice in one object")
            table[key] = value
        return table

    return build


def parse_qgc_plan(text: str, *, source: str) -> Plan:
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys(source))
    except RecursionError:
        raise PlanFileError(f"{source}: not a plan: nested too deeply") from None
    except json.JSONDecodeError as err:
        raise PlanFileError(f"{source}:{err.lineno}: not JSON: {err.msg} (column {err.colno})") from None
    read = _Reader(source)
    root = read.table(data, "the file")
    if root.get("fileType") != "Plan":
        raise read.fail("fileType", f'must be "Plan" for a QGroundControl plan, got {json.dumps(root.get("fileType"))}')
    where: dict[tuple[int, int], str] = {}
    mission: list[MissionItem] = []
    if "mission" in root:
        section = read.table(root["mission"], "mission")
        if "plannedHomePosition" in section:
            lat, lon, alt = read.position(section["plannedHomePosition"], "mission.plannedHomePosition", altitude=True)
            mission.append(home_item(lat, lon, alt))
            where[(M.MAV_MISSION_TYPE_MISSION, 0)] = f"{source}: mission.plannedHomePosition"
        for index, raw in enumerate(read.array(section.get("items", []), "mission.items")):
            key = f"mission.items[{index}]"
            entry = read.table(raw, key)
            if entry.get("type") != "SimpleItem":
                raise read.fail(
                    key,
                    f"item type {json.dumps(entry.get('type'))} is not supported (only SimpleItem; "
                    "QGroundControl expands surveys into simple items when it uploads)",
                )
            if not mission:
                raise read.fail("mission.plannedHomePosition", "is missing (it becomes mission item 0, home)")
            params = read.array(entry.get("params"), f"{key}.params")
            if len(params) != 7:
                raise read.fail(f"{key}.params", f"must hold 7 numbers, got {len(params)}")
            p = [read.number(v, f"{key}.params[{i}]", allow_null=i < 4) for i, v in enumerate(params)]
            seq = len(mission)
            mission.append(
                MissionItem(
                    seq=seq,
                    frame=read.whole(entry.get("frame"), f"{key}.frame", 255),
                    command=read.whole(entry.get("command"), f"{key}.command", 65535),
                    param1=float32(p[0]),
                    param2=float32(p[1]),
                    param3=float32(p[2]),
                    param4=float32(p[3]),
                    x=read.degrees_e7(p[4], f"{key}.params[4]"),
                    y=read.degrees_e7(p[5], f"{key}.params[5]"),
                    z=float32(p[6]),
                    autocontinue=1 if read.flag(entry, "autoContinue", key, True) else 0,
                )
            )
            where[(M.MAV_MISSION_TYPE_MISSION, seq)] = f"{source}: {key}"
    fence: list[MissionItem] = []
    if "geoFence" in root:
        section = read.table(root["geoFence"], "geoFence")
        for index, raw in enumerate(read.array(section.get("polygons", []), "geoFence.polygons")):
            key = f"geoFence.polygons[{index}]"
            entry = read.table(raw, key)
            vertices = read.array(entry.get("polygon"), f"{key}.polygon")
            if len(vertices) < 3:
                raise read.fail(f"{key}.polygon", f"a polygon needs at least 3 vertices, got {len(vertices)}")
            inclusion = read.flag(entry, "inclusion", key, True)
            for number, vertex in enumerate(vertices):
                lat, lon, _ = read.position(vertex, f"{key}.polygon[{number}]", altitude=False)
                where[(M.MAV_MISSION_TYPE_FENCE, len(fence))] = f"{source}: {key}.polygon[{number}]"
                fence.append(
                    MissionItem(
                        seq=len(fence),
                        frame=FENCE_FRAME,
                        command=_INCLUSION[inclusion],
                        param1=float(len(vertices)),
                        x=_e7(lat),
                        y=_e7(lon),
                    )
                )
        for index, raw in enumerate(read.array(section.get("circles", []), "geoFence.circles")):
            key = f"geoFence.circles[{index}]"
            entry = read.table(raw, key)
            circle = read.table(entry.get("circle"), f"{key}.circle")
            lat, lon, _ = read.position(circle.get("center"), f"{key}.circle.center", altitude=False)
            radius = read.number(circle.get("radius"), f"{key}.circle.radius")
            if not (math.isfinite(radius) and radius > 0):
                raise read.fail(f"{key}.circle.radius", f"must be positive, got {radius:g}")
            where[(M.MAV_MISSION_TYPE_FENCE, len(fence))] = f"{source}: {key}"
            fence.append(
                MissionItem(
                    seq=len(fence),
                    frame=FENCE_FRAME,
                    command=_CIRCLE[read.flag(entry, "inclusion", key, True)],
                    param1=float32(radius),
                    x=_e7(lat),
                    y=_e7(lon),
                )
            )
        if section.get("breachReturn") is not None:
            lat, lon, alt = read.position(section["breachReturn"], "geoFence.breachReturn", altitude=False)
            where[(M.MAV_MISSION_TYPE_FENCE, len(fence))] = f"{source}: geoFence.breachReturn"
            fence.append(
                MissionItem(
                    seq=len(fence),
                    frame=FENCE_FRAME,
                    command=M.MAV_CMD_NAV_FENCE_RETURN_POINT,
                    x=_e7(lat),
                    y=_e7(lon),
                    z=float32(alt),
                )
            )
    rally: list[MissionItem] = []
    if "rallyPoints" in root:
        section = read.table(root["rallyPoints"], "rallyPoints")
        for index, raw in enumerate(read.array(section.get("points", []), "rallyPoints.points")):
            lat, lon, alt = read.position(raw, f"rallyPoints.points[{index}]", altitude=True)
            where[(M.MAV_MISSION_TYPE_RALLY, index)] = f"{source}: rallyPoints.points[{index}]"
            rally.append(rally_item(index, _e7(lat), _e7(lon), alt))
    return Plan(mission=tuple(mission), fence=tuple(fence), rally=tuple(rally), where=where)


def _json_param(value: float) -> float | None:
    return None if not math.isfinite(value) else value


def format_qgc_plan(plan: Plan) -> str:
    """The plan as QGroundControl saves it. Raises PlanFileError for a fence QGroundControl cannot hold."""
    mission: dict[str, Any] = {
        "cruiseSpeed": 2,
        "firmwareType": M.MAV_AUTOPILOT_ARDUPILOTMEGA,
        "globalPlanAltitudeMode": 1,
        "hoverSpeed": 2,
        "items": [],
        "vehicleType": M.MAV_TYPE_SURFACE_BOAT,
        "version": 2,
    }
    if plan.mission:
        # A mission uploaded with no home item (MAVSDK's) is all sailed: its first item stands in for home here.
        home = plan.mission[0]
        mission["plannedHomePosition"] = [home.lat_deg, home.lon_deg, home.z]
        for item in sailed_items(plan.mission):
            mission["items"].append(
                {
                    "autoContinue": bool(item.autocontinue),
                    "command": item.command,
                    "doJumpId": item.seq,
                    "frame": item.frame,
                    "type": "SimpleItem",
                    "params": [_json_param(p) for p in (item.param1, item.param2, item.param3, item.param4)]
                    + [item.lat_deg, item.lon_deg, item.z],
                }
            )
    polygons: list[dict[str, Any]] = []
    circles: list[dict[str, Any]] = []
    fence: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    index = 0
    items = plan.fence
    while index < len(items):
        item = items[index]
        if item.command in _INCLUSION.values():
            count = int(item.param1) if math.isfinite(item.param1) and item.param1 >= 1 else 1
            run = items[index : index + count]
            polygons.append(
                {
                    "inclusion": item.command == _INCLUSION[True],
                    "version": 1,
                    "polygon": [[v.lat_deg, v.lon_deg] for v in run],
                }
            )
            index += count
            continue
        if item.command in _CIRCLE.values():
            circles.append(
                {
                    "circle": {"center": [item.lat_deg, item.lon_deg], "radius": item.param1},
                    "inclusion": item.command == _CIRCLE[True],
                    "version": 1,
                }
            )
        elif item.command == M.MAV_CMD_NAV_FENCE_RETURN_POINT:
            fence["breachReturn"] = [item.lat_deg, item.lon_deg, item.z]
        else:
            raise PlanFileError(f"fence item {item.seq}: command {item.command} has no place in a .plan geoFence")
        index += 1
    data = {
        "fileType": "Plan",
        "geoFence": fence,
        "groundStation": "QGroundControl",
        "mission": mission,
        "rallyPoints": {"points": [[r.lat_deg, r.lon_deg, r.z] for r in plan.rally], "version": 2},
        "version": 1,
    }
    return json.dumps(data, indent=4, allow_nan=False) + "\n"
