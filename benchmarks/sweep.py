"""Sweep throughput: runs per minute of each backend, and the scaling from one worker to all cores
(issue 16's goal: >= 0.9 x linear while runs are CPU-bound).

    python benchmarks/sweep.py [--runs 12] [--repeat 3] [--workers N] [--scenario paper/with_wind.toml] [--no-ray]

The runs: one scenario (default the paper's experiment A, 100 m with the wind) with the polar planner,
seeds 1..runs, each sweep into a fresh folder (nothing resumed). Wall time from the call to the last row,
start-up included (the pool's, or Ray's: a private `--address local` instance, started and stopped by
the sweep). The machine's own ceiling is measured beside it: the same pure-Python loop in 1 and in N
processes at once, since a CPU-bound run on all cores can scale no better than that.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from runner.sweep import parse_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def measure(scenario: str, runs: int, workers: int, *, in_process: bool, address: str | None = None) -> float:
    """Runs per minute."""
    seeds = ", ".join(str(seed) for seed in range(1, runs + 1))
    text = f'[base]\nscenario = "{scenario}"\n[axes]\nseed = [{seeds}]\nplanner = ["polar"]\n'
    sweep = parse_sweep(text, source="benchmark", directory=SCENARIOS)
    with tempfile.TemporaryDirectory(prefix="sweep-benchmark-") as out:
        started = time.perf_counter()
        rows = run_sweep(
            sweep, Path(out), workers=workers, in_process=in_process, address=address, report=lambda _: None
        )
        elapsed = time.perf_counter() - started
    crashed = [row["reason"] for row in rows if row["status"] != "ok"]
    if crashed:
        raise SystemExit(f"a run crashed: {crashed[0]}")
    return 60.0 * len(rows) / elapsed


def _spin(_: int) -> float:
    started = time.perf_counter()
    total = 0
    for i in range(6_000_000):
        total += i * i % 7
    return time.perf_counter() - started


def machine_ceiling(workers: int) -> float:
    """The time of one spin alone over that of N spins at once, on N processes: the fraction of linear
    scaling that any CPU-bound pool can get on this machine."""
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers) as pool:
        list(pool.map(_spin, range(workers)))  # warm: the workers exist
        alone = min(pool.submit(_spin, 0).result() for _ in range(2))
        together = [max(pool.map(_spin, range(workers))) for _ in range(2)]
    return alone / min(together)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=12, help="runs per measurement")
    parser.add_argument("--repeat", type=int, default=3, help="measurements of each, interleaved")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="the pool's size (default: all cores)")
    parser.add_argument("--scenario", default="paper/with_wind.toml", help="under scenarios/")
    parser.add_argument("--no-ray", action="store_true", help="skip the Ray backend")
    args = parser.parse_args()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {sys.version.split()[0]}; "
        f"{args.runs} runs of {args.scenario} each, {args.repeat} times, interleaved"
    )
    backends = [("in-process", True, None), ("processes", False, None)]
    if not args.no_ray:
        backends.append(("ray local, in-process", True, "local"))
    measured: dict[str, tuple[list[float], list[float]]] = {name: ([], []) for name, _, _ in backends}
    ceilings = []
    for _ in range(args.repeat):  # interleaved: a slow spell of the machine falls on every backend alike
        ceilings.append(machine_ceiling(args.workers))
        for name, in_process, address in backends:
            one, many = measured[name]
            one.append(measure(args.scenario, args.runs, 1, in_process=in_process, address=address))
            many.append(measure(args.scenario, args.runs, args.workers, in_process=in_process, address=address))
    print(f"{'backend':<22} {'1 worker':>9} {f'{args.workers} workers':>10} {'of linear, median (range)':>27}")
    for name, (one, many) in measured.items():
        ratios = [m / o / args.workers for o, m in zip(one, many, strict=True)]
        print(
            f"{name:<22} {statistics.median(one):>9.1f} {statistics.median(many):>10.1f} "
            f"{statistics.median(ratios):>10.2f} ({min(ratios):.2f}-{max(ratios):.2f})"
        )
    print(
        f"runs/min, medians. The machine's own ceiling, {args.workers} processes spinning at once: "
        f"{statistics.median(ceilings):.2f} of linear ({min(ceilings):.2f}-{max(ceilings):.2f})"
    )


if __name__ == "__main__":
    main()
