"""`groundstation arm`, `disarm`, `mode`, `goto` and `rtl`: one command each, acknowledged by the vehicle."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

from groundstation.client import GroundStation, GroundStationError, result_name
from groundstation.commands.common import Failure, add_command, refusal, session, vehicle_home
from groundstation.plan import WAYPOINT_FRAME
from sailcommon.cliutil import number
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M

_MAX_LOCAL_M = 1e6  # as the local-metres files: beyond it the flat-earth frame means little


def add_parsers(commands: Any) -> None:
    arm = add_command(commands, "arm", "arm the vehicle (its pre-arm checks must pass)")
    arm.add_argument("--force", action="store_true", help="skip the pre-arm checks (MAVLink's 21196)")
    disarm = add_command(commands, "disarm", "disarm the vehicle")
    disarm.add_argument("--force", action="store_true", help="disarm even where the vehicle would refuse")
    mode = add_command(
        commands,
        "mode",
        "switch the flight mode (the vehicle's mode names, any case: HOLD, LOITER, "
        "AUTO, RTL, GUIDED for our autopilot and ArduPilot Rover; MISSION, LOITER, ... for PX4)",
    )
    mode.add_argument("name", metavar="NAME")
    goto = add_command(
        commands,
        "goto",
        "sail to a point in GUIDED mode: X Y in metres East and North of home, or --lat/--lon in degrees",
    )
    goto.add_argument("x_m", type=number("X"), nargs="?", metavar="X", help="metres East of home")
    goto.add_argument("y_m", type=number("Y"), nargs="?", metavar="Y", help="metres North of home")
    goto.add_argument("--lat", type=number("--lat"), metavar="DEG", help="latitude, degrees")
    goto.add_argument("--lon", type=number("--lon"), metavar="DEG", help="longitude, degrees")
    add_command(commands, "rtl", "return to launch (RTL)")


def _acknowledged(gcs: GroundStation, what: str, result: int, since: int, *, done: str) -> int:
    if result != M.MAV_RESULT_ACCEPTED:
        raise refusal(gcs, since, what, result_name(result))
    print(f"{done} ({result_name(result)})")
    return 0


def _arm(args: argparse.Namespace, *, arm: bool) -> int:
    with session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.arm(force=args.force) if arm else gcs.disarm(force=args.force)
        word = "arm" if arm else "disarm"
        return _acknowledged(gcs, word, result, since, done=f"{word}ed system {gcs.target_system}")


def _mode(args: argparse.Namespace) -> int:
    with session(args) as gcs:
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
    with session(args) as gcs:
        if local:
            home = vehicle_home(gcs, instead="give the point as --lat LAT --lon LON")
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
    with session(args) as gcs:
        since = len(gcs.statustexts)
        result = gcs.command(M.MAV_CMD_NAV_RETURN_TO_LAUNCH)
        if result == M.MAV_RESULT_UNSUPPORTED:
            result = gcs.set_mode("RTL")
        return _acknowledged(gcs, "RTL", result, since, done=f"system {gcs.target_system} returning to launch")


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {
    "arm": lambda a: _arm(a, arm=True),
    "disarm": lambda a: _arm(a, arm=False),
    "mode": _mode,
    "goto": _goto,
    "rtl": _rtl,
}
