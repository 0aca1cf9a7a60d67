"""QGC WPL 110: the tab-separated waypoint file MAVProxy (`wp save`, `fence save`) and Mission
Planner read and write. One line per item:

    seq  current  frame  command  param1  param2  param3  param4  lat_deg  lon_deg  alt_m  autocontinue

A file holds one plan: a mission (line 1 is home), a fence or rally points,
told apart by their commands.
"""

from __future__ import annotations

import math

import numpy as np

from groundstation.plan import FENCE_COMMANDS, RALLY_COMMANDS, Plan, PlanFileError, float32
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["parse_wpl", "format_wpl", "HEADER"]

HEADER = "QGC WPL 110"
_COLUMNS = (
    "seq",
    "current",
    "frame",
    "command",
    "param1",
    "param2",
    "param3",
    "param4",
    "latitude",
    "longitude",
    "altitude",
    "autocontinue",
)
_WHOLE_COLUMNS = {0, 1, 2, 3, 11}


def number_text(value: float) -> str:
    """The shortest decimal that reads back as the same float32 (the wire's precision): lossless, short."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return np.format_float_positional(np.float32(value), unique=True, trim="0")


def parse_wpl(text: str, *, source: str) -> Plan:
    rows = text.removeprefix("\ufeff").splitlines()
    if not rows or not rows[0].strip().startswith(HEADER):
        raise PlanFileError(f"{source}:1: not a QGC WPL 110 file (the first line must be '{HEADER}')")
    items: list[MissionItem] = []
    lines: list[int] = []
    for number, row in enumerate(rows[1:], start=2):
        if not row.strip() or row.lstrip().startswith("#"):
            continue
        cells = row.split()
        if len(cells) != 12:
            raise PlanFileError(
                f"{source}:{number}: expected 12 columns (seq current frame command p1-p4 lat lon alt "
                f"autocontinue), got {len(cells)}"
            )
        values: list[float] = []
        for column, (name, cell) in enumerate(zip(_COLUMNS, cells, strict=True)):
            try:
                values.append(int(cell) if column in _WHOLE_COLUMNS else float(cell))
            except ValueError:
                kind = "a whole number" if column in _WHOLE_COLUMNS else "a number"
                raise PlanFileError(
                    f"{source}:{number}: column {column + 1} ({name}) must be {kind}, got {cell!r}"
                ) from None
        seq, _current, frame, command = (int(v) for v in values[:4])
        p1, p2, p3, p4, lat, lon, alt = values[4:11]
        autocontinue = int(values[11])
        if not (math.isfinite(lat) and -90 <= lat <= 90):
            raise PlanFileError(f"{source}:{number}: latitude {cells[8]} deg is outside -90..90")
        if not (math.isfinite(lon) and -180 <= lon <= 180):
            raise PlanFileError(f"{source}:{number}: longitude {cells[9]} deg is outside -180..180")
        for name, value in (("frame", frame), ("command", command), ("autocontinue", autocontinue)):
            limit = 0xFFFF if name == "command" else 0xFF
            if not 0 <= value <= limit:
                raise PlanFileError(f"{source}:{number}: {name} {value} is outside 0..{limit}")
        items.append(
            MissionItem(
                seq=seq,
                frame=frame,
                command=command,
                param1=float32(p1),
                param2=float32(p2),
                param3=float32(p3),
                param4=float32(p4),
                x=int(round(lat * 1e7)),
                y=int(round(lon * 1e7)),
                z=float32(alt),
                autocontinue=autocontinue,
            )
        )
        lines.append(number)
    commands = {item.command for item in items}
    if items and commands <= FENCE_COMMANDS:
        mission_type = M.MAV_MISSION_TYPE_FENCE
    elif items and commands <= RALLY_COMMANDS:
        mission_type = M.MAV_MISSION_TYPE_RALLY
    else:
        mission_type = M.MAV_MISSION_TYPE_MISSION
        strays = [
            (line, item)
            for line, item in zip(lines, items, strict=True)
            if item.command in FENCE_COMMANDS | RALLY_COMMANDS
        ]
        if strays:
            line, item = strays[0]
            raise PlanFileError(
                f"{source}:{line}: command {item.command} is a fence or rally item in a file of mission "
                "items (a QGC WPL file holds one kind)"
            )
    where = {(mission_type, item.seq): f"{source}:{line}" for line, item in zip(lines, items, strict=True)}
    kind = {
        M.MAV_MISSION_TYPE_MISSION: "mission",
        M.MAV_MISSION_TYPE_FENCE: "fence",
        M.MAV_MISSION_TYPE_RALLY: "rally",
    }[mission_type]
    return Plan(**{kind: tuple(items)}, where=where)


def format_wpl(items: tuple[MissionItem, ...] | list[MissionItem]) -> str:
    lines = [HEADER]
    for item in items:
        lines.append(
            "\t".join(
                [
                    str(item.seq),
                    "1" if item.seq == 0 else "0",
                    str(item.frame),
                    str(item.command),
                    *(number_text(p) for p in (item.param1, item.param2, item.param3, item.param4)),
                    f"{item.lat_deg:.8f}",
                    f"{item.lon_deg:.8f}",
                    number_text(item.z),
                    str(item.autocontinue),
                ]
            )
        )
    return "\n".join(lines) + "\n"
