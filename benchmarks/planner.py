"""Planner solve times, validity and plan quality on a fixed, seeded problem set: the paper's planner,
the paper's own solving method, the multi-start IPOPT polar planner and the bounded polar planner (first
plan and receding-horizon re-plans), all in one run.

    python benchmarks/planner.py [--random 200] [--seed 7]

Problems: the five situations of the seed paper (start at rest-ish at the
origin) plus random ones: wind 3-8 m/s from anywhere, goal 30-120 m away,
0-10 circular obstacles of 2-8 m radius between start and goal. The
receding-horizon figure is a second solve 5 s later from where each
planner's own first plan put the boat, warm-started from it, as the
autopilot uses them (the IPOPT planner re-plans only after a first plan).

Valid: the planner says success, and its path (the positions it returns, segment by segment, exactly)
touches no obstacle and no course lies inside the no-go zone (NAV_NOGO_RAD, to 1e-3 rad). Cost: the
bounded planner's plan over the IPOPT planner's, both by the same cost (`course_cost`, the IPOPT NLP's
objective in course space), where both are valid; for re-plans, the bounded planner is given the IPOPT
planner's request and first plan to start from, so both answer the same question.
"""

from __future__ import annotations

import argparse
import math
import platform
import sys

import numpy as np

from autopilot.params import VehicleParams
from autopilot.planner.bounded import BoundedPlanner
from autopilot.planner.paper import PaperPlanner, solve_as_the_paper_did
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.planner.polar_setup import polar_setup
from autopilot.planner.problem import CircleObstacle, Plan, PlanRequest, capsule_table, path_clearance
from autopilot.polar import reference_polar
from sailcommon.angles import wrap_pi_array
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


def valid(plan: Plan, request: PlanRequest) -> bool:
    """Success, no obstacle touched along the continuous path, no course inside the no-go zone."""
    if not plan.success or not np.all(np.isfinite(plan.xy_m)) or not np.all(np.isfinite(plan.course_rad)):
        return False
    wind_from = math.atan2(request.wind_xy_m_s[1], request.wind_xy_m_s[0]) + math.pi
    twa = np.abs(wrap_pi_array(plan.course_rad - wind_from))
    clear = not request.obstacles or path_clearance(plan.xy_m, capsule_table(request.obstacles)) > 0.0
    return bool(clear and np.all(twa >= request.no_go_rad - 1e-3))


def replan_request(case: PlanRequest, first: Plan) -> PlanRequest:
    index = int(np.searchsorted(first.t_s, 5.0))
    x, y = first.xy_m[min(index, len(first.xy_m) - 1)]
    return PlanRequest(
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


def row(name: str, times: list[float], successes: list[bool]) -> str:
    ms = np.array(times) * 1e3
    return (
        f"{name:<38} {np.median(ms):8.1f} {np.percentile(ms, 95):8.1f} {ms.max():8.1f} "
        f"{100 * np.mean(successes):7.1f}% {len(times):6d}"
    )


def ratio_line(name: str, ratios: list[float]) -> str:
    r = np.array(ratios)
    q = np.percentile(r, [0, 5, 25, 50, 75, 95, 100])
    return f"{name:<22} " + " ".join(f"{v:6.3f}" for v in q) + f"  {100 * np.mean(r <= 1.05):5.1f}% {len(r):5d}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--random", type=int, default=200, help="random problems besides the paper's five")
    parser.add_argument("--seed", type=int, default=7)
    args = parser.parse_args()
    cases = problems(args.random, args.seed)
    paper, polar, bounded = PaperPlanner(), PolarPlanner(reference_polar()), BoundedPlanner(reference_polar())
    polar.build_all()  # before timing (a real vehicle builds them at start)
    keys = ("paper_own", "paper", "polar_first", "polar_replan", "bounded_first", "bounded_replan", "bounded_budget")
    results: dict[str, tuple[list[float], list[bool]]] = {key: ([], []) for key in keys}
    ratios: dict[str, list[float]] = {"first plan": [], "re-plan": []}

    def record(key: str, plan: Plan, request: PlanRequest) -> bool:
        ok = valid(plan, request)
        results[key][0].append(plan.solve_s)
        results[key][1].append(ok)
        return ok

    def compare(name: str, request: PlanRequest, mine: Plan, theirs: Plan) -> None:
        setup = polar_setup(request, bounded.model, bounded.params)
        costs = bounded.cost.costs(request, setup, np.stack([mine.course_rad, theirs.course_rad]))
        ratios[name].append(float(costs[0] / costs[1]))

    for case in cases:
        record("paper_own", solve_as_the_paper_did(case), case)
        record("paper", paper.plan(case), case)
        first = polar.plan(case, t_s=0.0)
        first_ok = record("polar_first", first, case)
        mine = bounded.plan(case, t_s=0.0)
        mine_ok = record("bounded_first", mine, case)
        if first_ok and mine_ok:
            compare("first plan", case, mine, first)
        # Each re-plans from where its own first plan put the boat, warm-started from it (as in the vehicle).
        own = replan_request(case, mine)
        record("bounded_replan", bounded.plan(own, t_s=5.0, previous=(0.0, mine)), own)
        record("bounded_budget", bounded.plan(own, t_s=5.0, previous=(0.0, mine), budget_s=0.005), own)
        if first.success:
            later = replan_request(case, first)
            again = polar.plan(later, t_s=5.0, previous=(0.0, first))
            if record("polar_replan", again, later):
                # The quality of a re-plan: the same request and the same plan to start from as IPOPT's.
                same = bounded.plan(later, t_s=5.0, previous=(0.0, first))
                if valid(same, later):
                    compare("re-plan", later, same, again)
    print(
        f"machine: {platform.machine()}, Python {sys.version.split()[0]}, one core; {len(cases)} problems "
        f"(paper's 5 + {args.random} random, seed {args.seed}); valid = success, no obstacle touched, no course "
        "in the no-go zone"
    )
    print(f"{'method':<38} {'median':>8} {'p95':>8} {'max':>8} {'valid':>8} {'count':>6}   [ms]")
    print(row("paper's own (Opti, cold, IPOPT)", *results["paper_own"]))
    print(row("paper formulation, built once", *results["paper"]))
    print(row("polar IPOPT, first plan (multi-start)", *results["polar_first"]))
    print(row("polar IPOPT, re-plan", *results["polar_replan"]))
    print(row("bounded, first plan", *results["bounded_first"]))
    print(row("bounded, re-plan", *results["bounded_replan"]))
    print(row("bounded, re-plan, 5 ms budget", *results["bounded_budget"]))
    own = np.median(results["paper_own"][0])
    print(
        f"median speed-up over the paper's own method: polar IPOPT re-plan "
        f"{own / np.median(results['polar_replan'][0]):.0f}x, bounded re-plan "
        f"{own / np.median(results['bounded_replan'][0]):.0f}x, bounded first plan "
        f"{own / np.median(results['bounded_first'][0]):.0f}x"
    )
    print("cost, bounded / polar IPOPT (both valid): quantiles and the share within 5 %")
    print(
        f"{'':<22} {'min':>6} {'p5':>6} {'p25':>6} {'median':>6} {'p75':>6} {'p95':>6} {'max':>6}  {'<=1.05':>6} {'count':>5}"
    )
    for name, values in ratios.items():
        if values:
            print(ratio_line(name, values))


if __name__ == "__main__":
    main()
