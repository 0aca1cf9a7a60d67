"""Seamanship, measured (issue 14): tacks announced against tacks sailed, and time on beats.

    python benchmarks/seamanship.py scenarios [--seeds 2] [--planners polar baseline paper]
    python benchmarks/seamanship.py beats [--seeds 5] [--distances 100 250 400] [--gusts 0 1]

`scenarios`: every scenario file (the paper's five and the others), each planner, seeds from the file's own
upward. Prints per planner the tacks the vehicle announced ("Tack" STATUSTEXT) and the tacks the boat
really sailed (from the truth), the runs where they differ, what was reached, and the runs that came inside
an obstacle or a fence zone (minimum clearance < 0, from the truth).

`beats`: dead-upwind courses (5 m/s from the north, the target straight upwind at each distance, from a
start on a beam reach), steady and gusty; prints per course and planner the median time to the target
over the seeds, its spread, and the polar planner's time against the baseline's seed by seed (goal 3:
median <= 1, none > 1.1).

Runs in process (the vehicle core against the world, the same results as the processes) on all cores.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import sys
from pathlib import Path

from runner.in_process import PlannerCache, run_in_process
from runner.metrics import summarise
from runner.scenario import PLANNERS, Scenario, load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parents[1]
_CACHE: PlannerCache | None = None

BEAT = """
name = "beat {distance:.0f} m{gusty}"
[environment]
wind = "5@-90"
gusts = {gusts!r}
seed = 1
[start]
x_m = 0.0
y_m = 0.0
yaw_deg = 0.0
[[waypoints]]
x_m = 0.0
y_m = {distance!r}
acceptance_radius_m = 5.0
[run]
max_sim_time_s = {limit:.0f}
"""


def beat(distance_m: float, gusts_m_s: float) -> Scenario:
    text = BEAT.format(
        distance=distance_m,
        gusty=f", gusts {gusts_m_s:g} m/s" if gusts_m_s else "",
        gusts=gusts_m_s,
        limit=300.0 + 6.0 * distance_m,  # the reference boat makes good about 0.5 m/s to windward
    )
    return parse_scenario(text, source=f"<beat {distance_m:g} m>")


def run(scenario: Scenario) -> dict:
    global _CACHE
    _CACHE = _CACHE or PlannerCache()
    result = summarise(scenario, run_in_process(scenario, planners=_CACHE))
    return {"name": scenario.name, "planner": scenario.planner, "seed": scenario.environment.seed, **result}


def run_all(scenarios: list[Scenario], workers: int) -> list[dict]:
    with multiprocessing.get_context("spawn").Pool(workers) as pool:
        results = []
        for result in pool.imap(run, scenarios):
            print(
                f"  {result['name'][:34]:34s} {result['planner']:8s} seed {result['seed']}: "
                f"{'reached' if result['reached'] else 'NOT reached'} {result['time_to_target_s']} s, "
                f"tacks {result['tacks']} (announced {result['announced_tacks']}), clearance {result['min_clearance_m']}",
                file=sys.stderr,
                flush=True,
            )
            results.append(result)
    return results


def scenarios_report(results: list[dict], planners: list[str]) -> None:
    for planner in planners:
        mine = [r for r in results if r["planner"] == planner]
        differ = [r for r in mine if r["announced_tacks"] != r["tacks"]]
        inside = [r for r in mine if r["min_clearance_m"] is not None and r["min_clearance_m"] < 0]
        clear = [r["min_clearance_m"] for r in mine if r["min_clearance_m"] is not None]
        print(
            f"{planner:8s}: closest approach to an obstacle or fence {min(clear, default=float('nan')):.2f} m; "
            f"inside one in {len(inside)} runs"
            + "".join(f"\n    {r['name'][:40]} seed {r['seed']}: {r['min_clearance_m']:.2f} m" for r in inside)
        )
        print(
            f"{planner:8s}: {len(mine)} runs, reached {sum(r['reached'] for r in mine)}; tacks announced "
            f"{sum(r['announced_tacks'] for r in mine)}, sailed {sum(r['tacks'] for r in mine)}; "
            f"{len(differ)} runs differ"
            + "".join(f"\n    {r['name'][:40]} seed {r['seed']}: {r['announced_tacks']}/{r['tacks']}" for r in differ)
        )


def beats_report(results: list[dict]) -> None:
    names = list(dict.fromkeys(r["name"] for r in results))
    ratios_all = []
    for name in names:
        rows = {}
        for planner in ("polar", "baseline"):
            mine = sorted(
                (r for r in results if r["name"] == name and r["planner"] == planner), key=lambda r: r["seed"]
            )
            rows[planner] = mine
            times = [r["time_to_target_s"] for r in mine if r["reached"]]
            print(
                f"{name:28s} {planner:8s}: reached {len(times)}/{len(mine)}, median "
                f"{statistics.median(times) if times else float('nan'):.1f} s "
                f"(min {min(times, default=float('nan')):.1f}, max {max(times, default=float('nan')):.1f}), "
                f"tacks median {statistics.median(r['tacks'] for r in mine)}"
            )
        ratios = [
            p["time_to_target_s"] / b["time_to_target_s"]
            for p, b in zip(rows["polar"], rows["baseline"], strict=True)
            if p["reached"] and b["reached"]
        ]
        ratios_all.extend(ratios)
        if ratios:
            print(
                f"{'':28s} polar/baseline: median x{statistics.median(ratios):.3f}, worst x{max(ratios):.3f} "
                f"({', '.join(f'{x:.2f}' for x in ratios)})"
            )
    if ratios_all:
        print(f"all beats: polar/baseline median x{statistics.median(ratios_all):.3f}, worst x{max(ratios_all):.3f}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("suite", choices=["scenarios", "beats"])
    parser.add_argument("--seeds", type=int, default=None, help="seeds per case (scenarios: 1, beats: 5)")
    parser.add_argument("--planners", nargs="+", default=None, choices=list(PLANNERS))
    parser.add_argument("--distances", nargs="+", type=float, default=[100.0, 250.0, 400.0], help="beats, m")
    parser.add_argument("--gusts", nargs="+", type=float, default=[0.0, 1.0], help="beats, gust intensity m/s")
    parser.add_argument("--only", nargs="+", default=None, help="scenarios: only the files whose name has one of these")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    if args.suite == "scenarios":
        planners = args.planners or ["polar", "baseline", "paper"]
        files = sorted((ROOT / "scenarios" / "paper").glob("*.toml")) + sorted((ROOT / "scenarios").glob("*.toml"))
        bases = [load_scenario(path) for path in files if not args.only or any(part in path.name for part in args.only)]
        seeds = args.seeds or 1
        cases = [
            base.with_changes(planner=planner, seed=base.environment.seed + i)
            for base in bases
            for planner in planners
            for i in range(seeds)
        ]
        scenarios_report(run_all(cases, args.workers), planners)
    else:
        seeds = args.seeds or 5
        cases = [
            beat(distance, gusts).with_changes(planner=planner, seed=seed)
            for distance in args.distances
            for gusts in args.gusts
            for planner in ("polar", "baseline")
            for seed in range(1, seeds + 1)
        ]
        beats_report(run_all(cases, args.workers))
    return 0


if __name__ == "__main__":
    sys.exit(main())
