"""The whole loop's speed (issue 23): in process, through the processes, and the whole command.

    python benchmarks/loop.py [--against REV] [--repeat 3]

Measures, on this machine:

- in process, the loop alone (from the release to the end, start-up excluded: the time between the first
  progress callback and the run's return) over the paper's five, polar and baseline: simulated seconds
  per wall second (x real time);
- the whole command `groundstation scenario run scenarios/paper/with_wind.toml --in-process` from the
  shell (median of --repeat);
- through the processes (lockstep UDP), paper A: the loop (x real time) and the whole command.

With --against REV the same measurements run first on a `git worktree` of REV (the code as it was,
measured by this file), then on the working tree, and the ratios are printed. Both on the same machine
in the same run, so the figures compare; a loaded machine shows as noise in both.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ("with_wind", "crosswind", "against_wind", "single_obstacle", "channel")


def measure(root: Path, repeat: int) -> dict[str, float]:
    """The figures for the code under `root` (this process imports it: run with PYTHONPATH=root)."""
    from runner.in_process import PlannerCache, run_in_process
    from runner.processes import run_processes
    from runner.scenario import load_scenario

    figures: dict[str, float] = {}
    cache = PlannerCache()
    for planner in ("polar", "baseline"):
        sim_s = loop_s = 0.0
        for name in PAPER:
            scenario = load_scenario(root / f"scenarios/paper/{name}.toml").with_changes(planner=planner)
            first: list[float] = []

            def progress(_sim_s: float, _x: float, _y: float, first=first) -> None:
                if not first:
                    first.append(time.perf_counter())

            record = run_in_process(scenario, planners=cache, progress=progress)
            ended = time.perf_counter()
            sim_s += float(record.end_s or 0.0) - record.release_s
            loop_s += ended - first[0]
        figures[f"in-process loop, {planner}, x real"] = sim_s / loop_s
    command = [sys.executable, "-m", "groundstation", "scenario", "run", "scenarios/paper/with_wind.toml"]
    walls = []
    for _ in range(repeat):
        started = time.perf_counter()
        subprocess.run([*command, "--in-process", "--quiet"], cwd=root, capture_output=True, check=False)
        walls.append(time.perf_counter() - started)
    figures["in-process, whole command, s"] = statistics.median(walls)
    scenario = load_scenario(root / "scenarios/paper/with_wind.toml")
    first_frame: list[float] = []

    def tick(_sim_s: float, _x: float, _y: float) -> None:
        if not first_frame:
            first_frame.append(time.perf_counter())

    record = run_processes(scenario, progress=tick)
    figures["processes loop, paper A, x real"] = (float(record.end_s or 0.0) - record.release_s) / (
        time.perf_counter() - first_frame[0]
    )
    walls = []
    for _ in range(repeat):
        started = time.perf_counter()
        subprocess.run([*command, "--quiet"], cwd=root, capture_output=True, check=False)
        walls.append(time.perf_counter() - started)
    figures["processes, whole command, s"] = statistics.median(walls)
    return figures


def _measured_elsewhere(root: Path, repeat: int) -> dict[str, float]:
    env = {**os.environ, "PYTHONPATH": str(root)}
    out = subprocess.run(
        [sys.executable, __file__, "--measure", str(root), "--repeat", str(repeat)],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--against", metavar="REV", help="measure REV too (a git worktree) and print the ratios")
    parser.add_argument("--repeat", type=int, default=3, help="whole-command runs to take the median of")
    parser.add_argument("--measure", type=Path, help=argparse.SUPPRESS)  # internal: print one tree's figures
    args = parser.parse_args(argv)
    if args.measure is not None:
        print(json.dumps(measure(args.measure, args.repeat)))
        return 0
    before = None
    if args.against:
        with tempfile.TemporaryDirectory(prefix="sailsitl-bench-") as work:
            tree = Path(work) / "tree"
            added = subprocess.run(
                ["git", "worktree", "add", "--detach", str(tree), args.against],
                cwd=ROOT,
                capture_output=True,
                text=True,
                check=False,
            )
            if added.returncode != 0:
                print(f"loop.py: cannot check out {args.against!r}: {added.stderr.strip()}", file=sys.stderr)
                return 2
            try:
                before = _measured_elsewhere(tree, args.repeat)
            finally:
                subprocess.run(
                    ["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT, check=False, capture_output=True
                )
    after = _measured_elsewhere(ROOT, args.repeat)
    print(f"# the whole loop, {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    if before is None:
        print("| measure | now |\n|---|---|")
        for key, value in after.items():
            print(f"| {key} | {value:.2f} |")
        return 0
    print(f"| measure | {args.against} | now | ratio |\n|---|---|---|---|")
    for key, value in after.items():
        old = before.get(key, float("nan"))
        ratio = value / old if key.endswith("x real") else old / value
        print(f"| {key} | {old:.2f} | {value:.2f} | {ratio:.2f}x |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
