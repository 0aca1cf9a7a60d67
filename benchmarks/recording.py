"""What a Rerun recording costs the vehicle: a lockstep run of `sitl` and `autopilot` for a fixed
simulated time, with and without `autopilot --rerun save:FILE`, and the recording's size per
simulated minute.

    python benchmarks/recording.py [--sim-s 300] [--repeats 3]

The boat drifts disarmed (no mission, no planner): every frame is estimated, answered and recorded
(hull, winds, plots), so the frame loop and the recording are what is timed; a planner's solves
would only dilute the difference.
"""

from __future__ import annotations

import argparse
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_STATE = '{"version": 1, "mission": [], "fence": [], "parameters": {"NAV_PLANNER": 0}}'


def _run(sim_s: float, rerun: Path | None) -> float:
    """Wall seconds for sim_s simulated seconds (sitl exits at --duration; the autopilot answers each frame)."""
    workdir = Path(tempfile.mkdtemp(prefix="sailsitl-bench-"))
    state = workdir / "state.json"
    state.write_text(_STATE)
    sitl = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl",
            "--port",
            "0",
            "--lockstep",
            "--wind",
            "5@-135",
            "--seed",
            "1",
            "--duration",
            str(sim_s),
            "--status-interval",
            "3600",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert sitl.stdout is not None
    port = int(re.search(r"udp:127\.0\.0\.1:(\d+)", sitl.stdout.readline())[1])  # type: ignore[index]
    command = [
        sys.executable,
        "-m",
        "autopilot",
        "--udp",
        f"127.0.0.1:{port}",
        "--lockstep",
        "--gcs",
        "127.0.0.1:9",
        "--state-file",
        str(state),
    ]
    if rerun is not None:
        command += ["--rerun", f"save:{rerun}"]
    autopilot = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        assert autopilot.stdout is not None
        autopilot.stdout.readline()  # started
        start = time.perf_counter()
        sitl.wait(timeout=600)
        return time.perf_counter() - start
    finally:
        for process in (autopilot, sitl):
            if process.poll() is None:
                process.terminate()
                process.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-s", type=float, default=300.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    plain, recorded, sizes = [], [], []
    for repeat in range(args.repeats):
        plain.append(_run(args.sim_s, None))
        path = Path(tempfile.mkdtemp(prefix="sailsitl-rrd-")) / f"run{repeat}.rrd"
        recorded.append(_run(args.sim_s, path))
        sizes.append(path.stat().st_size)
    print(
        f"machine: {platform.machine()}, Python {platform.python_version()}; {args.sim_s:g} s simulated in "
        f"lockstep, {args.repeats} runs each"
    )
    print(
        f"without recording: median {statistics.median(plain):.2f} s wall  (runs {', '.join(f'{v:.2f}' for v in plain)})"
    )
    print(
        f"with --rerun save: median {statistics.median(recorded):.2f} s wall  "
        f"(runs {', '.join(f'{v:.2f}' for v in recorded)})"
    )
    overhead = statistics.median(recorded) / statistics.median(plain) - 1.0
    print(
        f"overhead: {100 * overhead:+.1f} %; recording size {statistics.median(sizes) / 1e6 / (args.sim_s / 60):.2f} "
        "MB per simulated minute"
    )


if __name__ == "__main__":
    main()
