"""The rudder limit (CTL_RUDMAX_RAD), measured: every scenario, both guidance methods (polar planner and
baseline), two seeds each, in process, for each limit given in degrees.

    python benchmarks/rudder_limit.py [15 25 35]

Prints per limit: targets reached, time to the target against the first limit's (median, worst, best
ratio over the runs both reached), the share of time the commanded rudder sits at its limit, the
stop-to-stop swings per minute (the command from one limit to the other within 2 s: slamming), and the
runs that entered an obstacle (minimum clearance < 0, from the truth). About 4 minutes per limit on
2 cores. docs/control.md ("Rudder limit") has the figures for 15, 25 and 35 deg.
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import sys
from pathlib import Path

import numpy as np

from runner.in_process import PlannerCache, run_in_process
from runner.metrics import summarise
from runner.record import column
from runner.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def measure(scenario, limit_rad: float, cache: PlannerCache) -> dict:
    chosen = dataclasses.replace(
        scenario,
        params=(*(p for p in scenario.params if p[0] != "CTL_RUDMAX_RAD"), ("CTL_RUDMAX_RAD", limit_rad)),
    )
    record = run_in_process(chosen, planners=cache)
    result = summarise(chosen, record)
    t = column(record.truth, "t_s")
    sailing = (t >= record.release_s) & (t <= (record.end_s if record.end_s is not None else t[-1]))
    command = column(record.truth, "rudder_cmd")[sailing]
    at_limit = np.abs(command) >= 0.98 * limit_rad
    sides = np.sign(command) * at_limit
    swings, last_side, last_index = 0, 0.0, -(10**9)
    for index, side in enumerate(sides):
        if side:
            swings += int(side == -last_side and index - last_index <= 20)  # frames of 0.1 s
            last_side, last_index = side, index
    minutes = max(len(command) * 0.1 / 60.0, 1e-9)
    return {
        "reached": result["reached"],
        "time_s": result["time_to_target_s"],
        "at_limit": float(np.mean(at_limit)) if len(command) else 0.0,
        "swings_per_min": swings / minutes,
        "entered_obstacle": result["min_clearance_m"] is not None and result["min_clearance_m"] < 0,
    }


def main() -> int:
    limits_deg = [float(a) for a in sys.argv[1:]] or [15.0, 25.0, 35.0]
    files = sorted((ROOT / "scenarios" / "paper").glob("*.toml")) + sorted((ROOT / "scenarios").glob("*.toml"))
    cache = PlannerCache()
    runs: dict[float, list[dict]] = {limit: [] for limit in limits_deg}
    for path in files:
        base = load_scenario(path)
        for planner in ("polar", "baseline"):
            for seed in (base.environment.seed, base.environment.seed + 1):
                scenario = base.with_changes(planner=planner, seed=seed)
                for limit in limits_deg:
                    runs[limit].append(measure(scenario, math.radians(limit), cache))
                print(f"{base.name[:30]:30s} {planner:8s} seed {seed}", file=sys.stderr, flush=True)
    first = runs[limits_deg[0]]
    for limit in limits_deg:
        mine = runs[limit]
        ratios = [m["time_s"] / f["time_s"] for m, f in zip(mine, first, strict=True) if m["reached"] and f["reached"]]
        print(
            f"{limit:4.0f} deg: reached {sum(m['reached'] for m in mine)}/{len(mine)}; time vs {limits_deg[0]:.0f} deg "
            f"median x{statistics.median(ratios):.3f} (worst x{max(ratios):.2f}, best x{min(ratios):.2f}); "
            f"at the limit median {100 * statistics.median(m['at_limit'] for m in mine):.1f} % of the time; "
            f"stop-to-stop swings median {statistics.median(m['swings_per_min'] for m in mine):.1f}/min; "
            f"entered an obstacle in {sum(m['entered_obstacle'] for m in mine)} runs"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
