"""The demo scenario, end to end: `sitl` in lockstep, `autopilot --udp`, and this
ground station uploading a three-waypoint mission whose first leg is dead
upwind (the seed paper's "sailing against the wind" target), arming in AUTO
and waiting until the last waypoint is reached.

    python -m groundstation.demo [--wind 5@-135] [--seed 1] [--timeout 300]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

from groundstation.client import GroundStation, GroundStationError
from groundstation.truth import TruthRecording
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink
from sailcommon.recording import Recorder

M = mavlink
HOME = LocalFrame(47.2667, 8.6667, 0.0)
WAYPOINTS_M = ((40.0, 40.0), (80.0, 10.0), (20.0, -10.0))  # east, north from home


def _waypoint(seq: int, east: float, north: float) -> MissionItem:
    lat, lon, _ = HOME.to_geodetic(east, north, 0.0)
    return MissionItem(
        seq=seq,
        frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command=M.MAV_CMD_NAV_WAYPOINT,
        x=int(round(lat * 1e7)),
        y=int(round(lon * 1e7)),
    )


def _start(command: list[str], *patterns: str) -> tuple[subprocess.Popen, list[int]]:
    """Start a process; -> (it, the int each pattern finds in its first lines, in order)."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    assert process.stdout is not None
    values: list[int] = []
    for pattern in patterns:
        line = process.stdout.readline()
        found = re.search(pattern, line)
        if not found:
            process.kill()
            raise SystemExit(f"demo: {command[2]} did not start: {line.strip()!r}")
        values.append(int(found[1]))
    return process, values


def _record_truth(
    gcs: GroundStation, sink: str, *, run_id: str, truth_port: int, properties: dict[str, str]
) -> TruthRecording:
    """The simulator's truth in a recording with the vehicle's id: save:FILE.rrd -> FILE.truth.rrd."""

    home = gcs.home_position(timeout_s=30)
    # The vehicle's map is around its origin (its first GPS fix): HOME_POSITION x, y is home there (NED).
    origin_lat, origin_lon, _ = LocalFrame(home.latitude * 1e-7, home.longitude * 1e-7).to_geodetic(-home.y, -home.x)
    offset_x, offset_y, _ = LocalFrame(origin_lat, origin_lon).to_local(HOME.home_lat_deg, HOME.home_lon_deg)
    if sink.startswith("save:"):
        path = Path(sink.removeprefix("save:"))
        sink = f"save:{path.with_name(path.stem + '.truth.rrd')}"
    recorder = Recorder(
        sink,
        application_id="sailsitl",
        recording_id=run_id,
        properties=properties,
        boat_path="world/map/truth",
        wind_path="world/map/truth/wind",
    )
    return TruthRecording(recorder, truth_address=("127.0.0.1", truth_port), offset_xy_m=(offset_x, offset_y))


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=10)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m groundstation.demo", description=__doc__.split("\n\n")[0])
    parser.add_argument("--wind", default="5@-135", help="sitl --wind SPEED@DIR (default 5@-135: from the north-east)")
    parser.add_argument("--seed", default="1", help="sitl --seed (default 1)")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall seconds to wait (default 300)")
    parser.add_argument(
        "--rerun", metavar="SINK", help="the vehicle records the run: save:FILE.rrd, spawn or connect:URL"
    )
    args = parser.parse_args(argv)

    gcs = GroundStation.listen()
    state = Path(tempfile.mkdtemp(prefix="sailsitl-demo-")) / "state.json"
    sitl, ports = _start(
        [
            sys.executable,
            "-m",
            "sitl",
            "--port",
            "0",
            "--lockstep",
            "--wind",
            args.wind,
            "--seed",
            args.seed,
            "--home",
            f"{HOME.home_lat_deg},{HOME.home_lon_deg}",
            "--status-interval",
            "3600",
            *(["--truth-port", "0"] if args.rerun else []),
        ],
        r"udp:127\.0\.0\.1:(\d+)",
        *([r"truth on udp:127\.0\.0\.1:(\d+)"] if args.rerun else []),
    )
    sim_port = ports[0]
    run_id = str(uuid.uuid4())
    autopilot = None
    truth = None
    try:
        autopilot, _ = _start(
            [
                sys.executable,
                "-m",
                "autopilot",
                "--udp",
                f"127.0.0.1:{sim_port}",
                "--lockstep",
                "--gcs",
                f"127.0.0.1:{gcs.address[1]}",
                *(["--rerun", args.rerun, "--rerun-id", run_id] if args.rerun else []),
                "--state-file",
                str(state),
            ],
            r"gcs link on udp:127\.0\.0\.1:(\d+)",
        )
        gcs.connect(timeout_s=30)
        if args.rerun:
            truth = _record_truth(
                gcs,
                args.rerun,
                run_id=run_id,
                truth_port=ports[1],
                properties={"scenario": "demo: the upwind mission", "wind": args.wind, "seed": args.seed},
            )
        mission = [_waypoint(0, 0.0, 0.0)] + [_waypoint(i + 1, e, n) for i, (e, n) in enumerate(WAYPOINTS_M)]
        print(
            f"demo: wind {args.wind} (m/s @ deg toward, CCW from East); waypoints (east, north) m: "
            f"{', '.join(f'({e:g}, {n:g})' for e, n in WAYPOINTS_M)}; the first is dead upwind"
        )
        result = gcs.upload_mission(mission)
        print(f"demo: mission upload: {'accepted' if result == M.MAV_MISSION_ACCEPTED else result}")
        if gcs.set_mode("AUTO") != M.MAV_RESULT_ACCEPTED:
            raise SystemExit("demo: AUTO refused: " + " | ".join(gcs.statustexts[-3:]))
        deadline = time.monotonic() + 30
        while gcs.arm() != M.MAV_RESULT_ACCEPTED:  # pre-arm waits for GPS and the wind sensor
            if time.monotonic() > deadline:
                raise SystemExit("demo: could not arm: " + " | ".join(gcs.statustexts[-3:]))
            time.sleep(0.5)
        start = time.monotonic()
        sim_start = getattr(gcs.last.get("GLOBAL_POSITION_INT"), "time_boot_ms", 0) * 1e-3
        for seq in range(1, len(WAYPOINTS_M) + 1):
            gcs.wait_until_reached(seq, timeout_s=max(1.0, args.timeout - (time.monotonic() - start)))
            position = gcs.last.get("GLOBAL_POSITION_INT")
            sim_s = getattr(position, "time_boot_ms", 0) * 1e-3 - sim_start
            print(
                f"demo: reached waypoint {seq} after {sim_s:6.1f} s simulated, {time.monotonic() - start:5.1f} s wall"
            )
        tacks = sum(1 for text in gcs.statustexts if text == "Tack")
        print(f"demo: mission complete in {time.monotonic() - start:.1f} s wall, {tacks} tacks")
        return 0
    except GroundStationError as err:
        print(f"demo: {err}; last messages: {' | '.join(gcs.statustexts[-5:])}", file=sys.stderr)
        return 1
    finally:
        if truth is not None:
            truth.close()
            print(f"demo: truth recorded beside the vehicle's belief ({truth.frames} frames)")
        if autopilot is not None:
            _stop(autopilot)
        _stop(sitl)
        gcs.close()


if __name__ == "__main__":
    sys.exit(main())
