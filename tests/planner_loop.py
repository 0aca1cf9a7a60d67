"""The paper's five experiments in one process: the 6-DoF model, the heading controller
and sail law (sitl.closed_loop) and a receding-horizon planner replanning from the true state."""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from autopilot.params import VehicleParams
from autopilot.planner.problem import CircleObstacle, PlanRequest, clearance_along
from sailcommon.frames import wind_vector_toward_enu
from sitl.closed_loop import ClosedLoop, start_state
from sitl.model import BoatModel, Wave

NO_GO_RAD = VehicleParams().nav_no_go_rad  # the vehicle's NAV_NOGO_RAD


def wind_toward(deg: float, speed: float = 5.0) -> tuple[float, float]:
    return wind_vector_toward_enu(speed, math.radians(deg))


EXPERIMENTS = {
    "A_with_wind": dict(wind=wind_toward(45.0), goal=(100.0, 40.0), obstacles=(), wave=Wave()),
    "B_crosswind": dict(wind=wind_toward(-45.0), goal=(100.0, 40.0), obstacles=(), wave=Wave()),
    "C_against_wind": dict(wind=wind_toward(-135.0), goal=(40.0, 40.0), obstacles=(), wave=Wave()),
    "D_single_obstacle": dict(
        wind=wind_toward(45.0), goal=(100.0, 40.0), obstacles=(CircleObstacle(60.0, 30.0, 5.0),), wave=Wave()
    ),
    "E_channel_in_waves": dict(
        wind=wind_toward(45.0),
        goal=(100.0, 40.0),
        obstacles=(CircleObstacle(60.0, 30.0, 10.0), CircleObstacle(60.0, 6.0, 8.0)),
        wave=Wave(amplitude_m=0.5, direction_rad=math.radians(45.0), length_m=20.0),
        # the waves stop the boat in every trough: ~0.25 m/s made good, ~400 s to the goal
        duration_s=600.0,
    ),
}


@dataclasses.dataclass
class Outcome:
    reached: bool
    time_s: float
    closest_m: float
    clearance_m: float
    solve_s: list[float]
    failures: int
    track: np.ndarray


def run_experiment(
    model: BoatModel,
    planner,
    name: str,
    *,
    replan_s: float = 5.0,
    duration_s: float | None = None,
    tolerance_m: float = 5.0,
) -> Outcome:
    spec = EXPERIMENTS[name]
    duration_s = duration_s if duration_s is not None else spec.get("duration_s", 400.0)
    loop = ClosedLoop(model, wind_xy_m_s=spec["wind"], wave=spec["wave"])
    state = loop.initial(start_state(speed_m_s=0.5, sail_rad=0.8))
    plan, plan_time, last_attempt = None, 0.0, -math.inf
    solves, failures, track = [], 0, [state.boat[:2].copy()]
    goal = np.array(spec["goal"])
    closest = math.inf
    while state.t_s < duration_s:
        if state.t_s - last_attempt >= replan_s - 1e-9:
            last_attempt = state.t_s
            x = state.boat
            request = PlanRequest(
                no_go_rad=NO_GO_RAD,
                x_m=x[0],
                y_m=x[1],
                yaw_rad=x[5],
                surge_m_s=x[6],
                sway_m_s=x[7],
                wind_xy_m_s=spec["wind"],
                goal_xy_m=tuple(goal),
                obstacles=spec["obstacles"],
            )
            new_plan = planner.plan(request, t_s=state.t_s, previous=(plan_time, plan) if plan else None)
            solves.append(new_plan.solve_s)
            if new_plan.success or plan is None:  # a failed solve keeps flying the previous plan
                plan, plan_time = new_plan, state.t_s
            failures += not new_plan.success
        heading = plan.course_at(state.t_s - plan_time)
        state, _, _ = loop.step(state, heading_ref_rad=heading)
        track.append(state.boat[:2].copy())
        distance = float(np.hypot(*(state.boat[:2] - goal)))
        closest = min(closest, distance)
        if distance < tolerance_m:
            break
    track = np.array(track)
    return Outcome(
        reached=closest < tolerance_m,
        time_s=state.t_s,
        closest_m=closest,
        clearance_m=clearance_along(track, spec["obstacles"]),
        solve_s=solves,
        failures=failures,
        track=track,
    )


if __name__ == "__main__":
    from autopilot.planner.paper import PaperPlanner
    from autopilot.planner.polar_planner import PolarPlanner
    from autopilot.polar import reference_polar

    model = BoatModel()
    for label, planner, paper in (("polar", PolarPlanner(reference_polar()), False), ("paper", PaperPlanner(), True)):
        for name in EXPERIMENTS:
            start = time.perf_counter()
            outcome = run_experiment(model, planner, name, replan_s=50.0 if paper else 5.0)
            print(
                f"{label:5} {name:20} reached={outcome.reached!s:5} t={outcome.time_s:6.1f} s closest "
                f"{outcome.closest_m:6.1f} m clearance {outcome.clearance_m:6.1f} m solves {len(outcome.solve_s)} "
                f"median {1e3 * np.median(outcome.solve_s):6.1f} ms max {1e3 * max(outcome.solve_s):6.1f} ms "
                f"failures {outcome.failures} wall {time.perf_counter() - start:5.1f} s"
            )
