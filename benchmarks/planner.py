"""Planner solve times on a fixed, seeded problem set: the paper's planner, the paper's own
solving method, and the polar planner (first plan and receding-horizon re-plans).

    python benchmarks/planner.py [--random 200] [--seed 7]

Problems: the five situations of the seed paper (start at rest-ish at the
origin) plus random ones: wind 3-8 m/s from anywhere, goal 30-120 m away,
0-10 circular obstacles of 2-8 m radius between start and goal. The
receding-horizon figure is a second solve 5 s later from where the first
plan put the boat, warm-started from the first plan, as the autopilot uses it.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys

import numpy as np

from autopilot.params import VehicleParams
from autopilot.planner.paper import PaperPlanner, solve_as_the_paper_did
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.planner.problem import CircleObstacle, PlanRequest
from autopilot.polar import reference_polar
from sailcommon.frames import wind_vector_toward_enu

NO_GO_RAD = VehicleParams().nav_no_go_rad  # the vehicle's NAV_NOGO_RAD


def wind_toward(deg: float, speed: float = 5.0) -> tuple[float, float]:
    return wind_vector_toward_enu(speed, math.radians(deg))


PAPER = [
    ("A with wind", wind_toward(45.0), (100.0, 40.0), ()),
    ("B crosswind", wind_toward(-45.0), (100.0, 40.0), ()),
    ("C against wind", wind_toward(-135.0), (40.0, 40.0), ()),
    ("D one obstacle", wind_toward(45.0), (100.0, 40.0), (CircleObstacle(60.0, 30.0, 5.0),)),
    ("E channel", wind_toward(45.0), (100.0, 40.0), (CircleObstacle(60.0, 30.0, 10.0), CircleObstacle(60.0, 6.0, 8.0))),
]


def problems(count: int, seed: int) -> list[PlanRequest]:
    rng = np.random.default_rng(seed)
    result = [
        PlanRequest(
            no_go_rad=NO_GO_RAD,
            x_m=0.0,
            y_m=0.0,
            yaw_rad=0.0,
            surge_m_s=0.5,
            sway_m_s=0.0,
            wind_xy_m_s=wind,
            goal_xy_m=goal,
            obstacles=obstacles,
        )
        for _, wind, goal, obstacles in PAPER
    ]
    while len(result) < len(PAPER) + count:
        distance, bearing = rng.uniform(30, 120), rng.uniform(-math.pi, math.pi)
        goal = (distance * math.cos(bearing), distance * math.sin(bearing))
        obstacles = []
        for _ in range(int(rng.integers(0, 11))):
            along, across, radius = rng.uniform(0.2, 0.8), rng.uniform(-15, 15), rng.uniform(2, 8)
            center = (along * goal[0] - across * math.sin(bearing), along * goal[1] + across * math.cos(bearing))
            clear = all(math.hypot(center[0] - p[0], center[1] - p[1]) > radius + 8 for p in ((0.0, 0.0), goal))
            if clear:
                obstacles.append(CircleObstacle(center[0], center[1], radius))
        result.append(
            PlanRequest(
                no_go_rad=NO_GO_RAD,
                x_m=0.0,
                y_m=0.0,
                yaw_rad=float(rng.uniform(-math.pi, math.pi)),
                surge_m_s=float(rng.uniform(0.2, 0.9)),
                sway_m_s=0.0,
                wind_xy_m_s=wind_toward(float(rng.uniform(-180, 180)), float(rng.uniform(3, 8))),
                goal_xy_m=goal,
                obstacles=tuple(obstacles),
            )
        )
    return result


def row(name: str, times: list[float], successes: list[bool]) -> str:
    ms = np.array(times) * 1e3
    return (
        f"{name:<34} {np.median(ms):8.1f} {np.percentile(ms, 95):8.1f} {ms.max():8.1f} "
        f"{100 * np.mean(successes):7.1f}% {len(times):6d}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--random", type=int, default=200, help="random problems besides the paper's five")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    cases = problems(args.random, args.seed)
    paper, polar = PaperPlanner(), PolarPlanner(reference_polar())
    polar.build_all()  # before timing (a real vehicle builds them at start)
    results = {key: ([], []) for key in ("paper_own", "paper", "polar_first", "polar_replan", "polar_budget")}
    for case in cases:
        own = solve_as_the_paper_did(case)
        results["paper_own"][0].append(own.solve_s)
        results["paper_own"][1].append(own.success)
        mine = paper.plan(case)
        results["paper"][0].append(mine.solve_s)
        results["paper"][1].append(mine.success)
        first = polar.plan(case, t_s=0.0)
        results["polar_first"][0].append(first.solve_s)
        results["polar_first"][1].append(first.success)
        if first.success:
            index = int(np.searchsorted(first.t_s, 5.0))
            x, y = first.xy_m[min(index, len(first.xy_m) - 1)]
            later = PlanRequest(
                no_go_rad=NO_GO_RAD,
                x_m=float(x),
                y_m=float(y),
                yaw_rad=first.course_at(5.0),
                surge_m_s=case.surge_m_s,
                sway_m_s=0.0,
                wind_xy_m_s=case.wind_xy_m_s,
                goal_xy_m=case.goal_xy_m,
                obstacles=case.obstacles,
            )
            again = polar.plan(later, t_s=5.0, previous=(0.0, first))
            results["polar_replan"][0].append(again.solve_s)
            results["polar_replan"][1].append(again.success)
            budgeted = polar.plan(later, t_s=5.0, previous=(0.0, first), budget_s=0.02)
            results["polar_budget"][0].append(budgeted.solve_s)
            results["polar_budget"][1].append(budgeted.success)
    print(
        f"machine: {platform.machine()}, Python {sys.version.split()[0]}, one core; {len(cases)} problems "
        f"(paper's 5 + {args.random} random, seed {args.seed}); every problem answered (a plan or the fallback)"
    )
    print(f"{'method':<34} {'median':>8} {'p95':>8} {'max':>8} {'success':>8} {'count':>6}   [ms]")
    print(row("paper's own (Opti, cold, IPOPT)", *results["paper_own"]))
    print(row("paper formulation, built once", *results["paper"]))
    print(row("polar, first plan (multi-start)", *results["polar_first"]))
    print(row("polar, receding-horizon re-plan", *results["polar_replan"]))
    print(row("polar, re-plan, 20 ms guess budget", *results["polar_budget"]))
    ratio = np.median(results["paper_own"][0]) / np.median(results["polar_replan"][0])
    print(f"median speed-up of the polar re-plan over the paper's own method: {ratio:.0f}x")


if __name__ == "__main__":
    main()
