"""`groundstation mission`, `fence` and `rally`: one set of actions (upload, download, clear, show) for
the three kinds of plan the MAVLink mission protocol carries."""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from groundstation.client import command_name, describe_mission_result, mission_result_name
from groundstation.commands.common import Failure, add_command, json_safe, refusal, session, vehicle_home
from groundstation.formats import PlanFileError, file_kind, load_plan, read_text_file, save_plan
from groundstation.formats.wpl import format_wpl, number_text
from groundstation.plan import Plan, check_items, home_item
from sailcommon.cliutil import Parser
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M

_KINDS = {"wpl": "QGC WPL 110", "qgc": "QGroundControl plan", "toml": "local-metres TOML"}
_TYPES = {"mission": M.MAV_MISSION_TYPE_MISSION, "fence": M.MAV_MISSION_TYPE_FENCE, "rally": M.MAV_MISSION_TYPE_RALLY}


def add_parsers(commands: Any) -> None:
    formats = (
        "FILE: .waypoints or .txt (QGC WPL 110, MAVProxy and Mission Planner), .plan (QGroundControl) or "
        ".toml (local metres, docs/groundstation.md); the content decides where it is unmistakable."
    )
    for kind in _TYPES:
        group = commands.add_parser(
            kind, help=f"upload, download, clear or show the {kind}", description=f"The vehicle's {kind}. {formats}"
        ).add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
        upload = add_command(group, "upload", f"check FILE's {kind} and send it; prints the vehicle's answer")
        upload.add_argument("file", type=Path, metavar="FILE", help=formats)
        download = add_command(
            group,
            "download",
            f"fetch the vehicle's {kind} into FILE (format by its name; without FILE: QGC WPL to standard output)",
        )
        download.add_argument("file", type=Path, nargs="?", metavar="FILE", help=formats)
        add_command(group, "clear", f"delete the vehicle's {kind}")
        show = add_command(group, "show", f"list the vehicle's {kind} (or FILE's, checked, without a vehicle)")
        show.add_argument("file", type=Path, nargs="?", metavar="FILE")
        show.add_argument("--json", action="store_true", help="one JSON object per item")


def _placeholder_home() -> tuple[float, float, float]:
    return 0.0, 0.0, 0.0


def _load(path: Path, mission_type: int, *, home: Callable[[], tuple[float, float, float]] | None) -> Plan:
    plan = load_plan(path, home=home)
    check_items(plan, mission_type, source=str(path))
    return plan


def _needs_vehicle_home(path: Path) -> bool:
    """A local-metres file without [home]: its positions are around the vehicle's home."""
    try:
        text = read_text_file(path)
        if file_kind(path, text) != "toml":
            return False
        return "home" not in tomllib.loads(text)
    except (PlanFileError, tomllib.TOMLDecodeError):
        return False  # loading it reports what is wrong


def _short_command(command: int) -> str:
    return command_name(command).removeprefix("MAV_CMD_").removeprefix("NAV_")


def _item_rows(items: Sequence[MissionItem], frame: LocalFrame | None) -> list[dict[str, Any]]:
    rows = []
    for item in items:
        row: dict[str, Any] = {
            "seq": item.seq,
            "command": _short_command(item.command),
            "frame": item.frame,
            "lat_deg": item.lat_deg,
            "lon_deg": item.lon_deg,
            "alt_m": item.z,
            "params": [item.param1, item.param2, item.param3, item.param4],
        }
        if frame is not None and -90 <= item.lat_deg <= 90 and -180 <= item.lon_deg <= 180:
            x, y, _ = frame.to_local(item.lat_deg, item.lon_deg, 0.0)
            row["x_m"], row["y_m"] = round(x, 3), round(y, 3)
        rows.append(row)
    return rows


def _degrees(value: float | None) -> str:
    return f"{value:12.7f}" if value is not None else f"{'n/a':>12}"


def _print_items(
    items: Sequence[MissionItem],
    *,
    as_json: bool,
    home: tuple[float, float, float] | None,
    title: str,
    geodetic: bool = True,
) -> None:
    frame = None
    if home is not None:
        try:
            frame = LocalFrame(*home)
        except ValueError:
            frame = None
    rows = _item_rows(items, frame)
    if not geodetic:  # placed around a stand-in home: only the metres mean something
        for row in rows:
            row["lat_deg"] = row["lon_deg"] = None
    if as_json:
        for row in rows:
            print(json.dumps(json_safe(row), allow_nan=False))
        return
    print(title)
    if not rows:
        print("  (empty)")
    for row in rows:
        local = f"x {row['x_m']:9.2f} y {row['y_m']:9.2f} m" if "x_m" in row else " " * 23
        params = " ".join(number_text(p) for p in row["params"])
        print(
            f"  {row['seq']:>3} {row['command']:<26} {_degrees(row['lat_deg'])} {_degrees(row['lon_deg'])}  {local}  "
            f"alt {number_text(row['alt_m'])}  params {params}"
        )


def _plan_upload(args: argparse.Namespace, kind: str) -> int:
    mission_type = _TYPES[kind]
    needs_home = _needs_vehicle_home(args.file)
    plan = _load(args.file, mission_type, home=_placeholder_home if needs_home else None)
    items = plan.items(mission_type)
    if kind == "mission" and len(items) < 2:
        raise Failure(
            f"groundstation: {args.file}: holds no mission items after home"
            + (
                f" (it holds a fence of {len(plan.fence)} items: groundstation fence upload {args.file})"
                if plan.fence
                else ""
            ),
            2,
        )
    if kind != "mission" and not items:
        what = "fence items (obstacles, polygons or circles)" if kind == "fence" else "rally points"
        raise Failure(f"groundstation: {args.file}: holds no {what}", 2)
    with session(args) as gcs:
        if needs_home:
            home = vehicle_home(gcs, instead="give the file a [home] table with lat_deg and lon_deg")
            plan = _load(args.file, mission_type, home=lambda: home)
            items = plan.items(mission_type)
        since = len(gcs.statustexts)
        result = gcs.upload(items, mission_type=mission_type)
        if result != M.MAV_MISSION_ACCEPTED:
            raise refusal(gcs, since, kind, mission_result_name(result))
        print(
            f"{kind} of {len(items)} items from {args.file} accepted by system {gcs.target_system}: "
            f"{describe_mission_result(result)}"
        )
        for other in _TYPES:
            count = len(plan.items(_TYPES[other])) - (1 if other == "mission" else 0)  # item 0 is home
            if other != kind and count > 0:
                print(
                    f"note: {args.file} also holds {count} {other} items; send them with: "
                    f"groundstation {other} upload {args.file}"
                )
        return 0


def _plan_download(args: argparse.Namespace, kind: str) -> int:
    mission_type = _TYPES[kind]
    target_kind = file_kind(args.file) if args.file is not None else "wpl"  # a bad name fails before the link
    with session(args) as gcs:
        items = tuple(gcs.download(mission_type=mission_type))
        if args.file is None:
            sys.stdout.write(format_wpl(items))
            return 0
        if kind == "mission":
            plan = Plan(mission=items)
        else:
            home: tuple[MissionItem, ...] = ()
            if target_kind != "wpl":  # .plan and .toml place the fence and rally points around a home point
                lat, lon, alt = vehicle_home(gcs, instead="download it as .waypoints, which needs no home")
                home = (home_item(lat, lon, alt),)
            plan = Plan(mission=home, fence=items) if kind == "fence" else Plan(mission=home, rally=items)
        if target_kind == "toml" and not plan.mission:
            lat, lon, alt = vehicle_home(gcs, instead="download it as .waypoints or .plan")
            plan = Plan(mission=(home_item(lat, lon, alt),))
        written = save_plan(args.file, plan, mission_type=mission_type)
        print(
            f"{kind} of {len(items)} items from system {gcs.target_system} written to {args.file} ({_KINDS[written]})"
        )
        return 0


def _plan_clear(args: argparse.Namespace, kind: str) -> int:
    with session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.clear(mission_type=_TYPES[kind])
        if result != M.MAV_MISSION_ACCEPTED:
            raise refusal(gcs, since, "clear", mission_result_name(result))
        print(f"{kind} cleared on system {gcs.target_system}: {describe_mission_result(result)}")
        return 0


def _plan_show(args: argparse.Namespace, kind: str) -> int:
    mission_type = _TYPES[kind]
    if args.file is not None:
        homeless = _needs_vehicle_home(args.file)
        plan = _load(args.file, mission_type, home=_placeholder_home if homeless else None)
        first = plan.home
        home = (first.lat_deg, first.lon_deg, first.z) if first else None
        note = "; no [home]: x, y from the vehicle's home, lat/lon known once uploaded" if homeless else ""
        _print_items(
            plan.items(mission_type),
            as_json=args.json,
            home=home,
            geodetic=not homeless,
            title=f"{kind} in {args.file} ({len(plan.items(mission_type))} items, checked{note})",
        )
        return 0
    with session(args) as gcs:
        items = gcs.download(mission_type=mission_type)
        try:
            home = vehicle_home(gcs, instead="")
        except Failure:
            home = None
        _print_items(
            items,
            as_json=args.json,
            home=home,
            title=f"{kind} of system {gcs.target_system} ({len(items)} items; x, y metres from home)",
        )
        return 0


def _plan(args: argparse.Namespace) -> int:
    action = {"upload": _plan_upload, "download": _plan_download, "clear": _plan_clear, "show": _plan_show}
    return action[args.action](args, args.command)


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {kind: _plan for kind in _TYPES}
