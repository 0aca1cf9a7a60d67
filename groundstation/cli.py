"""The `groundstation` command: missions, fences, commands, parameters and live status
over standard MAVLink, for our autopilot or any ArduPilot Rover / PX4 vehicle.

    groundstation mission upload examples/upwind.toml
    groundstation arm
    groundstation mode AUTO
    groundstation watch

Exit codes: 0 done; 1 the vehicle refused or did not answer; 2 bad input (an
unknown option, a malformed file) or no vehicle heard.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import json
import math
import os
import sys
import time
import tomllib
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from groundstation.client import (
    GroundStation,
    GroundStationError,
    command_name,
    describe_command_result,
    describe_mission_result,
    float32,
)
from groundstation.formats import PlanFileError, file_kind, load_plan, read_text_file, save_plan
from groundstation.formats.wpl import format_wpl, number_text
from groundstation.param_file import ParamFileError, format_params, parse_params
from groundstation.plan import WAYPOINT_FRAME, Plan, check_items, home_item
from groundstation.status import format_status, snapshot, status_json
from groundstation.transport import DEFAULT_CONNECTION, TransportError, parse_connection
from sailcommon.cliutil import Parser, number
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.signing import (
    KEY_LENGTH,
    SETUP_REFUSED_TEXT,
    SIGNING_OFF_TEXT,
    SIGNING_ON_TEXT,
    SigningError,
    load_key_file,
    timestamp_from_unix,
)

__all__ = ["main", "build_parser"]

_MAX_LOCAL_M = 1e6  # as the local-metres files: beyond it the flat-earth frame means little
_FLOAT32_MAX = 3.4028234663852886e38
_KINDS = {"wpl": "QGC WPL 110", "qgc": "QGroundControl plan", "toml": "local-metres TOML"}
_TYPES = {"mission": M.MAV_MISSION_TYPE_MISSION, "fence": M.MAV_MISSION_TYPE_FENCE, "rally": M.MAV_MISSION_TYPE_RALLY}
_READ_ONLY_COMMANDS = ("status", "watch")
"""what works without the key of a signing vehicle: its telemetry is signed, not secret"""
_CONVENTIONS = (
    "Conventions: local positions are metres East (x) and North (y) of the vehicle's home; "
    "angles at this boundary are degrees, compass (clockwise from North); wind is where it comes from."
)


class Failure(Exception):
    """The operation did not succeed: print the text, exit with the code."""

    def __init__(self, text: str, code: int = 1) -> None:
        super().__init__(text)
        self.code = code


# -- the parser -------------------------------------------------------------------------------


def _system_id(name: str) -> Callable[[str], float]:
    whole = number(name, minimum=1, integer=True)

    def convert(text: str) -> float:
        value = whole(text)
        if value > 255:
            raise argparse.ArgumentTypeError(f"{name} must be a MAVLink system id 1..255, got {text!r}")
        return value

    return convert


def _connection_options(parser: argparse.ArgumentParser, *, top: bool) -> None:
    default = (lambda value: value) if top else (lambda _value: argparse.SUPPRESS)
    parser.add_argument(
        "--connect",
        default=default(DEFAULT_CONNECTION),
        metavar="LINK",
        help=f"udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT or serial:DEVICE[:BAUD] (a radio; also "
        f"/dev/ttyUSB0,57600) (default {DEFAULT_CONNECTION}, where the autopilot sends telemetry)",
    )
    parser.add_argument(
        "--timeout",
        type=number("--timeout", minimum=0, exclusive=True),
        default=default(10.0),
        metavar="S",
        help="seconds to wait for the vehicle's heartbeat (default 10)",
    )
    parser.add_argument(
        "--target-system",
        type=_system_id("--target-system"),
        default=default(None),
        metavar="ID",
        help="the vehicle's MAVLink system id (default: the first vehicle heard)",
    )
    parser.add_argument(
        "--sysid",
        type=_system_id("--sysid"),
        default=default(255),
        metavar="ID",
        help="this ground station's system id (default 255)",
    )
    parser.add_argument(
        "--signing-key",
        type=Path,
        default=default(None),
        metavar="FILE",
        help="sign with the passphrase on FILE's first line (MAVLink 2 signing; the key MAVProxy's 'signing "
        "key PASSPHRASE' makes) and accept only the vehicle's frames signed with it",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="groundstation",
        description=__doc__.split("\n\n")[0] + " " + _CONVENTIONS,
        epilog="Run 'groundstation COMMAND --help' for each command.",
    )
    _connection_options(parser, top=True)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)

    def sub(group: Any, name: str, text: str) -> argparse.ArgumentParser:
        child = group.add_parser(name, help=text, description=text + " " + _CONVENTIONS)
        _connection_options(child, top=False)
        return child

    formats = (
        "FILE: .waypoints or .txt (QGC WPL 110, MAVProxy and Mission Planner), .plan (QGroundControl) or "
        ".toml (local metres, docs/groundstation.md); the content decides where it is unmistakable."
    )
    for kind in _TYPES:
        group = commands.add_parser(
            kind, help=f"upload, download, clear or show the {kind}", description=f"The vehicle's {kind}. {formats}"
        ).add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
        upload = sub(group, "upload", f"check FILE's {kind} and send it; prints the vehicle's answer")
        upload.add_argument("file", type=Path, metavar="FILE", help=formats)
        download = sub(
            group,
            "download",
            f"fetch the vehicle's {kind} into FILE (format by its name; without FILE: QGC WPL to standard output)",
        )
        download.add_argument("file", type=Path, nargs="?", metavar="FILE", help=formats)
        sub(group, "clear", f"delete the vehicle's {kind}")
        show = sub(group, "show", f"list the vehicle's {kind} (or FILE's, checked, without a vehicle)")
        show.add_argument("file", type=Path, nargs="?", metavar="FILE")
        show.add_argument("--json", action="store_true", help="one JSON object per item")
    signing = commands.add_parser(
        "signing",
        help="key the vehicle's MAVLink 2 signing, or turn it off",
        description="MAVLink 2 signing (docs/protocol.md): once the vehicle has a key it refuses frames not "
        "signed with it. The key is the SHA-256 of the passphrase on --signing-key FILE's first line, as "
        "MAVProxy's 'signing setup PASSPHRASE' makes it.",
    ).add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
    setup = sub(signing, "setup", "send the key of --signing-key FILE to the vehicle (SETUP_SIGNING)")
    setup.add_argument(
        "--current-key",
        type=Path,
        metavar="FILE",
        help="the key the vehicle has now, to sign the change with (default: the vehicle is not keyed yet)",
    )
    sub(signing, "remove", "turn the vehicle's signing off (signed with --signing-key FILE, its key)")
    arm = sub(commands, "arm", "arm the vehicle (its pre-arm checks must pass)")
    arm.add_argument("--force", action="store_true", help="skip the pre-arm checks (MAVLink's 21196)")
    disarm = sub(commands, "disarm", "disarm the vehicle")
    disarm.add_argument("--force", action="store_true", help="disarm even where the vehicle would refuse")
    mode = sub(
        commands,
        "mode",
        "switch the flight mode (the vehicle's mode names, any case: HOLD, LOITER, "
        "AUTO, RTL, GUIDED for our autopilot and ArduPilot Rover; MISSION, LOITER, ... for PX4)",
    )
    mode.add_argument("name", metavar="NAME")
    goto = sub(
        commands,
        "goto",
        "sail to a point in GUIDED mode: X Y in metres East and North of home, or --lat/--lon in degrees",
    )
    goto.add_argument("x_m", type=number("X"), nargs="?", metavar="X", help="metres East of home")
    goto.add_argument("y_m", type=number("Y"), nargs="?", metavar="Y", help="metres North of home")
    goto.add_argument("--lat", type=number("--lat"), metavar="DEG", help="latitude, degrees")
    goto.add_argument("--lon", type=number("--lon"), metavar="DEG", help="longitude, degrees")
    sub(commands, "rtl", "return to launch (RTL)")
    params = commands.add_parser(
        "param",
        help="list, get, set, save or load parameters",
        description="The vehicle's parameters. Files: one 'NAME VALUE' per line "
        "(MAVProxy's param save; Mission Planner's NAME,VALUE is read too).",
    )
    actions = params.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
    listing = sub(actions, "list", "print every parameter")
    listing.add_argument("--json", action="store_true", help="one JSON object {name: value}")
    get = sub(actions, "get", "print one parameter")
    get.add_argument("name", metavar="NAME")
    setter = sub(actions, "set", "set one parameter; prints what the vehicle kept")
    setter.add_argument("name", metavar="NAME")
    setter.add_argument("value", type=number("VALUE"), metavar="VALUE")
    save = sub(actions, "save", "write every parameter to FILE")
    save.add_argument("file", type=Path, metavar="FILE")
    load = sub(actions, "load", "set the parameters of FILE that differ from the vehicle's")
    load.add_argument("file", type=Path, metavar="FILE")
    status = sub(
        commands, "status", "print one snapshot: mode, position, heading, speed, winds, waypoint, tack, last text, link"
    )
    status.add_argument("--json", action="store_true", help="one JSON object")
    watch = sub(commands, "watch", "a live view of the same, with events as they come (Ctrl-C ends it)")
    watch.add_argument(
        "--json", action="store_true", help="one JSON object per line: a status every second, each event as it comes"
    )
    watch.add_argument(
        "--duration",
        type=number("--duration", minimum=0, exclusive=True),
        metavar="S",
        help="stop after S seconds (default: run until Ctrl-C)",
    )
    watch.add_argument(
        "--rerun",
        metavar="SINK",
        help="also record the map and plots for the Rerun viewer: save:FILE.rrd, spawn or connect:URL "
        "(docs/recording.md)",
    )
    _add_plugins(commands)
    return parser


# -- helpers ----------------------------------------------------------------------------------


def signing_key(args: argparse.Namespace, option: str = "--signing-key") -> bytes | None:
    """The key of --signing-key FILE (or another option's; Failure, exit 2, for a file that cannot be used)."""
    path = getattr(args, option.lstrip("-").replace("-", "_"), None)
    if path is None:
        return None
    try:
        return load_key_file(path)
    except SigningError as err:
        raise Failure(f"groundstation: {option} {err}", 2) from None


def connect(args: argparse.Namespace, *, key: bytes | bool | None = True) -> GroundStation:
    """A ground station connected to the vehicle the options name; key: the signing key (True: --signing-key's)."""
    chosen = signing_key(args) if key is True else key or None
    try:
        connection = parse_connection(args.connect)
        gcs = GroundStation.open(
            connection,
            system_id=int(args.sysid),
            target_system=int(args.target_system) if args.target_system else None,
            signing_key=chosen,
        )
    except TransportError as err:
        hint = ""
        if "in use" in str(err) and args.connect.startswith(("udpin", "udp:")):
            hint = (
                "; another ground station listens there: give the autopilot a second --gcs HOST:PORT to "
                "listen on, or talk to it with --connect udpout:127.0.0.1:PORT (its 'gcs link' port)"
            )
        raise Failure(f"groundstation: {err}{hint}", 2) from None
    try:
        gcs.connect(timeout_s=args.timeout)
    except GroundStationError:
        where = gcs.transport.describe()
        gcs.close()
        check = (
            "is the autopilot running and sending here (autopilot --gcs HOST:PORT, default 127.0.0.1:14550)?"
            if connection.kind == "udpin"
            else "is the vehicle listening there? (one that signs its link answers only frames signed with its key: "
            "--signing-key FILE)"
        )
        who = f"vehicle {args.target_system} not" if args.target_system else "no vehicle"
        refused = gcs.stats.refused
        if refused:
            check = (
                f"{refused} frame(s) came that were not signed with this key: give the vehicle's key "
                "(--signing-key FILE), or set it with 'groundstation signing setup'"
            )
        raise Failure(f"groundstation: {who} heard on {where} within {args.timeout:g} s: {check}", 2) from None
    if gcs.vehicle_signs and chosen is None and args.command not in _READ_ONLY_COMMANDS:
        gcs.close()
        option = "--current-key FILE" if args.command == "signing" else "--signing-key FILE"
        raise Failure(
            f"groundstation: system {gcs.target_system} signs its link (MAVLink 2 signing) and refuses unsigned "
            f"commands: give its key with {option}",
            2,
        )
    return gcs


@contextlib.contextmanager
def _session(args: argparse.Namespace, *, key: bytes | bool | None = True) -> Iterator[GroundStation]:
    """A connected ground station for one command, closed after it (key: as `connect`)."""
    gcs = connect(args, key=key)
    try:
        yield gcs
    finally:
        gcs.close()


def _reasons(gcs: GroundStation, since: int) -> str:
    texts = list(dict.fromkeys(gcs.texts_since(since)))  # a re-sent request is refused again: say it once
    return f"; the vehicle says: {' | '.join(texts)}" if texts else ""


def _vehicle_home(gcs: GroundStation, *, instead: str) -> tuple[float, float, float]:
    """(lat_deg, lon_deg, alt_m) from HOME_POSITION, asked for if it has not come; `instead` says what the
    user can give when the vehicle has none."""
    try:
        home = gcs.home_position()
    except GroundStationError:
        raise Failure(f"groundstation: the vehicle reports no home position (no GPS fix yet?); {instead}") from None
    lat, lon, alt = home.latitude * 1e-7, home.longitude * 1e-7, home.altitude * 1e-3
    if not (-90 < lat < 90 and -180 <= lon <= 180):
        raise Failure(f"groundstation: the vehicle's home {lat:g}, {lon:g} is not a position; {instead}")
    return lat, lon, alt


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


def _json_safe(value: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(item) for item in value]
    return value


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
            print(json.dumps(_json_safe(row), allow_nan=False))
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


# -- missions and fences ------------------------------------------------------------------------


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
    with _session(args) as gcs:
        if needs_home:
            home = _vehicle_home(gcs, instead="give the file a [home] table with lat_deg and lon_deg")
            plan = _load(args.file, mission_type, home=lambda: home)
            items = plan.items(mission_type)
        since = len(gcs.statustexts)
        result = gcs.upload(items, mission_type=mission_type)
        if result != M.MAV_MISSION_ACCEPTED:
            raise Failure(f"groundstation: {kind} refused: {describe_mission_result(result)}{_reasons(gcs, since)}")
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
    with _session(args) as gcs:
        items = tuple(gcs.download(mission_type=mission_type))
        if args.file is None:
            sys.stdout.write(format_wpl(items))
            return 0
        if kind == "mission":
            plan = Plan(mission=items)
        else:
            home: tuple[MissionItem, ...] = ()
            if target_kind != "wpl":  # .plan and .toml place the fence and rally points around a home point
                lat, lon, alt = _vehicle_home(gcs, instead="download it as .waypoints, which needs no home")
                home = (home_item(lat, lon, alt),)
            plan = Plan(mission=home, fence=items) if kind == "fence" else Plan(mission=home, rally=items)
        if target_kind == "toml" and not plan.mission:
            lat, lon, alt = _vehicle_home(gcs, instead="download it as .waypoints or .plan")
            plan = Plan(mission=(home_item(lat, lon, alt),))
        written = save_plan(args.file, plan, mission_type=mission_type)
        print(
            f"{kind} of {len(items)} items from system {gcs.target_system} written to {args.file} ({_KINDS[written]})"
        )
        return 0


def _plan_clear(args: argparse.Namespace, kind: str) -> int:
    with _session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.clear(mission_type=_TYPES[kind])
        if result != M.MAV_MISSION_ACCEPTED:
            raise Failure(f"groundstation: clear refused: {describe_mission_result(result)}{_reasons(gcs, since)}")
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
    with _session(args) as gcs:
        items = gcs.download(mission_type=mission_type)
        try:
            home = _vehicle_home(gcs, instead="")
        except Failure:
            home = None
        _print_items(
            items,
            as_json=args.json,
            home=home,
            title=f"{kind} of system {gcs.target_system} ({len(items)} items; x, y metres from home)",
        )
        return 0


# -- commands -----------------------------------------------------------------------------------


def _acknowledged(gcs: GroundStation, what: str, result: int, since: int, *, done: str) -> int:
    if result != M.MAV_RESULT_ACCEPTED:
        raise Failure(f"groundstation: {what} refused: {describe_command_result(result)}{_reasons(gcs, since)}")
    print(f"{done} ({describe_command_result(result).split(' (')[0]})")
    return 0


def _signing(args: argparse.Namespace) -> int:
    """SETUP_SIGNING, then hear the vehicle under the new arrangement: its answer says what it did."""
    key = signing_key(args)
    if key is None:
        raise Failure("groundstation: signing needs --signing-key FILE (the passphrase on its first line)", 2)
    if args.action == "setup":
        current = signing_key(args, "--current-key")
        new_key, initial_timestamp, after = key, timestamp_from_unix(time.time()), key
    else:
        current, new_key, initial_timestamp, after = key, bytes(KEY_LENGTH), 0, None
    with _session(args, key=current) as gcs:
        since = len(gcs.statustexts)

        def send() -> None:
            gcs.send(
                gcs.link.setup_signing_encode(gcs.target_system, gcs.target_component, list(new_key), initial_timestamp)
            )

        send()
        answers = (SIGNING_ON_TEXT, SIGNING_OFF_TEXT, SETUP_REFUSED_TEXT)
        try:
            gcs.wait_for(
                lambda _m: any(t.startswith(answers) for t in gcs.texts_since(since)),
                timeout_s=args.timeout,
                what="the vehicle's answer to SETUP_SIGNING",
                resend=send,
            )
        except GroundStationError:
            raise Failure(
                f"groundstation: the vehicle did not answer SETUP_SIGNING within {args.timeout:g} s"
                + (" (is it keyed? then give its key with --current-key FILE)" if current is None else "")
            ) from None
        answer = next(t for t in gcs.texts_since(since) if t.startswith(answers))
        if answer.startswith(SETUP_REFUSED_TEXT):
            raise Failure(f"groundstation: {answer}")
        gcs.sign_with(after)
        gcs.wait_for(
            lambda m: m.get_type() == "HEARTBEAT",
            timeout_s=args.timeout,
            what="a heartbeat " + ("signed with the new key" if after else "after signing was turned off"),
        )
    print(f"system {gcs.target_system}: {answer}")
    return 0


def _arm(args: argparse.Namespace, *, arm: bool) -> int:
    with _session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.arm(force=args.force) if arm else gcs.disarm(force=args.force)
        word = "arm" if arm else "disarm"
        return _acknowledged(gcs, word, result, since, done=f"{word}ed system {gcs.target_system}")


def _mode(args: argparse.Namespace) -> int:
    with _session(args) as gcs:
        since = len(gcs.statustexts)
        try:
            result = gcs.set_mode(args.name.strip())
        except GroundStationError as err:
            if "unknown mode" in str(err):
                raise Failure(f"groundstation: {err}", 2) from None
            raise
        return _acknowledged(
            gcs,
            f"mode {args.name.strip().upper()}",
            result,
            since,
            done=f"system {gcs.target_system} in {args.name.strip().upper()}",
        )


def _goto(args: argparse.Namespace) -> int:
    local = args.x_m is not None or args.y_m is not None
    geodetic = args.lat is not None or args.lon is not None
    if (
        local == geodetic
        or (local and (args.x_m is None or args.y_m is None))
        or (geodetic and (args.lat is None or args.lon is None))
    ):
        raise Failure("groundstation goto: give X Y (metres East, North of home) or --lat LAT --lon LON", 2)
    if local and max(abs(args.x_m), abs(args.y_m)) > _MAX_LOCAL_M:
        raise Failure(
            f"groundstation goto: {args.x_m:g}, {args.y_m:g} m is farther than {_MAX_LOCAL_M:g} m from "
            "home: give far points as --lat --lon",
            2,
        )
    if geodetic and not (-90 <= args.lat <= 90 and -180 <= args.lon <= 180):
        raise Failure(
            f"groundstation goto: {args.lat:g}, {args.lon:g} is not a position (lat -90..90, lon -180..180)", 2
        )
    with _session(args) as gcs:
        if local:
            home = _vehicle_home(gcs, instead="give the point as --lat LAT --lon LON")
            lat, lon, _ = LocalFrame(*home).to_geodetic(args.x_m, args.y_m, 0.0)
        else:
            lat, lon = args.lat, args.lon
        since = len(gcs.statustexts)
        x, y = int(round(lat * 1e7)), int(round(lon * 1e7))
        result = gcs.command_int(
            M.MAV_CMD_DO_REPOSITION,
            frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
            params=(-1.0, float(M.MAV_DO_REPOSITION_FLAGS_CHANGE_MODE), 0.0, math.nan),
            x=x,
            y=y,
        )
        # Older vehicles: GUIDED, then a "guided" mission item (current = 2), as MAVProxy's `guided`.
        if result == M.MAV_RESULT_UNSUPPORTED and gcs.set_mode("GUIDED") == M.MAV_RESULT_ACCEPTED:
            item = MissionItem(seq=0, frame=WAYPOINT_FRAME, command=M.MAV_CMD_NAV_WAYPOINT, x=x, y=y)
            gcs.send(
                gcs.link.mission_item_int_encode(
                    gcs.target_system,
                    gcs.target_component,
                    0,
                    item.frame,
                    item.command,
                    2,
                    1,
                    0,
                    0,
                    0,
                    0,
                    x,
                    y,
                    0.0,
                    M.MAV_MISSION_TYPE_MISSION,
                )
            )
            ack = gcs.wait_for(lambda m: m.get_type() == "MISSION_ACK", timeout_s=5.0, what="MISSION_ACK")
            result = M.MAV_RESULT_ACCEPTED if ack.type == M.MAV_MISSION_ACCEPTED else M.MAV_RESULT_DENIED
        return _acknowledged(
            gcs, "goto", result, since, done=f"system {gcs.target_system} sailing to {lat:.7f}, {lon:.7f} (GUIDED)"
        )


def _rtl(args: argparse.Namespace) -> int:
    with _session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        if result == M.MAV_RESULT_UNSUPPORTED:
            result = gcs.set_mode("RTL")
        return _acknowledged(gcs, "RTL", result, since, done=f"system {gcs.target_system} returning to launch")


# -- parameters -----------------------------------------------------------------------------------


def _known_parameter(gcs: GroundStation, name: str) -> float:
    since = len(gcs.statustexts)
    try:
        return gcs.get_parameter(name, timeout_s=3.0)
    except GroundStationError:
        reasons = _reasons(gcs, since)
        if reasons:  # ours says "Unknown parameter"; ArduPilot and PX4 stay silent
            raise Failure(f"groundstation: the vehicle has no parameter {name!r}{reasons}") from None
        raise Failure(
            f"groundstation: no PARAM_VALUE for {name!r} within 3 s: the vehicle has no such parameter, "
            "or did not answer"
        ) from None


def _param(args: argparse.Namespace) -> int:
    if args.action == "set" and not abs(args.value) <= _FLOAT32_MAX:
        raise Failure(
            f"groundstation: {args.value:g} does not fit a MAVLink parameter (float32, +-{_FLOAT32_MAX:.7g})", 2
        )
    if args.action == "load":
        try:
            wanted = parse_params(read_text_file(Path(args.file), what="a parameter file"), source=str(args.file))
        except (ParamFileError, PlanFileError) as err:
            raise Failure(f"groundstation: {err}", 2) from None
    with _session(args) as gcs:
        if args.action == "list":
            values = gcs.parameters()
            if args.json:
                print(json.dumps(_json_safe(values), allow_nan=False, sort_keys=True))
            else:
                sys.stdout.write(format_params(values))
            return 0
        if args.action == "save":
            values = gcs.parameters()
            try:
                Path(args.file).write_text(format_params(values), encoding="utf-8")
            except OSError as err:
                raise Failure(f"groundstation: {args.file}: cannot write: {err.strerror or err}", 2) from None
            print(f"{len(values)} parameters of system {gcs.target_system} written to {args.file}")
            return 0
        if args.action == "get":
            value = _known_parameter(gcs, args.name)
            print(f"{args.name} {number_text(value)}")
            return 0
        if args.action == "set":
            _known_parameter(gcs, args.name)
            return 0 if _set_one(gcs, args.name, args.value, verbose=True) else 1
        current = gcs.parameters()
        changed = unchanged = 0
        failures = []
        for name, value in wanted.items():
            if name not in current:
                failures.append(f"{name}: the vehicle has no such parameter")
            elif float32(current[name]) == float32(value):
                unchanged += 1
            elif _set_one(gcs, name, value, verbose=False, failures=failures):
                changed += 1
        print(f"{args.file}: {changed} set, {unchanged} unchanged, {len(failures)} refused")
        for failure in failures:
            print(f"  {failure}", file=sys.stderr)
        return 1 if failures else 0


def _set_one(gcs: GroundStation, name: str, value: float, *, verbose: bool, failures: list[str] | None = None) -> bool:
    since = len(gcs.statustexts)
    kept = gcs.set_parameter(name, value)
    if float32(kept) == float32(value):
        if verbose:
            print(f"{name} {number_text(kept)}")
        return True
    texts = gcs.texts_since(since)
    reason = f"{name} = {number_text(value)} refused, it stays {number_text(kept)}" + (
        f": {' | '.join(texts)}" if texts else ""
    )
    if failures is not None:
        failures.append(reason)
    else:
        print(f"groundstation: {reason}", file=sys.stderr)
    return False


# -- status and watch -----------------------------------------------------------------------------

_STATUS_MESSAGES = (
    "HEARTBEAT",
    "GLOBAL_POSITION_INT",
    "ATTITUDE",
    "WIND",
    "MISSION_CURRENT",
    "SYS_STATUS",
    "HOME_POSITION",
    "VFR_HUD",
)


def _snapshot(gcs: GroundStation) -> Any:
    texts = gcs.statustexts
    return snapshot(
        gcs.last,
        now_s=time.monotonic(),
        heard_s=gcs.last_heard_s,
        vehicle_type=gcs.vehicle_type,
        autopilot=gcs.autopilot,
        last_text=texts[-1] if texts else None,
        rate_hz=gcs.stats.rate_hz(),
        loss_percent=gcs.stats.loss_percent,
    )


def _request_home(gcs: GroundStation) -> None:
    gcs.send(
        gcs.link.command_long_encode(
            gcs.target_system,
            gcs.target_component,
            M.MAV_CMD_REQUEST_MESSAGE,
            0,
            M.MAVLINK_MSG_ID_HOME_POSITION,
            0,
            0,
            0,
            0,
            0,
            0,
        )
    )


def _status(args: argparse.Namespace) -> int:
    with _session(args) as gcs:
        _request_home(gcs)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and not all(kind in gcs.last for kind in _STATUS_MESSAGES):
            gcs.poll()
        end = time.monotonic() + 0.3  # a little longer for the link figures
        while time.monotonic() < end:
            gcs.poll()
        state = _snapshot(gcs)
        if args.json:
            print(status_json(state, system=gcs.target_system))
        else:
            print(f"system {gcs.target_system} on {gcs.transport.describe()}")
            for label, value in format_status(state):
                print(f"  {label:<14} {value}")
        return 0


def _events(gcs: GroundStation, emit: Callable[[str, dict[str, Any]], None]) -> None:
    """Turn messages into events: texts, mode and arming changes, waypoints reached."""
    previous: dict[str, Any] = {}

    def listener(message: Any) -> None:
        kind = message.get_type()
        if kind == "STATUSTEXT":
            severity = M.enums["MAV_SEVERITY"].get(int(message.severity))
            emit(
                "text",
                {
                    "severity": severity.name.removeprefix("MAV_SEVERITY_") if severity else message.severity,
                    "text": gcs.statustexts[-1],
                },
            )
        elif kind == "MISSION_ITEM_REACHED":
            emit("reached", {"seq": int(message.seq), "text": f"reached waypoint #{message.seq}"})
        elif kind == "HEARTBEAT":
            mode, armed = gcs.mode(), gcs.armed()
            if previous.get("mode") not in (None, mode):
                emit("mode", {"mode": mode, "text": f"mode {previous['mode']} -> {mode}"})
            if previous.get("armed") not in (None, armed):
                emit("armed", {"armed": armed, "text": "armed" if armed else "disarmed"})
            previous.update(mode=mode, armed=armed)

    gcs.listeners.append(listener)


def _start_recording(gcs: GroundStation, sink: str) -> Any:
    from groundstation.recording import GroundStationRecording
    from sailcommon.recording import Recorder, RecordingError

    try:
        recording = GroundStationRecording(
            Recorder(
                sink,
                application_id="sailsitl",
                properties={"system_id": gcs.target_system, "link": gcs.transport.describe()},
            )
        )
    except RecordingError as err:
        raise Failure(f"groundstation: {err}", 2) from None
    try:
        home = _vehicle_home(gcs, instead="")
        try:  # our vehicle's default acceptance radius; other vehicles' circles get 5 m
            default = gcs.get_parameter("NAV_ACCEPT_M", timeout_s=2.0)
        except GroundStationError:
            default = 5.0
        recording.plans(
            mission=gcs.download(),
            fence=gcs.download(mission_type=M.MAV_MISSION_TYPE_FENCE),
            home=LocalFrame(*home),
            default_radius_m=default,
        )
    except (Failure, GroundStationError):
        pass  # no home or no plans to draw: the boat, its winds and plots still are
    gcs.listeners.append(
        lambda message: recording.update(gcs, _snapshot(gcs)) if message.get_type() == "GLOBAL_POSITION_INT" else None
    )
    return recording


def _watch(args: argparse.Namespace) -> int:
    with _session(args) as gcs:
        deadline = math.inf if args.duration is None else time.monotonic() + args.duration
        recording = _start_recording(gcs, args.rerun) if args.rerun else None
        try:
            _request_home(gcs)
            if not args.json:
                return _watch_live(gcs, deadline, recording)

            def emit(kind: str, data: dict[str, Any]) -> None:
                print(json.dumps({"type": "event", "event": kind, **data}, default=str), flush=True)
                if recording is not None:
                    recording.text(gcs, str(data.get("text", kind)), warning=data.get("severity") in _WARNINGS)

            _events(gcs, emit)
            next_status = time.monotonic() + 1.0
            while time.monotonic() < deadline:
                gcs.poll(0.05)
                if time.monotonic() >= next_status:
                    next_status += 1.0
                    print(status_json(_snapshot(gcs), type="status", system=gcs.target_system), flush=True)
            return 0
        except KeyboardInterrupt:
            return 0
        finally:
            if recording is not None:
                recording.close()


_WARNINGS = ("EMERGENCY", "ALERT", "CRITICAL", "ERROR", "WARNING")


def _watch_live(gcs: GroundStation, deadline: float, recording: Any = None) -> int:
    from rich.console import Console
    from rich.live import Live
    from rich.table import Table

    console = Console()

    def emit(kind: str, data: dict[str, Any]) -> None:
        stamp = time.strftime("%H:%M:%S")
        style = {"text": "", "reached": "green", "mode": "cyan", "armed": "yellow"}[kind]
        console.print(
            f"[dim]{stamp}[/dim] [{style}]{data['text']}[/{style}]" if style else f"[dim]{stamp}[/dim] {data['text']}",
            highlight=False,
        )
        if recording is not None:
            recording.text(gcs, str(data["text"]), warning=data.get("severity") in _WARNINGS)

    _events(gcs, emit)

    def table() -> Table:
        view = Table(
            title=f"system {gcs.target_system} on {gcs.transport.describe()}", show_header=False, title_justify="left"
        )
        view.add_column(style="bold")
        view.add_column()
        for label, value in format_status(_snapshot(gcs)):
            view.add_row(label, value)
        return view

    with Live(table(), console=console, refresh_per_second=4, transient=False) as live:
        next_draw = 0.0
        while time.monotonic() < deadline:
            gcs.poll(0.05)
            if time.monotonic() >= next_draw:
                next_draw = time.monotonic() + 0.25
                live.update(table())
    return 0


# -- entry ----------------------------------------------------------------------------------------

PLUGIN_GROUP = "groundstation.commands"


def _add_plugins(commands: Any) -> None:
    """Sub-commands that other installed packages add (entry point group groundstation.commands: a
    function that takes the sub-parsers and sets `plugin_handler`), e.g. `scenario` from the runner; found
    by name at run time, so this package imports none of them."""
    for entry in sorted(importlib.metadata.entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        try:
            entry.load()(commands)
        except Exception as err:  # a broken plugin must not take the other commands with it
            print(f"groundstation: the {entry.name!r} command is unavailable: {err}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    plugin = getattr(args, "plugin_handler", None)
    if plugin is not None:
        return int(plugin(args))
    if args.command in _TYPES:
        action = {"upload": _plan_upload, "download": _plan_download, "clear": _plan_clear, "show": _plan_show}
        return action[args.action](args, args.command)
    handlers: dict[str, Callable[[argparse.Namespace], int]] = {
        "arm": lambda a: _arm(a, arm=True),
        "disarm": lambda a: _arm(a, arm=False),
        "mode": _mode,
        "goto": _goto,
        "rtl": _rtl,
        "param": _param,
        "status": _status,
        "watch": _watch,
        "signing": _signing,
    }
    return handlers[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except BrokenPipeError:
        # The reader went away (`watch --json | head -1`): stop quietly, as Unix tools do.
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - replaces the closed pipe until exit
        return 0
    except Failure as failure:
        print(str(failure), file=sys.stderr)
        return failure.code
    except PlanFileError as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 2
    except (GroundStationError, TransportError) as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
