"""The polar planners' cost as a function of the courses alone (positions follow from them), two ways.

`costs` evaluates it for many course sequences at once in numpy (the bounded planner's search and line
search, and the benchmark's comparison of plans); `derivatives` is the same cost in CasADi with its
gradient and Hessian (the bounded planner's Newton steps). The terms are those of the IPOPT planner's
NLP (`polar_planner`): the distance (or, beating, its windward equivalent) integrated over the horizon, a
terminal time-to-go, course changes, the first course's change from the heading, the turn onto the next
leg, and a soft penalty near the two obstacles nearest each stage. A test checks the two agree.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from autopilot.planner.polar_setup import CostWeights, PolarSetup, along_curve
from autopilot.planner.problem import PlanRequest, clearances
from sailcommon.angles import wrap_pi_array
from sailcommon.casadi_buffers import CasadiBuffers

__all__ = ["SLOTS_PER_STAGE", "CourseCost", "rollout", "stage_clearances", "stage_slots"]

SLOTS_PER_STAGE = 2
"""each stage's soft obstacle penalty counts the capsules nearest it (as the IPOPT planner's slots do)"""
_FAR_SLOT = np.array([1e5, 1e5, 1e5, 1e5, 0.0])
_DISTANCE_EPS = 1e-6  # inside the square roots, as the NLP has it: smooth at the goal


class _LowerTriangles(dict[int, np.ndarray]):
    def __missing__(self, n: int) -> np.ndarray:
        self[n] = np.tril(np.ones((n, n)))
        return self[n]


_LOWER = _LowerTriangles()


def rollout(request: PlanRequest, setup: PolarSetup, courses: np.ndarray) -> np.ndarray:
    """(..., N + 1, 2) positions for (..., N) courses: the boat at the polar speed of each course."""
    courses = np.asarray(courses, dtype=float)
    speed = setup.speed(courses)
    steps = setup.dt_s * speed[..., None] * np.stack([np.cos(courses), np.sin(courses)], axis=-1)
    start = np.broadcast_to(np.array([request.x_m, request.y_m]), (*courses.shape[:-1], 1, 2))
    return np.concatenate([start, start + np.cumsum(steps, axis=-2)], axis=-2)


def stage_clearances(xy_m: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(..., 2N, M) for paths (..., N + 1, 2): the clearance of each stage's midpoint (the first N) and
    end node (the next N) from each capsule. The soft penalty, the slots and the step's clearance rows
    all read these, so the bounded planner computes them once a path."""
    points = np.concatenate([0.5 * (xy_m[..., :-1, :] + xy_m[..., 1:, :]), xy_m[..., 1:, :]], axis=-2)
    return clearances(points.reshape((-1, 2)), table).reshape((*points.shape[:-1], len(table)))


def stage_slots(xy_m: np.ndarray, table: np.ndarray, near: np.ndarray | None = None) -> np.ndarray:
    """(..., N, SLOTS_PER_STAGE, 5) the capsules nearest each stage's midpoint or end node, for paths
    (..., N + 1, 2) (far slots when there are fewer capsules); near: their stage_clearances if known."""
    steps = xy_m.shape[-2] - 1
    chosen = np.broadcast_to(_FAR_SLOT, (*xy_m.shape[:-2], steps, SLOTS_PER_STAGE, 5)).copy()
    if len(table):
        near = stage_clearances(xy_m, table) if near is None else near
        nearest = np.minimum(near[..., :steps, :], near[..., steps:, :])  # (..., steps, M)
        order = np.argsort(nearest, axis=-1)[..., :SLOTS_PER_STAGE]
        chosen[..., : order.shape[-1], :] = table[order]
    return chosen


@dataclasses.dataclass(frozen=True, slots=True)
class CourseCost:
    weights: CostWeights
    _derivatives: CasadiBuffers = dataclasses.field(init=False)
    _hessian_entries: tuple[np.ndarray, np.ndarray] = dataclasses.field(init=False)
    _course_hessian: np.ndarray = dataclasses.field(init=False)
    """the Hessian of the turn terms (the first turn and the turns between intervals): constant"""

    def __post_init__(self) -> None:
        p = self.weights
        function, rows, columns = _build(p)
        object.__setattr__(self, "_derivatives", CasadiBuffers(function))
        object.__setattr__(self, "_hessian_entries", (rows, columns))
        n = p.steps
        turns = 2 * p.w_turn * (2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1))
        turns[0, 0] -= 2 * p.w_turn  # the first and last intervals have one neighbour each
        turns[-1, -1] -= 2 * p.w_turn
        turns[0, 0] += 2 * p.w_first_turn
        object.__setattr__(self, "_course_hessian", turns)

    def costs(
        self,
        request: PlanRequest,
        setup: PolarSetup,
        courses: np.ndarray,
        *,
        obstacles: bool = True,
        paths: np.ndarray | None = None,
        near: np.ndarray | None = None,
    ) -> np.ndarray:
        """The cost of each row of (C, N) courses (C,). obstacles=False leaves out the soft obstacle
        penalty: a lower bound of the cost, for a search that checks obstacles only where it must. paths
        and near: their roll-outs (C, N + 1, 2) and stage_clearances when the caller has them already."""
        p = self.weights
        courses = np.atleast_2d(np.asarray(courses, dtype=float))
        xy = rollout(request, setup, courses) if paths is None else paths.reshape((len(courses), -1, 2))
        total = p.w_first_turn * (courses[:, 0] - request.yaw_rad) ** 2
        total += p.w_turn * np.sum(np.diff(courses, axis=1) ** 2, axis=1)
        equivalent = _distance_equivalent(xy[:, 1:], request.goal_xy_m, setup)
        total += p.w_distance * setup.dt_s * np.sum(equivalent, axis=1)
        total += p.w_terminal * p.w_distance * equivalent[:, -1] / max(setup.vmg_m_s, 0.05)
        next_course, counts = setup.next_leg
        total += counts * p.w_next_leg * p.w_turn * 2.0 * (1.0 - np.cos(courses[:, -1] - next_course))
        if obstacles and len(setup.table):
            near = stage_clearances(xy, setup.table) if near is None else near
            total += self._soft_penalty(near.reshape((len(courses), -1, len(setup.table))))
        return total

    def _soft_penalty(self, near: np.ndarray) -> np.ndarray:
        """(C,) from paths' stage_clearances (C, 2N, M): the soft margin's penalty at each stage's midpoint
        and end node, from the stage's slots (the capsules stage_slots picks)."""
        p = self.weights
        steps = near.shape[1] // 2
        middle, end = near[:, :steps], near[:, steps:]
        if near.shape[2] > SLOTS_PER_STAGE:
            chosen = np.argsort(np.minimum(middle, end), axis=-1)[..., :SLOTS_PER_STAGE]
            middle, end = np.take_along_axis(middle, chosen, -1), np.take_along_axis(end, chosen, -1)
        short = np.maximum(0.0, p.soft_margin_m - middle) ** 2 + np.maximum(0.0, p.soft_margin_m - end) ** 2
        return p.w_soft_obstacle * np.sum(short, axis=(1, 2))

    def derivatives(
        self, request: PlanRequest, setup: PolarSetup, courses: np.ndarray, xy_m: np.ndarray, slots: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(gradient, Hessian) of the cost at the courses, given their roll-out and stage slots, and the
        positions' Jacobian (2N, N): rows x and y of positions 1..N in turn, a column per course.

        By the chain rule through the positions, so that CasADi differentiates only terms of one or two
        positions each (a sparse Hessian: ~0.1 ms) instead of the courses' dense coupling (~1 ms): position
        k is the start plus steps s_j(theta_j), j < k, so with P the Hessian in the positions and G_j the sum
        of their gradients after step j, H = D' L' P L D + diag(G_j . s_j''), D the steps' derivatives and L
        the cumulative sum; the course terms (turns, the first turn, the next leg) are added in closed form."""
        p = self.weights
        n = len(courses)
        call = self._derivatives
        call.arg_arrays[0][:] = xy_m[1:].ravel()  # (2, n) column-major: x1, y1, x2, ...
        call.arg_arrays[1][:] = setup.parameters(request)
        call.arg_arrays[2][:] = slots.reshape((-1, 5)).ravel()  # (5, n K) column-major: one capsule each
        call.call()
        position_gradient = call.result_arrays[0].reshape((n, 2))
        position_hessian = np.zeros((2 * n, 2 * n))  # positions 1..n, x and y of each in turn
        position_hessian[self._hessian_entries] = call.result_arrays[1]
        # Each step's first and second derivatives in its course, from the speed curve's (central
        # differences along it); the speed is even in the true wind angle.
        twa = wrap_pi_array(courses - setup.wind_from_rad)
        speed = along_curve(setup.speed_curve, np.abs(twa))
        slope = np.sign(twa) * along_curve(setup.speed_slope, np.abs(twa))
        curvature = along_curve(setup.speed_curvature, np.abs(twa))
        along = np.stack([np.cos(courses), np.sin(courses)], axis=1)
        across = np.stack([-np.sin(courses), np.cos(courses)], axis=1)
        first = setup.dt_s * (slope[:, None] * along + speed[:, None] * across)
        second = setup.dt_s * (curvature[:, None] * along + 2 * slope[:, None] * across - speed[:, None] * along)
        after = np.cumsum(position_gradient[::-1], axis=0)[::-1]  # G_j: positions j+1..n, for step j
        gradient = np.sum(first * after, axis=1)
        # Step j moves positions j+1..n: L D has column j = first[j] in the rows of positions j+1..n.
        # position k (row) is moved by step j (column) when j <= k
        moves = (_LOWER[n][:, None, :] * first.T[None, :, :]).reshape((2 * n, n))
        hessian = moves.T @ position_hessian @ moves + np.diag(np.sum(second * after, axis=1)) + self._course_hessian
        # The course terms.
        gradient[0] += 2 * p.w_first_turn * (courses[0] - request.yaw_rad)
        turns = np.diff(courses)
        gradient[1:] += 2 * p.w_turn * turns
        gradient[:-1] -= 2 * p.w_turn * turns
        next_course, counts = setup.next_leg
        weight = counts * p.w_next_leg * p.w_turn * 2.0
        gradient[-1] += weight * math.sin(courses[-1] - next_course)
        hessian[-1, -1] += weight * math.cos(courses[-1] - next_course)
        return gradient, hessian, moves


def _distance_equivalent(points: np.ndarray, goal_xy_m: tuple[float, float], setup: PolarSetup) -> np.ndarray:
    """The distance to the goal, or, beating to a goal beyond the horizon, the larger (smoothed) of the
    windward distance and the distance times the best-VMG angle's cosine (see the NLP's
    distance_equivalent: inside the laylines only the windward part counts)."""
    offset = np.asarray(goal_xy_m) - points
    distance = np.sqrt(np.sum(offset**2, axis=-1) + _DISTANCE_EPS)
    if setup.beat_cos <= 0:
        return distance
    wind = setup.wind_from_rad
    windward = offset[..., 0] * np.cos(wind) + offset[..., 1] * np.sin(wind)
    beyond = distance * setup.beat_cos
    return 0.5 * (windward + beyond + np.sqrt((windward - beyond) ** 2 + 1.0))


def _build(weights: CostWeights) -> tuple[ca.Function, np.ndarray, np.ndarray]:
    """(positions 1..N as (2, N), parameters, slots) -> (gradient, Hessian) of the cost's position terms:
    the distance integral, the terminal time to go and the soft obstacle penalty (at each stage's midpoint
    and end node, the stage's slots as (5, N * SLOTS_PER_STAGE) columns). Parameters as
    PolarSetup.parameters lays them out."""
    p = weights
    n = p.steps
    positions = ca.SX.sym("positions", 2, n)
    par = ca.SX.sym("par", 14)
    slots = ca.SX.sym("slots", 5, n * SLOTS_PER_STAGE)
    x0, y0, wind_from = par[0], par[1], par[3]
    goal = par[5:7]
    vmg, beat_cos, dt = par[9], par[10], par[11]

    def equivalent(point):
        offset = goal - point
        distance = ca.sqrt(ca.sumsqr(offset) + _DISTANCE_EPS)
        windward = offset[0] * ca.cos(wind_from) + offset[1] * ca.sin(wind_from)
        beyond = distance * beat_cos
        smooth_max = 0.5 * (windward + beyond + ca.sqrt((windward - beyond) ** 2 + 1.0))
        return ca.if_else(beat_cos > 0, smooth_max, distance)

    cost = 0
    point = ca.vertcat(x0, y0)
    for k in range(n):
        following = positions[:, k]
        cost += p.w_distance * dt * equivalent(following)
        for probe in (0.5 * (point + following), following):
            for j in range(SLOTS_PER_STAGE):
                capsule = slots[:, k * SLOTS_PER_STAGE + j]
                along = capsule[2:4] - capsule[0:2]
                t = ca.fmin(ca.fmax(ca.dot(probe - capsule[0:2], along) / (ca.sumsqr(along) + 1e-9), 0.0), 1.0)
                distance = ca.sqrt(ca.sumsqr(probe - capsule[0:2] - t * along) + _DISTANCE_EPS)
                cost += p.w_soft_obstacle * ca.fmax(0.0, capsule[4] + p.soft_margin_m - distance) ** 2
        point = following
    cost += p.w_terminal * p.w_distance * equivalent(point) / ca.fmax(vmg, 0.05)
    flat = ca.vec(positions)  # x1, y1, x2, y2, ...
    hessian, gradient = ca.hessian(cost, flat)
    rows, columns = hessian.sparsity().get_triplet()  # each position's terms reach itself and its neighbours
    function = ca.Function("course_cost_position_derivatives", [positions, par, slots], [gradient, hessian.nz[:]])
    return function, np.array(rows), np.array(columns)
