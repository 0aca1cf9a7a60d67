"""The ground-station link contract shared by the autopilot (vehicle side) and
the ground station: identities, the modes, the force-arm code, mission items on
the wire. (File formats that only the ground station reads live in `groundstation`.)"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Sequence

from sailcommon.mavlink_setup import mavlink

__all__ = [
    "VEHICLE_TYPE",
    "AUTOPILOT_TYPE",
    "GCS_PORT",
    "GCS_SYSTEM_ID",
    "VEHICLE_SYSTEM_ID",
    "Mode",
    "MODES",
    "MODE_NUMBERS",
    "FORCE_ARM_MAGIC",
    "GLOBAL_FRAMES",
    "FENCE_POLYGON_COMMANDS",
    "FENCE_CIRCLE_COMMANDS",
    "FENCE_COMMANDS",
    "MissionItem",
    "HOME_ITEM_FRAMES",
    "first_sailed_seq",
    "is_home_item",
    "sailed_items",
    "unknown_parameter_text",
    "item_from_message",
    "item_to_message",
    "param_id_text",
    "PLAN_REPORT_NAME",
    "PlanReport",
    "encode_plan_report",
    "decode_plan_report",
]

M = mavlink
# A surface boat flown by an "ArduPilot" autopilot: MAVProxy and QGroundControl
# then use ArduPilot Rover's mode table, so `mode AUTO` and the mode display work.
VEHICLE_TYPE = M.MAV_TYPE_SURFACE_BOAT
AUTOPILOT_TYPE = M.MAV_AUTOPILOT_ARDUPILOTMEGA
GCS_PORT = 14550
"""where a vehicle sends telemetry unless told otherwise (MAVProxy's and QGroundControl's default)"""
GCS_SYSTEM_ID = 255
"""a ground station's MAVLink system id (MAVProxy's and QGroundControl's)"""
VEHICLE_SYSTEM_ID = 1
"""the autopilot's default system id (autopilot --sysid)"""


class Mode(enum.IntEnum):
    """The vehicle's modes, by ArduPilot Rover's custom_mode numbers (HEARTBEAT.custom_mode)."""

    HOLD = 4
    LOITER = 5
    AUTO = 10
    RTL = 11
    GUIDED = 15


MODES = {mode.name: int(mode) for mode in Mode}
MODE_NUMBERS = {int(mode): mode.name for mode in Mode}


HOME_ITEM_FRAMES = frozenset({M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_INT})
"""frames of a mission's item 0 that make it the home (absolute altitude, as ArduPilot keeps home)"""


def first_sailed_seq(mission: Sequence[MissionItem]) -> int:
    """The first item the boat sails: 1 when item 0 is the home, 0 when it is not.

    ArduPilot keeps its home as item 0, and MAVProxy, QGroundControl and Mission Planner upload a home item there:
    a NAV_WAYPOINT in MAV_FRAME_GLOBAL (absolute altitude). MAVSDK's mission plugin (and PX4-style clients)
    send no home: their item 0 is the first waypoint, in a relative-altitude frame (MAV_FRAME_GLOBAL_RELATIVE_ALT
    _INT). So item 0 is the home exactly when it is a NAV_WAYPOINT in an absolute frame, and every other item 0
    is sailed (ArduPilot would overwrite it with home, the old pitfall: the first waypoint never sailed)."""
    return 1 if mission and is_home_item(mission[0]) else 0


def is_home_item(item: MissionItem) -> bool:
    """Whether a mission's item 0 is the home (first_sailed_seq)."""
    return item.command == M.MAV_CMD_NAV_WAYPOINT and item.frame in HOME_ITEM_FRAMES


def sailed_items(mission: Sequence[MissionItem]) -> tuple[MissionItem, ...]:
    """The items after the home item, if there is one (first_sailed_seq)."""
    return tuple(mission[first_sailed_seq(mission) :])


def unknown_parameter_text(name: str) -> str:
    """The vehicle's STATUSTEXT for a PARAM_REQUEST_READ or PARAM_SET of a name it has not: the ground station
    stops waiting for a PARAM_VALUE that will not come when it reads it (ArduPilot and PX4 stay silent)."""
    return f"Unknown parameter {name!r}"


GLOBAL_FRAMES = frozenset(
    {
        M.MAV_FRAME_GLOBAL,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_FRAME_GLOBAL_INT,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
"""frames whose x, y are a latitude and longitude"""
FENCE_POLYGON_COMMANDS = frozenset(
    {M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION}
)
FENCE_CIRCLE_COMMANDS = frozenset({M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION})
FENCE_COMMANDS = FENCE_POLYGON_COMMANDS | FENCE_CIRCLE_COMMANDS | {M.MAV_CMD_NAV_FENCE_RETURN_POINT}
FORCE_ARM_MAGIC = 21196
"""MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the pre-arm (and disarm) checks, as in ArduPilot and PX4"""


@dataclasses.dataclass(frozen=True, slots=True)
class MissionItem:
    """One item as MISSION_ITEM_INT carries it (x, y in degE7; z in m)."""

    seq: int
    frame: int
    command: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 1

    @property
    def lat_deg(self) -> float:
        return self.x * 1e-7

    @property
    def lon_deg(self) -> float:
        return self.y * 1e-7

    def to_json(self) -> dict:
        return {f.name: _json_number(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @staticmethod
    def from_json(data: dict) -> MissionItem:
        return MissionItem(**{f.name: _from_json_number(data[f.name]) for f in dataclasses.fields(MissionItem)})


def item_from_message(message: mavlink.MAVLink_message) -> MissionItem:
    """MISSION_ITEM_INT, or the float MISSION_ITEM (x, y in degrees; NaN becomes an invalid position)."""
    if message.get_type() == "MISSION_ITEM_INT":
        x, y = int(message.x), int(message.y)
    else:
        x = _degrees_to_e7(message.x)
        y = _degrees_to_e7(message.y)
    return MissionItem(
        seq=int(message.seq),
        frame=int(message.frame),
        command=int(message.command),
        param1=float(message.param1),
        param2=float(message.param2),
        param3=float(message.param3),
        param4=float(message.param4),
        x=x,
        y=y,
        z=float(message.z),
        autocontinue=int(message.autocontinue),
    )


def item_to_message(
    link: mavlink.MAVLink,
    item: MissionItem,
    *,
    target_system: int,
    target_component: int,
    mission_type: int,
    current: int = 0,
) -> mavlink.MAVLink_message:
    return link.mission_item_int_encode(
        target_system,
        target_component,
        item.seq,
        item.frame,
        item.command,
        current,
        item.autocontinue,
        item.param1,
        item.param2,
        item.param3,
        item.param4,
        item.x,
        item.y,
        item.z,
        mission_type,
    )


def param_id_text(param_id) -> str:
    if isinstance(param_id, bytes):
        param_id = param_id.decode("ascii", errors="replace")
    return param_id.rstrip("\x00")


def _degrees_to_e7(value: float) -> int:
    # Out-of-range and NaN coordinates map to values validation refuses, never an exception here.
    if not math.isfinite(value) or abs(value) > 1000:
        return 2_000_000_000 if (not math.isfinite(value) or value > 0) else -2_000_000_000
    return int(round(value * 1e7))


def _json_number(value):
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    return value


def _from_json_number(value):
    return float(value) if isinstance(value, str) else value


# -- the planner's report (docs/protocol.md §3) ------------------------------------------------------

PLAN_REPORT_NAME = "PLAN"


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PlanReport:
    """One finished re-plan, for evaluation tools: DEBUG_VECT name "PLAN", time_usec = the sensor time of
    the request, x = the solve time in ms (wall clock), y = 1 for the first plan of a leg (no previous
    plan to warm-start from), z = 1 when the planner found a plan, 0 when it failed (the vehicle falls
    back on the last plan, then the baseline guidance)."""

    t_s: float
    solve_ms: float
    first_of_leg: bool
    success: bool


def encode_plan_report(link: mavlink.MAVLink, report: PlanReport) -> mavlink.MAVLink_message:
    return link.debug_vect_encode(
        PLAN_REPORT_NAME.encode(),
        max(0, int(round(report.t_s * 1e6))),
        report.solve_ms,
        1.0 if report.first_of_leg else 0.0,
        1.0 if report.success else 0.0,
    )


def decode_plan_report(message: mavlink.MAVLink_message) -> PlanReport | None:
    """A PlanReport, or None for another DEBUG_VECT or one with fields out of their ranges."""
    name = message.name.decode(errors="replace") if isinstance(message.name, bytes) else str(message.name)
    if name.rstrip("\x00") != PLAN_REPORT_NAME:
        return None
    if not (math.isfinite(message.x) and message.x >= 0 and message.y in (0.0, 1.0) and message.z in (0.0, 1.0)):
        return None
    return PlanReport(
        t_s=message.time_usec * 1e-6, solve_ms=float(message.x), first_of_leg=message.y == 1.0, success=message.z == 1.0
    )
