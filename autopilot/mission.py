"""Missions and fences: items as the MAVLink mission protocol carries them, their
validation with the precise MAV_MISSION_RESULT, the fence geometry, persistence.

Item 0 of a mission is the home position, as in ArduPilot (ground stations
treat it so); the boat navigates items 1.. . Supported mission commands:
NAV_WAYPOINT (param1 hold s, param2 acceptance radius m, 0 = default),
NAV_LOITER_UNLIM, NAV_RETURN_TO_LAUNCH and DO_CHANGE_SPEED (param1 speed type
0 or 1, param2 the speed cap m/s, -1 no change, -2 no cap; applied as the
mission reaches it: autopilot.core.requests.set_speed_cap). Fence items:
NAV_FENCE_POLYGON_VERTEX_INCLUSION / _EXCLUSION (param1 = vertex count, the
vertices of one polygon consecutive), NAV_FENCE_CIRCLE_INCLUSION / _EXCLUSION
(param1 = radius m) and NAV_FENCE_RETURN_POINT.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import reprlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sailcommon.atomic_file import write_atomically
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import (
    FENCE_CIRCLE_COMMANDS,
    FENCE_COMMANDS,
    FENCE_POLYGON_COMMANDS,
    GLOBAL_FRAMES,
    MissionItem,
    is_home_item,
    sailed_items,
)
from sailcommon.mavlink_setup import float32, mavlink

__all__ = [
    "MissionItem",
    "ItemError",
    "Fence",
    "LocalFence",
    "Circle",
    "Polygon",
    "validate_item",
    "validate_mission",
    "fence_from_items",
    "StoredPlans",
    "point_in_polygon",
]

M = mavlink
DO_COMMANDS = {M.MAV_CMD_DO_CHANGE_SPEED}
"""done as the mission reaches them, then on to the next item: nothing to sail to"""
MISSION_COMMANDS = {M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_UNLIM, M.MAV_CMD_NAV_RETURN_TO_LAUNCH} | DO_COMMANDS
POSITIONLESS_COMMANDS = {M.MAV_CMD_NAV_RETURN_TO_LAUNCH} | DO_COMMANDS
SPEED_NO_CHANGE = -1.0
SPEED_DEFAULT = -2.0
"""DO_CHANGE_SPEED's param2 for 'no change' and 'back to the default' (MAVLink's values); here no cap"""
MAX_SPEED_CAP_M_S = 50.0
SPEED_TYPES = (0, 1)
"""DO_CHANGE_SPEED param1: airspeed, ground speed (MAV_CMD_DO_CHANGE_SPEED); either caps the boat's speed"""


def speed_cap_problem(speed_type: float, speed_m_s: float) -> tuple[int, str] | None:
    """Why a DO_CHANGE_SPEED cannot be done, as (the parameter's index 1 or 2, the reason); None if it can."""
    if speed_type not in SPEED_TYPES:
        return 1, f"speed type {speed_type!r} is not 0 (airspeed) or 1 (ground speed): a boat caps its speed only"
    if speed_m_s in (SPEED_NO_CHANGE, SPEED_DEFAULT):
        return None
    if not (math.isfinite(speed_m_s) and 0 < speed_m_s <= MAX_SPEED_CAP_M_S):
        return 2, (f"speed {speed_m_s!r} m/s must be > 0 and <= {MAX_SPEED_CAP_M_S:g} (-1: no change, -2: no cap)")
    return None


MAX_ITEMS = 500


class ItemError(ValueError):
    """An item or a whole plan is refused: `result` is the MAV_MISSION_RESULT, the text says why."""

    def __init__(self, result: int, text: str) -> None:
        super().__init__(text)
        self.result = result


def _degrees_text(value_e7: int) -> str:
    # sailcommon.gcslink maps a NaN, infinite or wild float coordinate to +-2e9 (200 deg): say so, not "200.0".
    if abs(value_e7) == 2_000_000_000:
        return "(not a finite number of degrees)"
    return f"{value_e7 * 1e-7:g} deg"


def validate_home_item(item: MissionItem) -> None:
    """Item 0 of a mission when it is the home (sailcommon.gcslink.is_home_item; any other item 0 is sailed and
    checked as every item is): the vehicle sets its own home at the arm, so only what no home can be is
    refused (ground stations send 0, 0 for 'unknown')."""
    if not -90e7 <= item.x <= 90e7:
        raise ItemError(M.MAV_MISSION_INVALID_PARAM5_X, f"item 0 (home): latitude {item.x * 1e-7:g} is out of range")
    if not -180e7 <= item.y <= 180e7:
        raise ItemError(M.MAV_MISSION_INVALID_PARAM6_Y, f"item 0 (home): longitude {item.y * 1e-7:g} is out of range")
    if not math.isfinite(item.z):
        raise ItemError(M.MAV_MISSION_INVALID_PARAM7, f"item 0 (home): altitude {item.z!r} is not finite")


def validate_item(item: MissionItem, *, mission_type: int) -> None:
    """Raise ItemError with the precise MAV_MISSION_RESULT for an item that cannot be flown."""
    commands = FENCE_COMMANDS if mission_type == M.MAV_MISSION_TYPE_FENCE else MISSION_COMMANDS
    if item.command not in commands:
        raise ItemError(
            M.MAV_MISSION_UNSUPPORTED,
            f"item {item.seq}: command {item.command} is not supported in a {'fence' if mission_type else 'mission'}",
        )
    positionless = item.command in POSITIONLESS_COMMANDS
    if not positionless and item.frame not in GLOBAL_FRAMES:
        raise ItemError(M.MAV_MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} is not a global frame")
    if positionless and item.frame not in GLOBAL_FRAMES | {M.MAV_FRAME_MISSION}:
        raise ItemError(M.MAV_MISSION_UNSUPPORTED_FRAME, f"item {item.seq}: frame {item.frame} not supported")
    if not positionless:
        lat, lon = item.lat_deg, item.lon_deg
        if not (math.isfinite(lat) and -90.0 <= lat <= 90.0) or (item.x == 0 and item.y == 0):
            raise ItemError(
                M.MAV_MISSION_INVALID_PARAM5_X, f"item {item.seq}: latitude {_degrees_text(item.x)} is not a position"
            )
        if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            raise ItemError(
                M.MAV_MISSION_INVALID_PARAM6_Y, f"item {item.seq}: longitude {_degrees_text(item.y)} is out of range"
            )
        if not math.isfinite(item.z):
            raise ItemError(M.MAV_MISSION_INVALID_PARAM7, f"item {item.seq}: altitude {item.z!r} is not finite")
    if item.command == M.MAV_CMD_NAV_WAYPOINT:
        if not (math.isnan(item.param1) or item.param1 >= 0) or math.isinf(item.param1):
            raise ItemError(M.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: hold time {item.param1!r} s must be >= 0")
        if not (math.isnan(item.param2) or item.param2 >= 0) or math.isinf(item.param2):
            raise ItemError(
                M.MAV_MISSION_INVALID_PARAM2,
                f"item {item.seq}: acceptance radius {item.param2!r} m must be >= 0 (0: default)",
            )
    if item.command == M.MAV_CMD_DO_CHANGE_SPEED and (problem := speed_cap_problem(item.param1, item.param2)):
        index, why = problem
        result = M.MAV_MISSION_INVALID_PARAM1 if index == 1 else M.MAV_MISSION_INVALID_PARAM2
        raise ItemError(result, f"item {item.seq}: change speed: {why}")
    if item.command in FENCE_CIRCLE_COMMANDS and not (math.isfinite(item.param1) and item.param1 > 0):
        raise ItemError(
            M.MAV_MISSION_INVALID_PARAM1, f"item {item.seq}: fence circle radius {item.param1!r} m must be > 0"
        )
    if item.command in FENCE_POLYGON_COMMANDS and not (
        math.isfinite(item.param1) and item.param1 >= 3 and item.param1 == int(item.param1)
    ):
        raise ItemError(
            M.MAV_MISSION_INVALID_PARAM1,
            f"item {item.seq}: a fence polygon needs at least 3 vertices, param1 says {item.param1!r}",
        )


@dataclasses.dataclass(frozen=True, slots=True)
class Circle:
    center_lat_deg: float
    center_lon_deg: float
    radius_m: float
    inclusion: bool


@dataclasses.dataclass(frozen=True, slots=True)
class Polygon:
    vertices_deg: tuple[tuple[float, float], ...]
    inclusion: bool


@dataclasses.dataclass(frozen=True, slots=True)
class Fence:
    circles: tuple[Circle, ...] = ()
    polygons: tuple[Polygon, ...] = ()
    return_point_deg: tuple[float, float] | None = None

    @property
    def empty(self) -> bool:
        return not (self.circles or self.polygons)

    def localized(self, frame: LocalFrame) -> LocalFence:
        """The zones in a local frame, converted once (a geodetic conversion is tens of microseconds: too slow for every vertex at every frame)."""
        return LocalFence(
            circles=tuple(
                (*frame.to_local(c.center_lat_deg, c.center_lon_deg, 0.0)[:2], c.radius_m, c.inclusion)
                for c in self.circles
            ),
            polygons=tuple(
                (tuple(frame.to_local(lat, lon, 0.0)[:2] for lat, lon in p.vertices_deg), p.inclusion)
                for p in self.polygons
            ),
        )

    def breached_by(self, lat_deg: float, lon_deg: float, frame: LocalFrame) -> str | None:
        """A sentence naming the zone a point violates, or None."""
        x, y, _ = frame.to_local(lat_deg, lon_deg, 0.0)
        return self.localized(frame).breached_by_xy(x, y)


@dataclasses.dataclass(frozen=True, slots=True)
class LocalFence:
    circles: tuple[tuple[float, float, float, bool], ...] = ()
    polygons: tuple[tuple[tuple[tuple[float, float], ...], bool], ...] = ()

    def breached_by_xy(self, x: float, y: float) -> str | None:
        for i, (cx, cy, radius, inclusion) in enumerate(self.circles):
            if (math.hypot(x - cx, y - cy) < radius) != inclusion:
                return f"{'outside inclusion' if inclusion else 'inside exclusion'} circle {i + 1}"
        for i, (vertices, inclusion) in enumerate(self.polygons):
            if point_in_polygon((x, y), vertices) != inclusion:
                return f"{'outside inclusion' if inclusion else 'inside exclusion'} polygon {i + 1}"
        return None


def point_in_polygon(point: tuple[float, float], vertices: Sequence[tuple[float, float]]) -> bool:
    """Even-odd rule."""
    x, y = point
    inside = False
    count = len(vertices)
    for i in range(count):
        x1, y1 = vertices[i]
        x2, y2 = vertices[(i + 1) % count]
        if (y1 > y) != (y2 > y) and x < x1 + (y - y1) * (x2 - x1) / (y2 - y1):
            inside = not inside
    return inside


def points_in_polygon(points_xy: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """(P,) point_in_polygon for many points at once: the same even-odd rule, vectorised."""
    points, corners = np.asarray(points_xy, dtype=float).reshape(-1, 2), np.asarray(vertices, dtype=float)
    x, y = points[:, 0:1], points[:, 1:2]
    x1, y1 = corners[:, 0], corners[:, 1]
    x2, y2 = np.roll(x1, -1), np.roll(y1, -1)
    straddles = (y1 > y) != (y2 > y)
    rise = np.where(straddles, y2 - y1, 1.0)  # (an edge that does not straddle the point's y never counts)
    crossings = straddles & (x < x1 + (y - y1) * (x2 - x1) / rise)
    return np.count_nonzero(crossings, axis=1) % 2 == 1


def fence_from_items(items: Sequence[MissionItem]) -> Fence:
    """Group validated fence items into zones; ItemError for broken polygon runs."""
    circles: list[Circle] = []
    polygons: list[Polygon] = []
    return_point = None
    index = 0
    while index < len(items):
        item = items[index]
        if item.command in FENCE_CIRCLE_COMMANDS:
            circles.append(
                Circle(item.lat_deg, item.lon_deg, item.param1, item.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION)
            )
            index += 1
        elif item.command in FENCE_POLYGON_COMMANDS:
            count = int(item.param1)
            run = items[index : index + count]
            if len(run) < count or any(v.command != item.command or int(v.param1) != count for v in run):
                raise ItemError(
                    M.MAV_MISSION_INVALID_PARAM1,
                    f"item {item.seq}: polygon of {count} vertices is not followed by {count - 1} more "
                    "vertices of the same polygon",
                )
            polygons.append(
                Polygon(
                    tuple((v.lat_deg, v.lon_deg) for v in run),
                    item.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                )
            )
            index += count
        else:
            return_point = (item.lat_deg, item.lon_deg)
            index += 1
    return Fence(tuple(circles), tuple(polygons), return_point)


def validate_mission(items: Sequence[MissionItem], fence: Fence, frame: LocalFrame | None) -> None:
    """Whole-plan checks: no waypoint inside an exclusion zone or outside the inclusion zone.

    Any local frame near the plan serves for the geometry: before the first GPS
    fix the first waypoint is used as the origin."""
    sailed = sailed_items(items)
    positioned = [i for i in sailed if i.command not in POSITIONLESS_COMMANDS]
    if fence.empty or not positioned:
        return
    local = fence.localized(frame or LocalFrame(positioned[0].lat_deg, positioned[0].lon_deg))
    frame = frame or LocalFrame(positioned[0].lat_deg, positioned[0].lon_deg)
    for item in sailed:
        if item.command in POSITIONLESS_COMMANDS:
            continue
        x, y, _ = frame.to_local(item.lat_deg, item.lon_deg, 0.0)
        breach = local.breached_by_xy(x, y)
        if breach:
            raise ItemError(M.MAV_MISSION_DENIED, f"item {item.seq} lies {breach} of the fence")


class StateFileError(ValueError):
    """A state file that cannot be used: the message names the file and the reason."""


@dataclasses.dataclass(frozen=True, slots=True)
class StoredPlans:
    """What the vehicle keeps across restarts, written atomically."""

    mission: tuple[MissionItem, ...] = ()
    fence_items: tuple[MissionItem, ...] = ()
    parameters: dict | None = None

    def save(self, path: Path) -> None:
        data = {
            "version": 1,
            "mission": [i.to_json() for i in self.mission],
            "fence": [i.to_json() for i in self.fence_items],
            "parameters": self.parameters or {},
        }
        write_atomically(path, json.dumps(data, indent=1))

    @staticmethod
    def load(path: Path) -> StoredPlans:
        """The stored plans, or none for a file that is not there yet; StateFileError for one that cannot be
        read or is not a state file (refused at start-up: silently starting empty would lose the mission)."""
        if not path.exists():
            StoredPlans.check_writable(path)
            return StoredPlans()
        try:
            text = path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise StateFileError(f"state file {path}: cannot be read: {err}") from None

        def unusable(why: str) -> StateFileError:
            return StateFileError(f"state file {path}: not usable ({why}); move it away to start empty")

        try:
            data = json.loads(text)
        except RecursionError:  # json reads nested arrays and objects recursively
            raise unusable("nested too deeply") from None
        except ValueError as err:  # JSONDecodeError names the line and column; int() refuses 4300+ digits
            raise unusable(f"not JSON: {err}") from None
        # bool is an int in Python: `"version": true` is not version 1.
        if not isinstance(data, dict) or isinstance(data.get("version"), bool) or data.get("version") != 1:
            raise unusable("not a version 1 state file")
        parameters = data.get("parameters")
        if parameters is None:
            parameters = {}
        elif not isinstance(parameters, dict):
            raise unusable(f"parameters: must be an object of NAME: value, got {type(parameters).__name__}")
        try:
            plans = StoredPlans(
                mission=_stored_items(data, "mission", M.MAV_MISSION_TYPE_MISSION),
                fence_items=_stored_items(data, "fence", M.MAV_MISSION_TYPE_FENCE),
                parameters=parameters,
            )
        except ValueError as err:  # _stored_items names the item and the field
            raise unusable(str(err)) from None
        StoredPlans.check_writable(path)
        return plans

    @staticmethod
    def check_writable(path: Path) -> None:
        """StateFileError unless the vehicle will be able to store its plans there."""
        folder = path.parent if str(path.parent) else Path(".")
        if path.is_dir():
            raise StateFileError(f"state file {path}: is a folder")
        if folder.exists() and not (folder.is_dir() and os.access(folder, os.W_OK | os.X_OK)):
            raise StateFileError(f"state file {path}: its folder {folder} is not writable")
        if path.exists() and not os.access(path, os.W_OK):
            raise StateFileError(f"state file {path}: not writable")


# The ranges of MissionItem's integer fields in MISSION_ITEM_INT; the other fields are float32 there.
_ITEM_INTEGERS = {
    "seq": (0, 2**16 - 1),
    "frame": (0, 2**8 - 1),
    "command": (0, 2**16 - 1),
    "x": (-(2**31), 2**31 - 1),
    "y": (-(2**31), 2**31 - 1),
    "autocontinue": (0, 2**8 - 1),
}


def _stored_items(data: dict, key: str, mission_type: int) -> tuple[MissionItem, ...]:
    """The items under `key`, checked as an upload checks them: a hand-edited or damaged file must not give the
    vehicle items it would have refused. ValueError names the item and the field."""
    entries = data.get(key, [])
    if not isinstance(entries, list):
        raise ValueError(f"{key}: must be a list of items, got {type(entries).__name__}")
    items = []
    for index, entry in enumerate(entries):
        where = f"{key}[{index}]"
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: must be an object, got {type(entry).__name__}")
        values: dict[str, Any] = {}
        for field in dataclasses.fields(MissionItem):
            if field.name not in entry:
                raise ValueError(f"{where}: missing key '{field.name}'")
            values[field.name] = _stored_number(
                entry[field.name], where=f"{where}.{field.name}", whole=_ITEM_INTEGERS.get(field.name)
            )
        item = MissionItem(**values)
        if item.seq != index:
            raise ValueError(f"{where}.seq: must be {index}, got {item.seq}")
        try:
            if index == 0 and mission_type == M.MAV_MISSION_TYPE_MISSION and is_home_item(item):
                validate_home_item(item)
            else:
                validate_item(item, mission_type=mission_type)
        except ItemError as err:
            raise ValueError(f"{key}: {err}") from None
        items.append(item)
    return tuple(items)


def _stored_number(raw: object, *, where: str, whole: tuple[int, int] | None) -> int | float:
    """One field as MissionItem.to_json writes it: a whole number in the range `whole`, or else a float32 number
    (NaN and the infinities as the strings "nan", "inf", "-inf")."""
    if whole is not None:
        low, high = whole
        if isinstance(raw, bool) or not isinstance(raw, int) or not low <= raw <= high:
            raise ValueError(f"{where}: must be a whole number {low}-{high}, got {reprlib.repr(raw)}")
        return raw
    wrong = ValueError(f"{where}: must be a number, got {reprlib.repr(raw)}")
    if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
        raise wrong
    try:
        value = float(raw)
    except (ValueError, OverflowError):  # not a number, or an integer beyond any float
        raise wrong from None
    if math.isfinite(value) and not math.isfinite(float32(value)):  # MISSION_ITEM_INT could not carry it
        raise ValueError(f"{where}: {value!r} does not fit a float32")
    return value
