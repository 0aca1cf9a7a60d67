"""The seed paper's planner (Eq. 2-3), for reproduction.

States q = (x, y, yaw), input u = yaw rate with |u| <= u_max, the boat's
body velocity (surge, sway) held constant over the horizon at its value at
the start of planning, forward-Euler discretisation, circular obstacles as
||p - c||^2 >= r^2, cost sum (q - q_goal)^T Q (q - q_goal) + R u^2 with
Q = 10 diag(1, 1, 0), R = 0.1, horizon 50 s, warm start by linear
interpolation from start to goal (u = 0).

`PaperPlanner` builds the NLP once as a parametric CasADi solver (IPOPT) and
is called at every replan; `solve_as_the_paper_did` rebuilds an Opti problem
and solves it cold each time, the paper's own way, for the benchmark.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import casadi as ca
import numpy as np

from autopilot.planner.problem import (
    CircleObstacle,
    Plan,
    PlanRequest,
    constraint_violation,
    padded_obstacles,
)

__all__ = ["PaperPlannerParams", "PaperPlanner", "solve_as_the_paper_did"]

MAX_OBSTACLES = 10


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PaperPlannerParams:
    horizon_s: float = 50.0
    steps: int = 50
    q_position: float = 10.0
    r_yaw_rate: float = 0.1
    yaw_rate_max_rad_s: float = 0.3
    max_iterations: int = 200

    @property
    def dt_s(self) -> float:
        return self.horizon_s / self.steps


def _dynamics(q, u, surge, sway):
    return ca.vertcat(surge * ca.cos(q[2]) - sway * ca.sin(q[2]), surge * ca.sin(q[2]) + sway * ca.cos(q[2]), u)


def _interpolated_guess(request: PlanRequest, steps: int) -> tuple[np.ndarray, np.ndarray]:
    fractions = np.linspace(0.0, 1.0, steps + 1)
    goal_yaw = math.atan2(request.goal_xy_m[1] - request.y_m, request.goal_xy_m[0] - request.x_m)
    yaw_goal = request.yaw_rad + math.remainder(goal_yaw - request.yaw_rad, 2 * math.pi)
    q = np.stack(
        [
            request.x_m + fractions * (request.goal_xy_m[0] - request.x_m),
            request.y_m + fractions * (request.goal_xy_m[1] - request.y_m),
            request.yaw_rad + fractions * (yaw_goal - request.yaw_rad),
        ]
    )
    return q, np.zeros(steps)


class PaperPlanner:
    def __init__(self, params: PaperPlannerParams | None = None) -> None:
        self.params = p = params or PaperPlannerParams()
        n, dt = p.steps, p.dt_s
        q = ca.SX.sym("q", 3, n + 1)
        u = ca.SX.sym("u", 1, n)
        start = ca.SX.sym("start", 3)
        velocity = ca.SX.sym("velocity", 2)
        goal = ca.SX.sym("goal", 2)
        obstacles = ca.SX.sym("obstacles", 3, MAX_OBSTACLES)
        cost: ca.SX | int = 0
        constraints = [q[:, 0] - start]
        for k in range(n):
            constraints.append(q[:, k + 1] - (q[:, k] + dt * _dynamics(q[:, k], u[0, k], velocity[0], velocity[1])))
            error = q[:2, k + 1] - goal
            cost += dt * (p.q_position * ca.sumsqr(error) + p.r_yaw_rate * u[0, k] ** 2)
        clearance = [
            ca.sumsqr(q[:2, k] - obstacles[:2, j]) - obstacles[2, j] ** 2
            for k in range(1, n + 1)
            for j in range(MAX_OBSTACLES)
        ]
        self._n_equal = 3 * (n + 1)
        self._n_clear = len(clearance)
        nlp = {
            "x": ca.veccat(q, u),
            "p": ca.vertcat(start, velocity, goal, ca.vec(obstacles)),
            "f": cost,
            "g": ca.vertcat(*constraints, *clearance),
        }
        options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": p.max_iterations,
            "ipopt.warm_start_init_point": "yes",
        }
        self._solver = ca.nlpsol("paper_planner", "ipopt", nlp, options)
        self._lbx = np.concatenate([np.full(3 * (n + 1), -np.inf), np.full(n, -p.yaw_rate_max_rad_s)])
        self._ubx = np.concatenate([np.full(3 * (n + 1), np.inf), np.full(n, p.yaw_rate_max_rad_s)])
        self._lbg = np.concatenate([np.zeros(self._n_equal), np.zeros(self._n_clear)])
        self._ubg = np.concatenate([np.zeros(self._n_equal), np.full(self._n_clear, np.inf)])

    def plan(
        self,
        request: PlanRequest,
        *,
        t_s: float = 0.0,
        previous: tuple[float, Plan] | None = None,
        budget_s: float | None = None,
    ) -> Plan:
        """The paper warm-starts every solve by linear interpolation from start to goal; so does this."""
        p = self.params
        guess_q, guess_u = _interpolated_guess(request, p.steps)
        x0 = np.concatenate([guess_q.ravel(order="F"), guess_u])
        parameters = np.concatenate(
            [
                [request.x_m, request.y_m, request.yaw_rad],
                [request.surge_m_s, request.sway_m_s],
                request.goal_xy_m,
                padded_obstacles(request.obstacles, MAX_OBSTACLES).T.ravel(order="F"),
            ]
        )
        start = time.perf_counter()
        result = self._solver(x0=x0, p=parameters, lbx=self._lbx, ubx=self._ubx, lbg=self._lbg, ubg=self._ubg)
        elapsed = time.perf_counter() - start
        stats = self._solver.stats()
        solution = np.array(result["x"]).ravel()
        q = solution[: 3 * (p.steps + 1)].reshape((3, p.steps + 1), order="F")
        # The paper flies whatever IPOPT returns; a plan is usable when it is finite and its constraints
        # nearly hold, even if the iteration bound stopped the solver.
        usable = bool(stats["success"]) or bool(
            np.all(np.isfinite(solution))
            and constraint_violation(np.array(result["g"]).ravel(), self._lbg, self._ubg) < 1e-3
        )
        return Plan(
            t_s=np.arange(p.steps + 1) * p.dt_s,
            xy_m=q[:2].T.copy(),
            course_rad=q[2, :-1].copy(),
            success=usable,
            status=str(stats["return_status"]),
            solve_s=elapsed,
        )


def solve_as_the_paper_did(request: PlanRequest, params: PaperPlannerParams | None = None) -> Plan:
    """Build the problem with Opti and solve it cold with IPOPT, as the seed paper's code does at every replan."""
    p = params or PaperPlannerParams()
    start_time = time.perf_counter()
    opti = ca.Opti()
    q = opti.variable(3, p.steps + 1)
    u = opti.variable(1, p.steps)
    cost: ca.MX | int = 0
    opti.subject_to(q[:, 0] == ca.DM([request.x_m, request.y_m, request.yaw_rad]))
    for k in range(p.steps):
        opti.subject_to(
            q[:, k + 1] == q[:, k] + p.dt_s * _dynamics(q[:, k], u[0, k], request.surge_m_s, request.sway_m_s)
        )
        cost += p.dt_s * (
            p.q_position * ca.sumsqr(q[:2, k + 1] - ca.DM(request.goal_xy_m)) + p.r_yaw_rate * u[0, k] ** 2
        )
        for obstacle in request.obstacles:
            if not isinstance(obstacle, CircleObstacle):
                continue  # the paper's formulation knows circles only
            opti.subject_to(ca.sumsqr(q[:2, k + 1] - ca.DM([obstacle.x_m, obstacle.y_m])) >= obstacle.radius_m**2)
    opti.subject_to(opti.bounded(-p.yaw_rate_max_rad_s, u, p.yaw_rate_max_rad_s))
    opti.minimize(cost)
    guess_q, guess_u = _interpolated_guess(request, p.steps)
    opti.set_initial(q, guess_q)
    opti.set_initial(u, guess_u)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes", "max_iter": p.max_iterations})
    try:
        solution = opti.solve()
        values_q, success, status = solution.value(q), True, "Solve_Succeeded"
    except RuntimeError:
        values_q, success, status = opti.debug.value(q), False, opti.return_status()
    elapsed = time.perf_counter() - start_time
    return Plan(
        t_s=np.arange(p.steps + 1) * p.dt_s,
        xy_m=np.asarray(values_q)[:2].T.copy(),
        course_rad=np.asarray(values_q)[2, :-1].copy(),
        success=success,
        status=status,
        solve_s=elapsed,
    )
