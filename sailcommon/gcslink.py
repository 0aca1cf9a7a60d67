"""The ground-station link contract shared by the autopilot (vehicle side) and
the ground station: identities, modes, mission items on the wire, and the
QGC WPL 110 waypoint-file format (what MAVProxy's `wp load` reads)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from sailcommon.simlink import mavlink

__all__ = [
    "VEHICLE_TYPE",
    "AUTOPILOT_TYPE",
    "GCS_PORT",
    "MODES",
    "MODE_NUMBERS",
    "MissionItem",
    "item_from_message",
    "item_to_message",
    "format_wpl",
    "parse_wpl",
    "WplError",
    "param_id_text",
]

M = mavlink
# A surface boat flown by an "ArduPilot" autopilot: MAVProxy and QGroundControl
# then use ArduPilot Rover's mode table, so `mode AUTO` and the mode display work.
VEHICLE_TYPE = M.MAV_TYPE_SURFACE_BOAT
AUTOPILOT_TYPE = M.MAV_AUTOPILOT_ARDUPILOTMEGA
GCS_PORT = 14550
MODES = {"HOLD": 4, "LOITER": 5, "AUTO": 10, "RTL": 11, "GUIDED": 15}
MODE_NUMBERS = {number: name for name, number in MODES.items()}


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


class WplError(ValueError):
    """A waypoint file is malformed; the text names the line."""


def format_wpl(items: list[MissionItem]) -> str:
    lines = ["QGC WPL 110"]
    for item in items:
        lines.append(
            "\t".join(
                [
                    str(item.seq),
                    "1" if item.seq == 0 else "0",
                    str(item.frame),
                    str(item.command),
                    *(f"{p:.8f}" for p in (item.param1, item.param2, item.param3, item.param4)),
                    f"{item.lat_deg:.8f}",
                    f"{item.lon_deg:.8f}",
                    f"{item.z:.6f}",
                    str(item.autocontinue),
                ]
            )
        )
    return "\n".join(lines) + "\n"


def parse_wpl(text: str, *, source: str = "<waypoints>") -> list[MissionItem]:
    rows = text.splitlines()
    if not rows or not rows[0].startswith("QGC WPL 110"):
        raise WplError(f"{source}:1: not a QGC WPL 110 file (the first line must be 'QGC WPL 110')")
    items = []
    for number, row in enumerate(rows[1:], start=2):
        if not row.strip():
            continue
        cells = row.split()
        if len(cells) != 12:
            raise WplError(f"{source}:{number}: expected 12 columns, got {len(cells)}")
        try:
            seq, _current, frame, command = (int(c) for c in cells[:4])
            p1, p2, p3, p4, lat, lon, alt = (float(c) for c in cells[4:11])
            autocontinue = int(cells[11])
        except ValueError as err:
            raise WplError(f"{source}:{number}: {err}") from None
        items.append(
            MissionItem(
                seq=seq,
                frame=frame,
                command=command,
                param1=p1,
                param2=p2,
                param3=p3,
                param4=p4,
                x=_degrees_to_e7(lat),
                y=_degrees_to_e7(lon),
                z=alt,
                autocontinue=autocontinue,
            )
        )
    return items


def load_wpl(path: str | Path) -> list[MissionItem]:
    path = Path(path)
    return parse_wpl(path.read_text(encoding="utf-8"), source=str(path))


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
