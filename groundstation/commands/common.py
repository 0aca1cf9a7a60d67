"""What every command group shares: the connection options, the connected session, the failure that
`main` turns into an exit code, and the vehicle's home."""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from groundstation.client import GroundStation, GroundStationError
from groundstation.transport import DEFAULT_CONNECTION, TransportError, parse_connection
from sailcommon.cliutil import number
from sailcommon.signing import SigningError, load_key_file
from sailcommon.vehicle_links import running_vehicles

_READ_ONLY_COMMANDS = ("status", "watch")
"""what works without the key of a signing vehicle: its telemetry is signed, not secret"""
CONVENTIONS = (
    "Conventions: local positions are metres East (x) and North (y) of the vehicle's home; "
    "angles at this boundary are degrees, compass (clockwise from North); wind is where it comes from."
)


class Failure(Exception):
    """The operation did not succeed: print the text, exit with the code."""

    def __init__(self, text: str, code: int = 1) -> None:
        super().__init__(text)
        self.code = code


def _system_id(name: str) -> Callable[[str], float]:
    whole = number(name, minimum=1, integer=True)

    def convert(text: str) -> float:
        value = whole(text)
        if value > 255:
            raise argparse.ArgumentTypeError(f"{name} must be a MAVLink system id 1..255, got {text!r}")
        return value

    return convert


def connection_options(parser: argparse.ArgumentParser, *, top: bool) -> None:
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


def add_command(group: Any, name: str, text: str) -> argparse.ArgumentParser:
    """A sub-command that talks to a vehicle: the connection options again, so they work after its name too."""
    child = group.add_parser(name, help=text, description=text + " " + CONVENTIONS)
    connection_options(child, top=False)
    return child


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
    target = int(args.target_system) if args.target_system else None
    try:
        connection = parse_connection(args.connect)
        try:
            gcs = GroundStation.open(connection, system_id=int(args.sysid), target_system=target, signing_key=chosen)
        except TransportError as err:
            if "in use" not in str(err) or connection.kind != "udpin":
                raise
            # Another ground station (`watch`, MAVProxy) listens there: talk to the vehicle's own port instead.
            connection = parse_connection(_vehicle_port(args.connect, target))
            gcs = GroundStation.open(connection, system_id=int(args.sysid), target_system=target, signing_key=chosen)
    except TransportError as err:
        raise Failure(f"groundstation: {err}", 2) from None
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


def _vehicle_port(listening: str, target: int | None) -> str:
    """udpout:HOST:PORT of the one vehicle running here (of system `target` when given), as its autopilot
    publishes it (sailcommon.vehicle_links); TransportError when there is none, or more than one to choose."""
    vehicles = [v for v in running_vehicles() if target is None or v.system_id == target]
    if len(vehicles) == 1:
        (vehicle,) = vehicles
        found = f"udpout:{vehicle.host}:{vehicle.port}"
        print(
            f"groundstation: {listening} is taken (another ground station listens there); "
            f"talking to vehicle {vehicle.system_id} at its own port, {found}",
            file=sys.stderr,
        )
        return found
    if vehicles:
        listed = ", ".join(f"system {v.system_id} at udpout:{v.host}:{v.port}" for v in vehicles)
        raise TransportError(
            f"{listening} is taken (another ground station listens there) and {len(vehicles)} vehicles run here "
            f"({listed}): choose one with --target-system ID or --connect udpout:HOST:PORT"
        )
    raise TransportError(
        f"{listening} is taken (another ground station listens there) and no autopilot running here says where "
        "it listens: give the autopilot a second --gcs HOST:PORT to listen on, or --connect udpout:HOST:PORT "
        "(its 'gcs link' port)"
    )


@contextlib.contextmanager
def session(args: argparse.Namespace, *, key: bytes | bool | None = True) -> Iterator[GroundStation]:
    """A connected ground station for one command, closed after it (key: as `connect`)."""
    gcs = connect(args, key=key)
    try:
        yield gcs
    finally:
        gcs.close()


def refusal(gcs: GroundStation, since: int, what: str, result_name: str) -> Failure:
    """'groundstation: arm refused: PreArm: no GPS fix (MAV_RESULT_DENIED)': the vehicle's own reason first,
    then the result's name, and no gloss of it (MAVLink's descriptions of a result fit few refusals: DENIED's
    speaks of a reserved parameter)."""
    texts = list(dict.fromkeys(gcs.texts_since(since)))  # a re-sent request is refused again: say it once
    if texts:
        return Failure(f"groundstation: {what} refused: {' | '.join(texts)} ({result_name})")
    return Failure(f"groundstation: {what} refused ({result_name}; the vehicle gave no reason)")


def vehicle_home(gcs: GroundStation, *, instead: str) -> tuple[float, float, float]:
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


def json_safe(value: Any) -> Any:
    """JSON has no NaN or infinity: they become null."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(item) for item in value]
    return value
