"""Wall time of scenario runs, per backend: the paper's five (or the files given), polar planner.

    python benchmarks/scenarios.py [--repeat 3] [--planner polar] [FILE ...]

Runs each scenario through the processes (sitl + autopilot over loopback, lockstep)
and in one process, `--repeat` times each, and prints the median wall time, the
simulated time and their ratio (the real-time factor), and whether both backends
gave the same result (they must: the wall-clock figures aside).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

from runner.in_process import PlannerCache, run_in_process
from runner.metrics import summarise, without_wall_clock
from runner.processes import run_processes
from runner.results import scenario_files
from runner.scenario import PLANNERS, load_scenario


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("files", nargs="*", type=Path)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--planner", default="polar", choices=PLANNERS)
    args = parser.parse_args()
    root = Path(__file__).resolve().parents[1]
    files = args.files or scenario_files(root / "scenarios")[:5]
    cache = PlannerCache()
    print(f"{'scenario':38} {'sim s':>7} {'processes s':>12} {'x real':>7} {'in-process s':>13} {'x real':>7} same")
    for path in files:
        scenario = load_scenario(path).with_changes(planner=args.planner)
        walls: dict[str, list[float]] = {"processes": [], "in-process": []}
        results = []
        for _ in range(args.repeat):
            for backend in walls:
                record = run_processes(scenario) if backend == "processes" else run_in_process(scenario, planners=cache)
                result = summarise(scenario, record)
                walls[backend].append(record.wall_time_s)
                results.append(without_wall_clock(result))
        sim_s = results[0]["sim_time_s"]
        same = all(r == results[0] for r in results)
        processes, in_process = statistics.median(walls["processes"]), statistics.median(walls["in-process"])
        print(
            f"{scenario.name[:38]:38} {sim_s:7.1f} {processes:12.2f} {sim_s / processes:7.1f} "
            f"{in_process:13.2f} {sim_s / in_process:7.1f} {'yes' if same else 'NO'}",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
