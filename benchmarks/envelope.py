"""The helm envelope on the scenarios: the polar planner with NAV_ENVELOPE 0 (the whole polar), 1 (the speed
made good) and 2 (and only the courses held within NAV_HOLD_RMS), seeds 1-5, in process (lockstep).

    python benchmarks/envelope.py [--seeds 5] [--jobs 2] [SCENARIO ...]

Prints per scenario and mode: reached, the median time to target (min-max), the least clearance. Judged
by the truth (runner.metrics.summarise), as docs/results.md is. The prior it uses is printed by
`python -m runner.envelope_tool`.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import platform
import statistics
import sys
import time

from runner.scenario import load_scenario

DEFAULT_SCENARIOS = (
    "scenarios/paper/channel.toml",
    "scenarios/channel_steep_sea.toml",
    "scenarios/gusty_obstacle.toml",
    "scenarios/dead_run.toml",
    "scenarios/long_beat.toml",
)
MODES = (0, 1, 2)


def _run(job: tuple[str, int, int]) -> tuple[str, int, int, bool, float | None, float | None]:
    from runner.in_process import run_in_process
    from runner.metrics import summarise

    path, mode, seed = job
    scenario = load_scenario(path).with_changes(planner="polar", seed=seed)
    scenario = dataclasses.replace(scenario, params=(*scenario.params, ("NAV_ENVELOPE", float(mode))))
    result = summarise(scenario, run_in_process(scenario))
    return path, mode, seed, bool(result["reached"]), result["time_to_target_s"], result["min_clearance_m"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenarios", nargs="*", default=list(DEFAULT_SCENARIOS))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args(argv)
    jobs = [(path, mode, seed) for path in args.scenarios for mode in MODES for seed in range(1, args.seeds + 1)]
    start = time.perf_counter()
    with concurrent.futures.ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        results = list(pool.map(_run, jobs))
    print(f"# helm envelope on the scenarios, polar planner, seeds 1-{args.seeds}, {platform.machine()}")
    print("| scenario | NAV_ENVELOPE | reached | time to target, s: median (min-max) | least clearance, m |")
    print("|---|---|---|---|---|")
    for path in args.scenarios:
        for mode in MODES:
            runs = [r for r in results if r[0] == path and r[1] == mode]
            times = [r[4] for r in runs if r[3] and r[4] is not None]
            cell = f"{statistics.median(times):.1f} ({min(times):.1f}-{max(times):.1f})" if times else "-"
            clearances = [r[5] for r in runs if r[5] is not None]
            least = f"{min(clearances):.2f}" if clearances else "- (no obstacle)"
            print(f"| {load_scenario(path).name} | {mode} | {len(times)}/{len(runs)} | {cell} | {least} |")
    print(f"\n{len(jobs)} runs, {time.perf_counter() - start:.0f} s of wall time", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
