"""The `autopilot` command: the MAVLink vehicle.

autopilot --udp [HOST:PORT]     fly the boat in `sitl` (default 127.0.0.1:4560)
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import socket
import sys
from collections.abc import Sequence
from pathlib import Path

from autopilot.params import ParameterTable
from autopilot.polar import PolarError, polar_from
from autopilot.process import Autopilot, AutopilotConfig
from sailcommon.boat import ParamsError, load_boat_params, reference_boat_params
from sailcommon.cliutil import Parser, stop_on_signals
from sailcommon.gcslink import GCS_PORT, VEHICLE_SYSTEM_ID
from sailcommon.signing import SigningError, load_key_file
from sailcommon.simlink import SIM_PORT
from sailcommon.threads import one_blas_thread_from_now


def _address(text: str) -> tuple[str, int]:
    found = re.fullmatch(r"([\w.\-]+):(\d{1,5})", text.strip())
    if not found or not 0 <= int(found[2]) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT, e.g. 127.0.0.1:{SIM_PORT}")
    try:  # resolved once, here: a name that does not resolve is an error now, not silence later
        host = socket.getaddrinfo(found[1], int(found[2]), socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except (OSError, UnicodeError) as err:
        raise argparse.ArgumentTypeError(f"{found[1]!r} is not a host this machine can find ({err})") from None
    return str(host), int(found[2])


def _default_state_file(system_id: int) -> Path:
    base = Path(os.environ.get("XDG_STATE_HOME") or Path.home() / ".local" / "state")
    return base / "sailsitl" / f"autopilot-sysid{system_id}.json"


def _host(text: str) -> str:
    """A host name or address -> its IPv4 address, resolved once here (the frames' source addresses are)."""
    try:
        return str(socket.getaddrinfo(text.strip(), None, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0])
    except (OSError, UnicodeError) as err:
        raise argparse.ArgumentTypeError(f"{text!r} is not a host this machine can find ({err})") from None


def _state_file(option: str | None, system_id: int) -> Path | None:
    if option is None:
        return _default_state_file(system_id)
    return Path(option) if option else None


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="autopilot",
        description="The sailboat autopilot, a MAVLink vehicle (docs/protocol.md). "
        "It flies the boat in the simulator over the simulator link and talks to ground stations "
        "(MAVProxy, QGroundControl) as an ArduPilot-style surface boat.",
    )
    parser.add_argument(
        "--udp",
        nargs="?",
        const=f"127.0.0.1:{SIM_PORT}",
        default=f"127.0.0.1:{SIM_PORT}",
        type=_address,
        metavar="HOST:PORT",
        help=f"the simulator (sitl) to fly against (default 127.0.0.1:{SIM_PORT})",
    )
    parser.add_argument(
        "--gcs",
        action="append",
        type=_address,
        metavar="HOST:PORT",
        help=f"where to send telemetry (repeatable; default 127.0.0.1:{GCS_PORT}, where MAVProxy "
        "and QGroundControl listen). Anyone who talks to the vehicle is answered too.",
    )
    parser.add_argument(
        "--gcs-bind",
        type=_address,
        default=("127.0.0.1", 0),
        metavar="HOST:PORT",
        help="local address of the ground-station socket (default 127.0.0.1, a free port)",
    )
    parser.add_argument(
        "--sysid", type=int, default=VEHICLE_SYSTEM_ID, help=f"MAVLink system id (default {VEHICLE_SYSTEM_ID})"
    )
    parser.add_argument(
        "--state-file",
        type=str,
        help="where missions, fences and parameters persist across restarts (default "
        "$XDG_STATE_HOME/sailsitl/autopilot-sysid<ID>.json, ~/.local/state/... without XDG_STATE_HOME; printed at "
        "start-up); '' keeps nothing: every start is a fresh vehicle",
    )
    parser.add_argument("--boat", type=Path, help="boat parameter file (default: the reference boat)")
    parser.add_argument(
        "--polar",
        type=Path,
        help="the boat's polar, a .pol table in knots (OpenCPN/qtVlm layout; default: the reference boat's)",
    )
    parser.add_argument(
        "--rerun",
        metavar="SINK",
        help="record the run for the Rerun viewer: save:FILE.rrd, spawn (start a viewer on this machine) or "
        "connect:URL (a running viewer); map, plots and log laid out (docs/recording.md)",
    )
    parser.add_argument(
        "--rerun-id",
        metavar="ID",
        help="the recording id: recordings of the same run with the same id (the simulator's truth, saved by "
        "the scenario runner) merge in the viewer (default: a new one)",
    )
    parser.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="sign the ground-station link with the passphrase on FILE's first line (MAVLink 2 signing, the key "
        "MAVProxy's 'signing key PASSPHRASE' makes): unsigned and wrongly signed frames are then refused "
        "(docs/protocol.md). Without it, a ground station's SETUP_SIGNING sets the key",
    )
    parser.add_argument(
        "--trust-keying-from",
        action="append",
        type=_host,
        metavar="HOST",
        help="a host (besides this one, 127.0.0.1) whose ground station may key the vehicle's signing with "
        "SETUP_SIGNING (repeatable). Keying is taken only while disarmed, and a key once set changes only by a "
        "frame signed with it",
    )
    parser.add_argument(
        "--aivdm-in",
        type=_address,
        metavar="HOST:PORT",
        help="take AIS as NMEA AIVDM sentences on this UDP address (an AIS receiver's network output, or sitl "
        "--aivdm-out), beside AIS_VESSEL from the simulator link; e.g. 127.0.0.1:10110",
    )
    parser.add_argument(
        "--lockstep",
        action="store_true",
        help="the simulator runs in lockstep: plan inside the frame, so runs are deterministic "
        "(in real time the planner runs beside the control loop)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(stream=sys.stderr, level=logging.INFO, format="autopilot: %(message)s")
    one_blas_thread_from_now()  # the planner's small matrices: a BLAS pool only delays them (sailcommon.threads)
    if not 1 <= args.sysid <= 255:
        print(f"autopilot: --sysid must be 1-255, got {args.sysid}", file=sys.stderr)
        return 2
    try:
        signing_key = load_key_file(args.signing_key) if args.signing_key else None
    except SigningError as err:
        print(f"autopilot: --signing-key {err}", file=sys.stderr)
        return 2
    config = AutopilotConfig(
        sim_address=args.udp,
        gcs_bind=args.gcs_bind,
        gcs_targets=tuple(args.gcs) if args.gcs else (("127.0.0.1", GCS_PORT),),
        system_id=args.sysid,
        state_file=_state_file(args.state_file, args.sysid),
        synchronous_planning=args.lockstep,
        rerun=args.rerun,
        rerun_id=args.rerun_id,
        signing_key=signing_key,
        trusted_keying_hosts=("127.0.0.1", *(args.trust_keying_from or ())),
        aivdm_bind=args.aivdm_in,
    )
    try:
        boat = load_boat_params(args.boat) if args.boat else reference_boat_params()
        vehicle = Autopilot(config, boat=boat, polar=polar_from(args.polar), params=ParameterTable())
    except (ParamsError, PolarError, ValueError) as err:
        print(f"autopilot: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"autopilot: {err}", file=sys.stderr)
        return 1

    stop_on_signals(vehicle.stop)
    host, port = vehicle.gcs_address
    print(
        f"autopilot: gcs link on udp:{host}:{port}, simulator at udp:{args.udp[0]}:{args.udp[1]}, "
        f"state in {config.state_file or 'memory only (--state-file empty)'}, {vehicle.signing_status()}",
        flush=True,
    )
    try:
        vehicle.run()
    finally:
        vehicle.close()
        if not args.lockstep:
            print(f"autopilot: {vehicle.loop_watch.summary().text()}", file=sys.stderr, flush=True)
        print("autopilot: stopped", file=sys.stderr, flush=True)
    return 0
