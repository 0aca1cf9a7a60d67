"""The planner's time bounds inside the vehicle, not only in the planner's own benchmark (issue 23).

    python benchmarks/planner_in_vehicle.py [--seeds 1-5] [--planner polar] [FILE ...]

Every scenario of docs/results.md (or the files given), each seed, in process (planning in the frame, as
lockstep plans), one planner cache warmed on the first run so that building a planner is not counted.
For each plan the vehicle took, the solve time it reports (PlanReport.solve_ms: wall clock around the
planner's call): per scenario the number of plans, the median and p95 of the re-plans, the worst re-plan
and the worst first plan of a leg, and how many exceed the bounds (re-plan 30 ms, first plan 100 ms).
Run it on a quiet machine: the figures are wall-clock.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPLAN_BOUND_MS = 30.0
FIRST_PLAN_BOUND_MS = 100.0


def seeds_of(text: str) -> list[int]:
    first, _, last = text.partition("-")
    try:
        seeds = list(range(int(first), int(last or first) + 1))
    except ValueError:
        seeds = []
    if not seeds:
        raise ValueError(f"--seeds {text!r} is not a seed or a range of seeds (e.g. 3 or 1-5)")
    return seeds


def main(argv: list[str] | None = None) -> int:
    from runner.in_process import PlannerCache, run_in_process
    from runner.results import scenario_files
    from runner.scenario import PLANNERS, ScenarioError, load_scenario

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", type=Path)
    parser.add_argument("--seeds", default="1-5", help="a seed or a range, e.g. 1-5")
    parser.add_argument("--planner", default="polar", choices=[p for p in PLANNERS if p != "baseline"])
    args = parser.parse_args(argv)
    try:
        seeds = seeds_of(args.seeds)
        scenarios = [load_scenario(path) for path in (args.files or scenario_files(ROOT / "scenarios"))]
    except (ValueError, ScenarioError) as err:
        print(f"planner_in_vehicle: {err}", file=sys.stderr)
        return 2
    cache = PlannerCache()
    run_in_process(scenarios[0].with_changes(planner=args.planner, seed=seeds[0]), planners=cache)  # warm-up
    print(
        f"machine: {platform.machine()}, Python {platform.python_version()}; planner {args.planner}, seeds {args.seeds}"
    )
    print(f"{'scenario':28s} {'plans':>5s} {'median':>7s} {'p95':>7s} {'worst re':>9s} {'worst 1st':>9s}  over")
    worst_replan = worst_first = 0.0
    over_total = plans_total = 0
    for scenario in scenarios:
        replans: list[float] = []
        firsts: list[float] = []
        for seed in seeds:
            record = run_in_process(scenario.with_changes(planner=args.planner, seed=seed), planners=cache)
            for report in record.plan_reports:
                (firsts if report.first_of_leg else replans).append(report.solve_ms)
        over = sum(ms > REPLAN_BOUND_MS for ms in replans) + sum(ms > FIRST_PLAN_BOUND_MS for ms in firsts)
        worst_replan, worst_first = max(worst_replan, *replans, 0.0), max(worst_first, *firsts, 0.0)
        over_total, plans_total = over_total + over, plans_total + len(replans) + len(firsts)
        p95 = statistics.quantiles(replans, n=20)[-1] if len(replans) > 1 else (replans or [0.0])[0]
        print(
            f"{scenario.name[:28]:28s} {len(replans) + len(firsts):5d} "
            f"{statistics.median(replans or [0.0]):7.1f} {p95:7.1f} {max(replans, default=0.0):9.1f} "
            f"{max(firsts, default=0.0):9.1f}  {over}"
        )
    print(
        f"all: {plans_total} plans; worst re-plan {worst_replan:.1f} ms (bound {REPLAN_BOUND_MS:g}), worst first "
        f"plan {worst_first:.1f} ms (bound {FIRST_PLAN_BOUND_MS:g}); {over_total} over a bound"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
