"""docs/results.md, regenerated: every scenario of scenarios/ (the paper's five first)
with each planner over several seeds, in the in-process backend (the same result as
through the processes: tests/test_scenarios.py), as tables and figures.

    python -m runner.results [--seeds 5] [--jobs 2] [--out docs]

Runs vary with the seed (sensor noise always, gusts and waves where there are
any): each row gives how many seeds reached the target, and the median and the
range over the seeds. Text after the discussion marker of an existing
docs/results.md is kept, so the written discussion survives a regeneration.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

from runner.scenario import PLANNERS, Scenario, load_scenario

__all__ = ["main", "scenario_files", "render", "optimal_times"]

MARKER = "<!-- discussion: kept when the tables are regenerated -->"
_CACHE: Any = None


def scenario_files(root: Path) -> list[Path]:
    """The paper's five in the paper's order, then the others by name."""
    paper_order = ("with_wind", "crosswind", "against_wind", "single_obstacle", "channel")
    paper = [root / "paper" / f"{name}.toml" for name in paper_order if (root / "paper" / f"{name}.toml").exists()]
    return paper + sorted(path for path in root.glob("*.toml"))


def _run_one(job: tuple[str, str, int, str | None]) -> dict[str, Any]:
    """In a worker: one run, its result and, when asked, its figure."""
    global _CACHE
    from runner.in_process import PlannerCache, run_in_process
    from runner.metrics import summarise

    path, planner, seed, figure = job
    if _CACHE is None:
        _CACHE = PlannerCache()
    scenario = load_scenario(path).with_changes(planner=planner, seed=seed)
    record = run_in_process(scenario, planners=_CACHE)
    result = summarise(scenario, record)
    if figure is not None:
        from runner.report import write_figure

        write_figure(Path(figure), scenario=scenario, record=record, result=result)
    return result


def _cell(values: list[float], digits: int = 1) -> str:
    if not values:
        return "–"
    median = statistics.median(values)
    if len(values) == 1 or min(values) == max(values):
        return f"{median:.{digits}f}"
    return f"{median:.{digits}f} ({min(values):.{digits}f}–{max(values):.{digits}f})"


def _row(runs: list[dict[str, Any]], optimal_s: float | None = None) -> list[str]:
    """optimal_s: the scenario's optimal time (runner.optimal_route.optimal_time_s), or None."""
    reached = [r for r in runs if r["reached"]]
    times = [r["time_to_target_s"] for r in reached]
    clearance = [r["min_clearance_m"] for r in runs if r["min_clearance_m"] is not None]
    solves = [r["planner_solve_ms"]["median"] for r in runs if r["planner_solve_ms"]]
    worst = [r["planner_solve_ms"]["max"] for r in runs if r["planner_solve_ms"]]
    first = [r["first_plan_ms"] for r in runs if r["first_plan_ms"] is not None]
    tracking = [r["plan_tracking_m"]["p95"] for r in runs if r.get("plan_tracking_m")]
    course = [r["course_error_deg"]["p95"] for r in runs if r.get("course_error_deg")]
    fallbacks = sum(r["planner_fallbacks"] for r in runs)
    total = runs[0]["waypoints_total"]
    return [
        f"{len(reached)}/{len(runs)}",
        _cell([float(r["waypoints_reached"]) for r in runs], 0) + f" of {total}",
        _cell(times),
        _times_optimal(times, optimal_s),
        _cell([r["final_distance_m"] for r in runs if not r["reached"]]),
        _cell(clearance, 2) if clearance else "–",
        _cell([float(r["tacks"]) for r in runs], 0),
        _cell([r["path_length_m"] for r in runs], 0),
        _cell(tracking, 2) if tracking else "–",
        _cell(course) if course else "–",
        _cell(solves) if solves else "–",
        _cell(worst, 0) if worst else "–",
        _cell(first, 0) if first else "–",
        str(fallbacks),
    ]


def _times_optimal(times: list[float], optimal_s: float | None) -> str:
    """The median time to the target over the optimal time: 1.00 is as fast as the boat can go."""
    if not times or optimal_s is None or not optimal_s > 0:
        return "–"
    return f"{statistics.median(times) / optimal_s:.2f}"


_HEADER = (
    "| planner | reached | waypoints | time to target, s | x optimal | left to go, m (missed) | min clearance, m "
    "| tacks | path, m | plan tracking p95, m | course error p95, deg | solve median, ms | solve max, ms "
    "| first plan, ms | fallbacks |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
)


def optimal_times(scenarios: list[Scenario]) -> dict[str, float | None]:
    """Each scenario's optimal time (the same for every seed and planner), by its file: once a scenario."""
    from runner.optimal_route import optimal_time_s

    return {scenario.source: optimal_time_s(scenario) for scenario in scenarios}


def render(
    scenarios: list[Scenario],
    results: list[dict[str, Any]],
    *,
    seeds: int,
    wall_s: float,
    optimal: dict[str, float | None] | None = None,
) -> str:
    """optimal: each scenario's optimal time by its file (optimal_times); none given, "x optimal" is "–"."""
    optimal = optimal or {}
    lines = [
        "# Results",
        "",
        "Generated by `python -m runner.results` (do not edit above the discussion marker): every scenario of "
        f"`scenarios/` with each planner over {seeds} seeds, in the in-process backend, which gives the same "
        "result as the processes (`tests/test_scenarios.py`). Cells: the median over the seeds and, in brackets, "
        "the range. Times are simulated seconds from the release at the start; solve times are wall-clock "
        "milliseconds of one core, two runs at a time. Planners: `polar` (the bounded polar planner, the "
        "default), `paper` (the seed paper's planner as the paper ran it: 50 s horizon, re-planned every 50 s), "
        "`baseline` (line-of-sight guidance with tacking, no planner) and `polar-ipopt` (the multi-start IPOPT "
        "polar planner the bounded one replaced, for comparison). x optimal: the median time to the target "
        "over the scenario's optimal time (`runner.optimal_route.optimal_time_s`; – when the wind is not "
        "steady or no route exists). Plan tracking p95: each run's 95th percentile of the true "
        "distance from the path of the plan in force; course error p95: of the plan's commanded course "
        "against the true course over ground (docs/scenarios.md); – for the baseline, which has no plan.",
        "",
        f"Machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"{len(results)} runs" + (f" in {wall_s:.0f} s of wall time." if math.isfinite(wall_s) else "."),
        "",
    ]
    for scenario in scenarios:
        runs = [r for r in results if r["file"] == scenario.source]
        lines += [f"## {scenario.name}", "", f"`{scenario.source}`: {scenario.description}", "", _HEADER]
        for planner in PLANNERS:
            chosen = [r for r in runs if r["planner"] == planner]
            if chosen:
                lines.append(f"| {planner} | " + " | ".join(_row(chosen, optimal.get(scenario.source))) + " |")
        lines.append("")
        stem = Path(scenario.source).stem
        figures = " ".join(f"![{scenario.name}: {planner}](results/{stem}-{planner}.png)" for planner in PLANNERS)
        lines += [f"Seed {scenario.environment.seed}, left to right: {', '.join(PLANNERS)}.", "", figures, ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m runner.results", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=5, help="seeds per scenario and planner (default 5)")
    parser.add_argument("--jobs", type=int, default=2, help="runs at a time (default 2)")
    parser.add_argument("--scenarios", type=Path, default=Path("scenarios"), help="the scenario folder")
    parser.add_argument("--out", type=Path, default=Path("docs"), help="where results.md and results/ go")
    parser.add_argument(
        "--render-only",
        action="store_true",
        help="write results.md again from the last run's results/results.json, without running anything",
    )
    parser.add_argument("--wall-s", type=float, default=math.nan, help="with --render-only: the run's wall time")
    args = parser.parse_args(argv)
    files = scenario_files(args.scenarios)
    scenarios = [load_scenario(path) for path in files]
    figures = args.out / "results"
    figures.mkdir(parents=True, exist_ok=True)
    if args.render_only:
        results = json.loads((figures / "results.json").read_text())
        text = render(scenarios, results, seeds=args.seeds, wall_s=args.wall_s, optimal=optimal_times(scenarios))
        _write(args.out, text)
        return 0
    jobs = []
    for scenario in scenarios:
        base_seed = scenario.environment.seed
        for planner in PLANNERS:
            for k in range(args.seeds):
                figure = str(figures / f"{Path(scenario.source).stem}-{planner}.png") if k == 0 else None
                jobs.append((scenario.source, planner, base_seed + k, figure))
    start = time.perf_counter()
    results = []
    with concurrent.futures.ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for done, result in enumerate(pool.map(_run_one, jobs), start=1):
            results.append(result)
            print(
                f"[{done}/{len(jobs)}] {result['scenario']} {result['planner']} seed {result['seed']}: "
                f"{'reached in ' + str(result['time_to_target_s']) + ' s' if result['reached'] else 'not reached'}",
                file=sys.stderr,
                flush=True,
            )
    wall_s = time.perf_counter() - start
    (figures / "results.json").write_text(json.dumps(results, indent=1) + "\n")
    _write(args.out, render(scenarios, results, seeds=args.seeds, wall_s=wall_s, optimal=optimal_times(scenarios)))
    print(f"wrote {args.out / 'results.md'} and {figures}/ ({len(results)} runs, {wall_s:.0f} s)", file=sys.stderr)
    return 0


def _write(out: Path, text: str) -> None:
    """results.md: the generated part, then the discussion below the marker kept as it was."""
    target = out / "results.md"
    kept = ""
    if target.exists() and MARKER in target.read_text():
        kept = target.read_text().split(MARKER, 1)[1]
    target.write_text(text + "\n" + MARKER + (kept or "\n\n## Discussion\n\n(to be written)\n"))


if __name__ == "__main__":
    sys.exit(main())
