"""A plan as the ground station holds it: the mission (item 0 is home, as ArduPilot keeps it),
the fence and the rally points, as MAVLink mission items, with where each item came from
in its file so that a check can name the offending line or key.

The checks here run before anything is sent: they catch what every vehicle refuses
(positions that are not positions, fences that are not shapes). The vehicle still
has the last word on what it supports.
"""

from __future__ import annotations

import dataclasses
import math

from sailcommon.gcslink import (
    FENCE_CIRCLE_COMMANDS,
    FENCE_COMMANDS,
    FENCE_POLYGON_COMMANDS,
    GLOBAL_FRAMES,
    MissionItem,
)
from sailcommon.mavlink_setup import float32
from sailcommon.mavlink_setup import mavlink as M

__all__ = [
    "home_item",
    "rally_item",
    "Plan",
    "PlanFileError",
    "check_items",
    "float32",
    "POSITIONAL_COMMANDS",
    "FENCE_COMMANDS",
    "RALLY_COMMANDS",
    "HOME_FRAME",
    "WAYPOINT_FRAME",
    "FENCE_FRAME",
]

# The frames our writers use, as QGroundControl and MAVProxy do: home in absolute altitude,
# waypoints and rally points relative to home, fence vertices absolute.
HOME_FRAME = M.MAV_FRAME_GLOBAL
WAYPOINT_FRAME = M.MAV_FRAME_GLOBAL_RELATIVE_ALT
FENCE_FRAME = M.MAV_FRAME_GLOBAL

RALLY_COMMANDS = {M.MAV_CMD_NAV_RALLY_POINT}
# Commands whose x, y are a latitude and longitude (the others use them as plain parameters).
POSITIONAL_COMMANDS = (
    {
        M.MAV_CMD_NAV_WAYPOINT,
        M.MAV_CMD_NAV_LOITER_UNLIM,
        M.MAV_CMD_NAV_LOITER_TURNS,
        M.MAV_CMD_NAV_LOITER_TIME,
        M.MAV_CMD_NAV_LAND,
        M.MAV_CMD_NAV_TAKEOFF,
        M.MAV_CMD_NAV_LOITER_TO_ALT,
        M.MAV_CMD_NAV_SPLINE_WAYPOINT,
    }
    | FENCE_COMMANDS
    | RALLY_COMMANDS
)


class PlanFileError(ValueError):
    """A plan file that cannot be used; the text names the file and the line or key."""


def home_item(lat_deg: float, lon_deg: float, alt_m: float) -> MissionItem:
    """Mission item 0, home, the way QGroundControl and MAVProxy send it."""
    return MissionItem(
        seq=0,
        frame=HOME_FRAME,
        command=M.MAV_CMD_NAV_WAYPOINT,
        x=int(round(lat_deg * 1e7)),
        y=int(round(lon_deg * 1e7)),
        z=float32(alt_m),
    )


def rally_item(seq: int, x: int, y: int, alt_m: float) -> MissionItem:
    return MissionItem(seq=seq, frame=WAYPOINT_FRAME, command=M.MAV_CMD_NAV_RALLY_POINT, x=x, y=y, z=float32(alt_m))


@dataclasses.dataclass(frozen=True, slots=True)
class Plan:
    mission: tuple[MissionItem, ...] = ()
    fence: tuple[MissionItem, ...] = ()
    rally: tuple[MissionItem, ...] = ()
    where: dict[tuple[int, int], str] = dataclasses.field(default_factory=dict, compare=False)
    """(mission type, seq) -> 'file:line' or 'file: key' where the item was written"""

    def items(self, mission_type: int) -> tuple[MissionItem, ...]:
        return {
            M.MAV_MISSION_TYPE_MISSION: self.mission,
            M.MAV_MISSION_TYPE_FENCE: self.fence,
            M.MAV_MISSION_TYPE_RALLY: self.rally,
        }[mission_type]

    @property
    def home(self) -> MissionItem | None:
        return self.mission[0] if self.mission else None


def _location(plan_where: dict[tuple[int, int], str], mission_type: int, seq: int, source: str) -> str:
    return plan_where.get((mission_type, seq), f"{source}: item {seq}")


def check_items(plan: Plan, mission_type: int, *, source: str) -> None:
    """PlanFileError naming the line or key of the first item no vehicle could fly."""
    items = plan.items(mission_type)
    index = 0
    while index < len(items):
        item = items[index]
        where = _location(plan.where, mission_type, item.seq, source)
        if item.seq != index:
            raise PlanFileError(f"{where}: item numbers must count up from 0, found {item.seq} at position {index}")
        if item.command in POSITIONAL_COMMANDS and item.frame in GLOBAL_FRAMES:
            lat, lon = item.lat_deg, item.lon_deg
            if not (math.isfinite(lat) and -90.0 <= lat <= 90.0):
                raise PlanFileError(f"{where}: latitude {lat:g} deg is outside -90..90")
            if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
                raise PlanFileError(f"{where}: longitude {lon:g} deg is outside -180..180")
            if not math.isfinite(item.z):
                raise PlanFileError(f"{where}: altitude {item.z!r} m is not a number")
        if item.command == M.MAV_CMD_NAV_WAYPOINT:
            if item.param1 < 0 or math.isinf(item.param1):
                raise PlanFileError(f"{where}: hold time {item.param1:g} s must be >= 0")
            if item.param2 < 0 or math.isinf(item.param2):
                raise PlanFileError(f"{where}: acceptance radius {item.param2:g} m must be >= 0 (0: the vehicle's)")
        if item.command in FENCE_CIRCLE_COMMANDS and not (math.isfinite(item.param1) and item.param1 > 0):
            raise PlanFileError(f"{where}: circle radius {item.param1:g} m must be positive")
        if item.command in FENCE_POLYGON_COMMANDS:
            count = item.param1
            if not (math.isfinite(count) and count >= 3 and count == int(count)):
                raise PlanFileError(f"{where}: a polygon needs at least 3 vertices, this one says {count:g}")
            run = items[index : index + int(count)]
            if len(run) < count or any(v.command != item.command or v.param1 != count for v in run):
                raise PlanFileError(
                    f"{where}: polygon of {int(count)} vertices is not followed by "
                    f"{int(count) - 1} more vertices of the same polygon"
                )
            for vertex in run[1:]:
                check_items(
                    Plan(
                        fence=(dataclasses.replace(vertex, command=M.MAV_CMD_NAV_FENCE_RETURN_POINT, seq=0),), where={}
                    ),
                    M.MAV_MISSION_TYPE_FENCE,
                    source=_location(plan.where, mission_type, vertex.seq, source).rsplit(": item", 1)[0],
                )
            index += int(count)
            continue
        index += 1
