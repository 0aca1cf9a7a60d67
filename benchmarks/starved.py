"""A starved CPU: the vehicle in real time beside busy processes; the heading loop's period, late and skipped
frames, plans dropped.

    python benchmarks/starved.py [--seconds 120] [--hogs 2]

Runs `sitl` and `autopilot` in real time (nothing kept), uploads a long beat-and-reach course, arms in AUTO
and sails it for --seconds, first on a quiet machine, then beside --hogs busy processes (a Python busy loop
each: on a 2-core machine, two of them take what the scheduler gives). The autopilot prints its loop's
figures when it stops (autopilot.loop_watch): the wall-clock period between the frames its heading loop
handled (p50, p99, max), the late and skipped frames; the ground station counts what the vehicle said
("Loop behind ...", plans dropped past their deadline). Goal (issue 25): period p99 <= 120 ms beside two hogs.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time

from groundstation.client import GroundStation
from groundstation.formats.local_toml import parse_local_toml
from runner.children import start_child

COURSE = "\n".join(
    ["[home]", "lat_deg = 47.2667", "lon_deg = 8.6667"]
    + [f"[[waypoints]]\nx_m = {x}\ny_m = {y}" for x, y in ((60, 60), (120, 0), (60, -60), (0, 0)) * 6]
)
_SUMMARY = re.compile(r"loop: (\d+) frames, period p50 (\d+) ms, p99 (\d+) ms, max (\d+) ms; (\d+) late, (\d+) skipped")


def sail(seconds: float, hogs: int) -> dict[str, float]:
    busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(hogs)]
    gcs = GroundStation.listen()
    sitl = autopilot = None
    try:
        sitl, sitl_ports = start_child(
            "sitl",
            [sys.executable, "-m", "sitl", "--port", "0", "--wind", "5@-135", "--seed", "4"],
            {"port": r"listening on udp:127\.0\.0\.1:(\d+)"},
        )
        autopilot, _ = start_child(
            "autopilot",
            [
                sys.executable, "-m", "autopilot", "--udp", f"127.0.0.1:{sitl_ports['port']}",
                "--gcs", f"127.0.0.1:{gcs.address[1]}", "--state-file", "",
            ],
            {"gcs": r"gcs link on udp:127\.0\.0\.1:(\d+)"},
        )  # fmt: skip
        gcs.connect(timeout_s=30)
        plan = parse_local_toml(COURSE, source="starved.toml")
        gcs.upload_mission(plan.mission)
        gcs.set_mode("AUTO")
        deadline = time.monotonic() + 30
        while gcs.arm() != 0:  # the pre-arm checks wait for a fix and the wind sensor
            if time.monotonic() > deadline:
                raise SystemExit("starved: the vehicle never armed")
            time.sleep(0.5)
        since = len(gcs.statustexts)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            gcs.poll(0.1)
        said = gcs.texts_since(since)
        autopilot.stop()
        found = _SUMMARY.search(autopilot.stderr_tail(20))
        if found is None:
            raise SystemExit(f"starved: no loop summary from the autopilot:\n{autopilot.stderr_tail(20)}")
        frames, p50, p99, worst, late, skipped = map(int, found.groups())
        return {
            "frames": frames,
            "p50_ms": p50,
            "p99_ms": p99,
            "max_ms": worst,
            "late": late,
            "skipped": skipped,
            "behind_reports": sum(text.startswith("Loop behind") for text in said),
            "plans_dropped": sum("dropped, the last plan flies on" in text for text in said),
        }
    finally:
        for child in (autopilot, sitl):
            if child is not None:
                child.stop()
        gcs.close()
        for process in busy:
            process.kill()
            process.wait(timeout=10)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--hogs", type=int, default=2)
    args = parser.parse_args()
    rows = [("quiet", sail(args.seconds, 0)), (f"beside {args.hogs} busy processes", sail(args.seconds, args.hogs))]
    keys = list(rows[0][1])
    print(f"# the heading loop in real time, {args.seconds:g} s of sailing each")
    print("| machine | " + " | ".join(keys) + " |")
    print("|---|" + "---|" * len(keys))
    for name, row in rows:
        print(f"| {name} | " + " | ".join(f"{row[key]:g}" for key in keys) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
