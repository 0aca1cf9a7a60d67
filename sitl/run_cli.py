"""`sitl` (no sub-command): run the simulator process. Options, parsing of the
user-facing formats (degrees, SPEED@DIR), start-up and shutdown."""

from __future__ import annotations

import argparse
import logging
import math
import re
import socket
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sailcommon.boat import BoatParams, ParamsError, load_boat_params, reference_boat_params
from sailcommon.cliutil import Parser, number, stop_on_signals
from sailcommon.frames import LocalFrame
from sailcommon.simlink import SIM_PORT
from sailcommon.wind_text import toward_ccw_east_deg, wind_both_text
from sitl.environment import WindParams, WindShift
from sitl.model import CALM_WATER, BoatModel, Wave
from sitl.sensors import SensorParams
from sitl.server import DEFAULT_HOME, SimConfig, Simulator
from sitl.traffic import load_traffic_file

_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"
# The world the model integrates (measured: steeper or shorter waves, or stronger winds, make the adaptive
# step shrink to nothing: a 0.3 m, 5 m wave ends in 'step size underflow', a 25 m/s wind crawls).
MAX_WIND_M_S = 20.0
MAX_WAVE_AMPLITUDE_M = 2.0
MAX_WAVE_STEEPNESS = 0.05
"""amplitude / wavelength"""
MIN_WAVELENGTH_M = 8.0
MAX_GUST_SIGMA_M_S = 5.0


def _match(pattern: str, text: str, what: str, example: str) -> re.Match[str]:
    found = re.fullmatch(pattern, text.strip())
    if not found:
        raise argparse.ArgumentTypeError(f"{what} {text!r} is not in the form {example}")
    return found


def parse_wind(text: str) -> tuple[float, float]:
    """'SPEED@DIR' -> (speed_m_s, toward_rad)."""
    found = _match(rf"({_NUMBER})@({_NUMBER})", text, "wind", "SPEED@DIR, e.g. 5@-135")
    speed, direction = float(found[1]), float(found[2])
    if not (math.isfinite(speed) and 0 <= speed <= MAX_WIND_M_S):
        raise argparse.ArgumentTypeError(f"wind speed must be 0-{MAX_WIND_M_S:g} m/s, got {speed:g}")
    if not (math.isfinite(direction) and abs(direction) <= 3600):
        raise argparse.ArgumentTypeError(f"wind direction must be a finite angle in degrees, got {direction:g}")
    return speed, math.radians(direction)


def parse_wind_from(text: str) -> tuple[float, float]:
    """'SPEED@FROM' (compass degrees the wind comes from, the marine form) -> (speed_m_s, toward_rad)."""
    found = _match(rf"({_NUMBER})@({_NUMBER})", text, "wind", "SPEED@FROM, e.g. 5@045")
    speed, _ = parse_wind(f"{found[1]}@0")
    from_deg = float(found[2])
    if not (math.isfinite(from_deg) and 0 <= from_deg <= 360):
        raise argparse.ArgumentTypeError(f"wind direction must be compass degrees 0-360 (from), got {from_deg:g}")
    return speed, math.radians(toward_ccw_east_deg(from_deg))


def parse_waves(text: str) -> Wave:
    found = _match(rf"({_NUMBER})@({_NUMBER})(?::({_NUMBER}))?", text, "waves", "AMP@DIR[:LENGTH], e.g. 0.5@45:20")
    try:
        wave = Wave(
            amplitude_m=float(found[1]),
            direction_rad=math.radians(float(found[2])),
            length_m=float(found[3]) if found[3] else 50.0,
        )
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    if wave.amplitude_m > 0 and (
        wave.amplitude_m > MAX_WAVE_AMPLITUDE_M
        or wave.length_m < MIN_WAVELENGTH_M
        or wave.amplitude_m > MAX_WAVE_STEEPNESS * wave.length_m
    ):
        raise argparse.ArgumentTypeError(
            f"waves {text!r}: the model integrates waves up to {MAX_WAVE_AMPLITUDE_M:g} m high, "
            f"{MIN_WAVELENGTH_M:g} m long or more, and no higher than {MAX_WAVE_STEEPNESS:g} of their length"
        )
    return wave


def parse_shift(text: str) -> WindShift:
    found = _match(
        rf"({_NUMBER})@({_NUMBER})@({_NUMBER})(?::({_NUMBER}))?",
        text,
        "wind shift",
        "TIME@SPEED@DIR[:RAMP], e.g. 120@6@-100:30",
    )
    if not 0 <= float(found[2]) <= MAX_WIND_M_S:
        raise argparse.ArgumentTypeError(f"wind shift speed must be 0-{MAX_WIND_M_S:g} m/s, got {found[2]}")
    try:
        return WindShift(
            at_s=float(found[1]),
            speed_m_s=float(found[2]),
            toward_rad=math.radians(float(found[3])),
            ramp_s=float(found[4]) if found[4] else 10.0,
        )
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _gust_sigma(text: str) -> float:
    value = number("gust intensity", minimum=0)(text)
    if value > MAX_GUST_SIGMA_M_S:
        raise argparse.ArgumentTypeError(f"gust intensity must be 0-{MAX_GUST_SIGMA_M_S:g} m/s, got {text!r}")
    return value


def parse_start(text: str) -> tuple[float, float]:
    found = _match(rf"({_NUMBER}),({_NUMBER})", text, "start", "EAST,NORTH in metres, e.g. 0,-20")
    return float(found[1]), float(found[2])


def parse_home(text: str) -> LocalFrame:
    found = _match(rf"({_NUMBER}),({_NUMBER})(?:,({_NUMBER}))?", text, "home", "LAT,LON[,ALT], e.g. 47.2667,8.6667")
    try:
        return LocalFrame(float(found[1]), float(found[2]), float(found[3]) if found[3] else 0.0)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def parse_aivdm_out(text: str) -> tuple[str, int]:
    """'[HOST:]PORT' (HOST 127.0.0.1 unless given; a name is resolved once, here) -> (address, port)."""
    found = _match(r"(?:([\w.\-]+):)?(\d{1,5})", text, "AIVDM output", "[HOST:]PORT, e.g. 127.0.0.1:10110")
    port = int(found[2])
    if not 1 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"AIVDM port must be 1-65535, got {port}")
    host = found[1] or "127.0.0.1"
    try:
        address = socket.getaddrinfo(host, port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
    except (OSError, UnicodeError) as err:
        raise argparse.ArgumentTypeError(f"{host!r} is not a host this machine can find ({err})") from None
    return str(address), port


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="sitl",
        description="The software-in-the-loop sailboat simulator: the 6-DoF boat model with wind and waves,\n"
        "speaking MAVLink 2 over UDP (docs/protocol.md). It binds HOST:PORT and sends its sensor\n"
        "frames to the autopilot once the autopilot has spoken first. Angles at this boundary are\n"
        "degrees. Also: 'sitl polar --help'.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n"
        "  sitl --wind 5@-135                    5 m/s blowing toward -135 deg (from the north-east, compass 045)\n"
        "  sitl --wind 5@45 --waves 0.5@45 --gusts 1.0 --lockstep --seed 7\n"
        "  sitl --wind 4@0 --shift 300@6@-30:60  a shift at t=300 s to 6 m/s toward -30 deg over 60 s",
    )
    world = parser.add_argument_group("world")
    winds = world.add_mutually_exclusive_group()
    winds.add_argument(
        "--wind",
        type=parse_wind,
        default=(5.0, math.radians(-135.0)),
        metavar="SPEED@DIR",
        help="true wind: speed in m/s @ the direction it blows TOWARD, degrees counter-clockwise from "
        "East (the seed paper's convention). 5@-135 comes FROM compass 045 (north-east). "
        "Default 5@-135",
    )
    winds.add_argument(
        "--wind-from",
        dest="wind",
        type=parse_wind_from,
        metavar="SPEED@FROM",
        help="the same wind in the marine form: speed in m/s @ the compass direction it comes FROM, degrees "
        "clockwise from North. 5@045 is --wind 5@-135",
    )
    world.add_argument(
        "--gusts",
        type=_gust_sigma,
        default=0.0,
        metavar="SIGMA_M_S",
        help="gust intensity: standard deviation of the wind speed, m/s (default 0: steady)",
    )
    world.add_argument(
        "--gust-direction",
        type=number("gust direction", minimum=0),
        default=None,
        metavar="SIGMA_DEG",
        help="standard deviation of the wind direction, degrees (default 5 per m/s of --gusts)",
    )
    world.add_argument(
        "--gust-tau",
        type=number("gust time constant", minimum=0, exclusive=True),
        default=10.0,
        metavar="S",
        help="gust time constant, s (default 10)",
    )
    world.add_argument(
        "--shift",
        type=parse_shift,
        action="append",
        default=[],
        metavar="T@SPEED@DIR[:RAMP]",
        help="scheduled wind shift: from T s the mean wind ramps to SPEED m/s toward DIR deg over "
        "RAMP s (default 10); repeat for more",
    )
    world.add_argument(
        "--waves",
        type=parse_waves,
        default=CALM_WATER,
        metavar="AMP@DIR[:LENGTH]",
        help="one wave train: amplitude m @ direction of travel (deg, CCW from East) [: wavelength m, "
        "default 50]; default flat water",
    )
    world.add_argument(
        "--home",
        type=parse_home,
        default=DEFAULT_HOME,
        metavar="LAT,LON[,ALT]",
        help="WGS84 position of the local origin, where the boat starts (default 47.2667,8.6667, Lake Zurich)",
    )
    world.add_argument(
        "--heading",
        type=number("heading"),
        default=90.0,
        metavar="DEG",
        help="initial heading, compass degrees clockwise from North (default 90: East, yaw 0)",
    )
    world.add_argument(
        "--start",
        type=parse_start,
        default=(0.0, 0.0),
        metavar="EAST,NORTH",
        help="where the boat starts, metres East and North of home (default 0,0)",
    )
    world.add_argument("--boat", type=Path, help="boat parameter file (default: the reference boat)")
    world.add_argument(
        "--traffic",
        type=Path,
        metavar="FILE",
        help="other vessels: the [[vessels]] tables of a TOML file (a scenario file works as is), heard as "
        "AIS_VESSEL on the autopilot link (docs/protocol.md, 'Simulated traffic')",
    )
    world.add_argument(
        "--rudder-flow-sign",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the rudder's force follows the sign of the flow over it, so it reverses when the boat goes "
        "astern (a model option, docs/boat-model.md); --no-rudder-flow-sign: the reference's rudder, which "
        "pushes as if the water came from ahead. Default: the boat file's rudder_flow_sign (the reference "
        "boat: off)",
    )

    clock = parser.add_argument_group("clock")
    clock.add_argument(
        "--lockstep",
        action="store_true",
        help="advance one frame only when the autopilot has answered the last one "
        "(deterministic, as fast as both processes allow)",
    )
    clock.add_argument(
        "--speedup",
        type=number("speedup", minimum=0, exclusive=True),
        default=1.0,
        metavar="K",
        help="run K times faster than the wall clock (real-time mode; default 1)",
    )
    clock.add_argument(
        "--duration",
        type=number("duration", minimum=0, exclusive=True),
        metavar="S",
        help="stop after S simulated seconds (default: run until Ctrl-C)",
    )
    clock.add_argument(
        "--hold-at",
        type=number("hold time", minimum=0),
        metavar="S",
        help="lockstep: hold the boat at its start, and stop the clock at S simulated seconds, until the "
        "autopilot is armed (a ground station sets up and arms at that instant: seeded runs repeat exactly)",
    )
    clock.add_argument(
        "--seed",
        type=number("seed", minimum=0, integer=True),
        metavar="N",
        help="seed of the gusts and sensor noise (default: a fresh one each run)",
    )

    sensors = parser.add_argument_group("sensors")
    sensors.add_argument(
        "--rate",
        type=number("frame rate", minimum=0, exclusive=True),
        default=10.0,
        metavar="HZ",
        help="frame rate = AHRS rate = physics step, Hz, a whole number of ms (default 10)",
    )
    sensors.add_argument(
        "--gps-rate",
        type=number("GPS rate", minimum=0, exclusive=True),
        default=5.0,
        metavar="HZ",
        help="GPS rate, Hz (default 5)",
    )
    sensors.add_argument(
        "--wind-rate",
        type=number("wind sensor rate", minimum=0, exclusive=True),
        default=5.0,
        metavar="HZ",
        help="masthead wind sensor rate, Hz (default 5)",
    )
    sensors.add_argument(
        "--noise",
        type=number("noise scale", minimum=0),
        default=1.0,
        metavar="K",
        help="scale of all sensor noise: 0 perfect sensors, 1 the defaults of docs/protocol.md "
        "(GPS 1 m wander and 5 cm/s, AHRS 0.5 deg and 1 deg heading, wind 3 deg and 0.2 m/s)",
    )

    link = parser.add_argument_group("link")
    link.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1; only loopback unless you say otherwise)",
    )
    link.add_argument(
        "--port",
        type=number("port", minimum=0, integer=True),
        default=SIM_PORT,
        help=f"UDP port of the autopilot link (default {SIM_PORT}; 0 picks a free one, printed at start)",
    )
    link.add_argument(
        "--truth-port",
        type=number("truth port", minimum=0, integer=True),
        default=None,
        help="UDP port of the truth stream for evaluation tools (default off; 0 picks a free one)",
    )
    link.add_argument(
        "--autopilot-sysid",
        type=number("system id", minimum=1, integer=True),
        default=1,
        help="MAVLink system id whose commands are obeyed (default 1); others are counted and ignored",
    )
    link.add_argument(
        "--truth-log",
        type=Path,
        metavar="FILE",
        help="write the true state at every frame to FILE (.csv, or .parquet with pyarrow)",
    )
    link.add_argument(
        "--aivdm-out",
        type=parse_aivdm_out,
        metavar="[HOST:]PORT",
        help="also send every AIS report heard as NMEA AIVDM sentences, one UDP datagram a report, to "
        "HOST:PORT (HOST default 127.0.0.1)",
    )
    link.add_argument(
        "--traffic-truth",
        type=Path,
        metavar="FILE",
        help="write the vessels' true state at every frame to FILE (CSV: t_s, mmsi, x_m, y_m, course_rad, "
        "speed_m_s, giving_way)",
    )
    link.add_argument(
        "--status-interval",
        type=number("status interval", minimum=0, exclusive=True),
        default=5.0,
        metavar="S",
        help="wall seconds between status lines on stderr (default 5)",
    )
    return parser


def boat_from_args(args: argparse.Namespace) -> BoatParams:
    """The boat of --boat (default the reference boat), with --rudder-flow-sign / --no-rudder-flow-sign applied."""
    boat = load_boat_params(args.boat) if args.boat else reference_boat_params()
    if args.rudder_flow_sign is not None:
        boat = boat.replace(rudder_flow_sign=1.0 if args.rudder_flow_sign else 0.0)
    return boat


def config_from_args(args: argparse.Namespace) -> SimConfig:
    return sim_config(
        wind=args.wind,
        gusts_m_s=args.gusts,
        gust_direction_deg=args.gust_direction,
        gust_tau_s=args.gust_tau,
        shifts=tuple(args.shift),
        wave=args.waves,
        home=args.home,
        heading_deg=args.heading,
        start_xy_m=args.start,
        lockstep=args.lockstep,
        hold_at_s=args.hold_at,
        duration_s=args.duration,
        seed=args.seed,
        sensors=SensorParams(frame_rate_hz=args.rate, gps_rate_hz=args.gps_rate, wind_rate_hz=args.wind_rate),
        noise=args.noise,
        host=args.host,
        port=args.port,
        truth_port=args.truth_port,
        speedup=args.speedup,
        autopilot_system_id=args.autopilot_sysid,
        truth_log=args.truth_log,
        status_interval_s=args.status_interval,
        traffic=load_traffic_file(args.traffic) if args.traffic is not None else (),
        aivdm_out=args.aivdm_out,
        traffic_truth=args.traffic_truth,
    )


def sim_config(
    *,
    wind: tuple[float, float],
    gusts_m_s: float = 0.0,
    gust_direction_deg: float | None = None,
    gust_tau_s: float = 10.0,
    shifts: tuple[WindShift, ...] = (),
    wave: Wave = CALM_WATER,
    home: LocalFrame = DEFAULT_HOME,
    heading_deg: float = 90.0,
    start_xy_m: tuple[float, float] = (0.0, 0.0),
    lockstep: bool = False,
    hold_at_s: float | None = None,
    duration_s: float | None = None,
    seed: int | None = None,
    sensors: SensorParams = SensorParams(),
    noise: float = 1.0,
    **link: Any,
) -> SimConfig:
    """The world of `sitl`'s options, in their units (wind: m/s and the direction it blows toward, rad;
    the heading in compass degrees, as --heading): the one place both the command line and the in-process
    backend (runner.setup.world_config) build it, so both get the same world to the bit."""
    direction_sigma_deg = gust_direction_deg if gust_direction_deg is not None else 5.0 * gusts_m_s
    speed, toward = wind
    return SimConfig(
        lockstep=lockstep,
        duration_s=duration_s,
        seed=seed,
        home=home,
        heading_ned_rad=math.radians(heading_deg),
        start_xy_m=start_xy_m,
        hold_at_s=hold_at_s,
        wind=WindParams(
            speed_m_s=speed,
            toward_rad=toward,
            gust_sigma_m_s=gusts_m_s,
            gust_direction_sigma_rad=math.radians(direction_sigma_deg),
            gust_tau_s=gust_tau_s,
            shifts=tuple(sorted(shifts, key=lambda shift: shift.at_s)),
        ),
        wave=wave,
        sensors=sensors.scaled(noise),
        **link,
    )


_VALUE_OPTIONS = ("--wind", "--wind-from", "--waves", "--shift", "--start")


def _joined_negative_values(argv: Sequence[str]) -> list[str]:
    """`--waves -1@0` -> `--waves=-1@0`: argparse takes a value that starts with '-' for an option (and says
    'expected one argument'); joined, the value reaches its parser, which says what is wrong with it."""
    joined: list[str] = []
    items = list(argv)
    index = 0
    while index < len(items):
        item = items[index]
        following = items[index + 1] if index + 1 < len(items) else None
        if item in _VALUE_OPTIONS and following is not None and re.match(r"-[\d.]", following):
            joined.append(f"{item}={following}")
            index += 2
            continue
        joined.append(item)
        index += 1
    return joined


def run_simulator(argv: Sequence[str]) -> int:
    args = build_parser().parse_args(_joined_negative_values(argv))
    logging.basicConfig(stream=sys.stderr, level=logging.INFO, format="sitl: %(levelname)s: %(message)s")
    for what, path in (("truth log", args.truth_log), ("traffic truth", args.traffic_truth)):
        if path is not None and not path.parent.is_dir():
            print(f"sitl: cannot write the {what} {path}: its folder does not exist", file=sys.stderr)
            return 2
    try:
        config = config_from_args(args)
        simulator = Simulator(config, model=BoatModel(boat_from_args(args)))
    except (ParamsError, ValueError) as err:
        print(f"sitl: {err}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"sitl: cannot bind udp {args.host}:{args.port}: {err.strerror or err}", file=sys.stderr)
        return 1

    stop_on_signals(simulator.stop)
    host, port = simulator.address
    mode = "lockstep" if config.lockstep else f"real time x{config.speedup:g}"
    print(f"sitl: listening on udp:{host}:{port} ({mode}, {config.sensors.frame_rate_hz:g} Hz frames)", flush=True)
    if simulator.truth_address is not None:
        print(f"sitl: truth on udp:{simulator.truth_address[0]}:{simulator.truth_address[1]}", flush=True)
    if config.traffic:
        print(f"sitl: traffic: {len(config.traffic)} vessels from {args.traffic}", flush=True)
    if config.aivdm_out is not None:
        print(f"sitl: AIVDM to udp:{config.aivdm_out[0]}:{config.aivdm_out[1]}", flush=True)
    speed, toward = args.wind
    print(
        f"sitl: wind {wind_both_text(speed, math.degrees(toward))}"
        + (f", gusts {args.gusts:g} m/s" if args.gusts else ""),
        flush=True,
    )
    try:
        simulator.run()
    finally:
        simulator.close()
    if simulator.failure is not None:
        print(f"sitl: stopped: {simulator.failure}", file=sys.stderr)
        return 3
    return 0
