"""What other vessels cost the vehicle (issue 26, goal 5): the re-plan and the frame with many vessels about.

    python benchmarks/traffic.py [--vessels 0,10,50,200,500] [--seconds 120] [--seed 1]

For each count, a scenario with that many power vessels (class A, 1-5 m/s, seeded courses) spread within
1.5 km of the vehicle, which sails a beam reach to a mark 300 m away: run in process (the world, AIS as the
wire rounds it, the vehicle's tick planning in the frame, as lockstep), for --seconds of simulated time.
Reported per count: the vessels the vehicle tracks (it keeps at most MAX_TARGETS, the nearest), the AIS
reports heard a second, the re-plans' solve times (median, p95, worst: PlanReport.solve_ms, wall clock around
the planner's call, which keeps clear of the AIS_MAX_PLAN nearest approaches), and the wall time of a frame
with everything (the world and its vessels too, the vehicle's tick). Run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCENARIO = """
name = "traffic benchmark"
[environment]
wind_from = "5@270"
seed = {seed}
[start]
yaw_deg = 90.0
[[waypoints]]
x_m = 0.0
y_m = 300.0
[run]
max_sim_time_s = {seconds}
[pass]
reached = false
"""


def vessels(count: int, seed: int) -> list[dict]:
    import numpy as np

    rng = np.random.default_rng(seed)
    tables = []
    for i in range(count):
        radius, bearing = 150.0 + 1350.0 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        tables.append(
            {
                "mmsi": 366000000 + i,
                "kind": "power",
                "length_m": float(rng.uniform(6.0, 30.0)),
                "x_m": radius * math.cos(bearing),
                "y_m": 150.0 + radius * math.sin(bearing),
                "course_deg": float(rng.uniform(-180.0, 180.0)),
                "speed_m_s": float(rng.uniform(1.0, 5.0)),
            }
        )
    return tables


def main(argv: list[str] | None = None) -> int:
    from autopilot.traffic import MAX_TARGETS
    from runner.in_process import PlannerCache, run_in_process
    from runner.scenario import parse_scenario
    from sitl.traffic import parse_vessels

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vessels", default="0,10,50,200,500", help="vessel counts, comma-separated")
    parser.add_argument("--seconds", type=float, default=120.0, help="simulated seconds a run")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args(argv)
    counts = [int(c) for c in args.vessels.split(",")]
    base = parse_scenario(SCENARIO.format(seed=args.seed, seconds=args.seconds), source="<traffic benchmark>")
    cache = PlannerCache()
    run_in_process(dataclasses.replace(base, max_sim_time_s=10.0), planners=cache)  # build the planner
    print(f"# benchmarks/traffic.py, {platform.machine()}, Python {platform.python_version()}")
    print(f"# {args.seconds:g} s simulated a run, seed {args.seed}; wall-clock figures")
    print(
        "| vessels | tracked | AIS reports/s | re-plans | re-plan median ms | p95 ms | worst ms | frame us | x real |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for count in counts:
        tables = vessels(count, args.seed)
        scenario = dataclasses.replace(
            base, vessels=parse_vessels(tables, source="<traffic benchmark>"), vessel_tables=tuple(tables)
        )
        started = time.perf_counter()
        record = run_in_process(scenario, planners=cache)
        wall = time.perf_counter() - started
        frames = len(record.truth)
        replans = [r.solve_ms for r in record.plan_reports if not r.first_of_leg]
        tracked = min(count, MAX_TARGETS)  # every vessel is within AIS_RANGE_M: the nearest MAX_TARGETS are kept
        heard = _reports_per_s(scenario, args.seconds) if count else 0.0
        if replans:
            p95 = statistics.quantiles(replans, n=20)[-1] if len(replans) >= 20 else max(replans)
            plan_text = f"{statistics.median(replans):.2f} | {p95:.2f} | {max(replans):.2f}"
        else:
            plan_text = "- | - | -"
        print(
            f"| {count} | {tracked} | {heard:.1f} | {len(replans)} | {plan_text} | {1e6 * wall / max(frames, 1):.0f} | "
            f"{record.end_s / wall:.0f} |"
        )
    return 0


def _reports_per_s(scenario, seconds: float) -> float:
    """AIS reports a second the vessels send (sitl.traffic's schedule, no loss)."""
    import numpy as np

    from sailcommon.polar import reference_polar
    from sitl.run_cli import DEFAULT_HOME
    from sitl.traffic import due_reports, initial_traffic

    traffic = initial_traffic(scenario.vessels, wind_xy_m_s=(5.0, 0.0), polar=reference_polar())
    heard = 0
    for k in range(int(seconds * 10)):
        traffic, reports = due_reports(traffic, t_s=k * 0.1, frame=DEFAULT_HOME, uniforms=np.ones(len(traffic.specs)))
        heard += len(reports)
    return heard / seconds


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
