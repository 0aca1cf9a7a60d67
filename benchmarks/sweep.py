"""Sweep throughput: runs per minute of the local pool, in-process and through the processes, and the
scaling from one worker to all cores (issue 16's goal: >= 0.9 x linear while runs are CPU-bound).

    python benchmarks/sweep.py [--runs 8] [--workers N]

The runs: the paper's experiment A (100 m with the wind) with the polar planner, seeds 1..runs, each
sweep into a fresh folder (nothing resumed). Wall time from the first submission to the last row.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

from runner.sweep import parse_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def measure(runs: int, workers: int, in_process: bool) -> float:
    """Runs per minute."""
    seeds = ", ".join(str(seed) for seed in range(1, runs + 1))
    text = f'[base]\nscenario = "paper/with_wind.toml"\n[axes]\nseed = [{seeds}]\nplanner = ["polar"]\n'
    sweep = parse_sweep(text, source="benchmark", directory=SCENARIOS)
    with tempfile.TemporaryDirectory(prefix="sweep-benchmark-") as out:
        started = time.perf_counter()
        rows = run_sweep(sweep, Path(out), workers=workers, in_process=in_process, report=lambda _: None)
        elapsed = time.perf_counter() - started
    crashed = [row["reason"] for row in rows if row["status"] != "ok"]
    if crashed:
        raise SystemExit(f"a run crashed: {crashed[0]}")
    return 60.0 * len(rows) / elapsed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=8, help="runs per measurement")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="the pool's size (default: all cores)")
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}; {args.runs} runs each"
    )
    one = measure(args.runs, 1, in_process=True)
    many = measure(args.runs, args.workers, in_process=True)
    processes = measure(args.runs, args.workers, in_process=False)
    processes_one = measure(args.runs, 1, in_process=False)
    print(f"{'backend':<14} {'workers':>7} {'runs/min':>9}")
    print(f"{'in-process':<14} {1:>7} {one:>9.1f}")
    print(f"{'in-process':<14} {args.workers:>7} {many:>9.1f}")
    print(f"{'processes':<14} {1:>7} {processes_one:>9.1f}")
    print(f"{'processes':<14} {args.workers:>7} {processes:>9.1f}")
    print(
        f"scaling, 1 -> {args.workers} workers: in-process x{many / one:.2f} ({many / one / args.workers:.2f} of linear), "
        f"processes x{processes / processes_one:.2f} ({processes / processes_one / args.workers:.2f} of linear)"
    )


if __name__ == "__main__":
    main()
