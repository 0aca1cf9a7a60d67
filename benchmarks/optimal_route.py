"""The time-optimal reference route of every scenario (runner/optimal_route.py), and what it costs.

    python benchmarks/optimal_route.py [--angles]

Prints the tack and gybe losses measured on the model with the autopilot's helm (and how long the
measurement took), then for every scenario file in scenarios/ and scenarios/paper/ the optimal time,
its tacks and gybes and the time to compute it (the losses already measured). `--angles` also prints the
loss of a manoeuvre between other true wind angles (the search charges the best-VMG figures for all).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from runner.optimal_route import (
    CIRCLE_NODES,
    OBSTACLE_SIDES,
    manoeuvre_loss,
    measure_manoeuvre_losses,
    optimal_route,
    steady_wind,
)
from runner.scenario import load_scenario

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--angles", action="store_true", help="also the losses at other true wind angles")
    args = parser.parse_args(argv)
    files = sorted((ROOT / "scenarios").glob("*.toml")) + sorted((ROOT / "scenarios" / "paper").glob("*.toml"))
    scenarios = [load_scenario(path) for path in files]
    speeds = sorted({wind[0] for wind in map(steady_wind, scenarios) if wind is not None and wind[0] > 0})

    print("manoeuvre losses, measured (runner.closed_loop, default control parameters):")
    for tws_m_s in speeds:
        begin = time.perf_counter()
        losses = measure_manoeuvre_losses(tws_m_s)
        took_s = time.perf_counter() - begin
        print(
            f"  TWS {tws_m_s:g} m/s: tack {losses.tack_s:.2f} s at TWA {math.degrees(losses.tack_twa_rad):.2f} deg "
            f"(VMG {losses.upwind_vmg_m_s:.3f} m/s); gybe {losses.gybe_s:.2f} s at TWA "
            f"{math.degrees(losses.gybe_twa_rad):.2f} deg (best downwind VMG angle "
            f"{math.degrees(losses.best_downwind_twa_rad):.2f} deg; VMG {losses.downwind_vmg_m_s:.3f} m/s); "
            f"measured in {took_s:.2f} s"
        )
        if args.angles:
            for twa_deg in (45.0, 60.0, 120.0, 135.0, 150.0, 160.0, 170.0, 175.0):
                loss_s, _, flipped = manoeuvre_loss(tws_m_s, math.radians(twa_deg))
                kind = "tack" if twa_deg < 90 else "gybe"
                print(f"    {kind} at {twa_deg:5.1f} deg: {loss_s:6.2f} s{'' if flipped else ' (the boom stayed)'}")

    print(f"\nresolution: {OBSTACLE_SIDES} nodes round an obstacle, {CIRCLE_NODES} on an acceptance circle")
    print(f"{'scenario':<44} {'optimal s':>9} {'tacks':>5} {'gybes':>5} {'compute ms':>10}  note")
    for path, scenario in zip(files, scenarios, strict=True):
        begin = time.perf_counter()
        route = optimal_route(scenario)
        took_ms = (time.perf_counter() - begin) * 1e3
        name = str(path.relative_to(ROOT / "scenarios"))
        if route is None:
            note = "wind not steady" if steady_wind(scenario) is None else "no route"
            print(f"{name:<44} {'-':>9} {'-':>5} {'-':>5} {took_ms:10.1f}  {note}")
            continue
        note = "waves: calm-water polar, a lower bound" if route.lower_bound else ""
        print(f"{name:<44} {route.time_s:9.1f} {route.tacks:5d} {route.gybes:5d} {took_ms:10.1f}  {note}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
