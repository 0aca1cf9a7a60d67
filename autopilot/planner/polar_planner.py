"""The wind-aware planner: boat speed over the horizon follows the polar.

Decision variables are the course to hold over each interval and the
positions; the boat advances at the polar speed for that course's true wind
angle (a smooth B-spline of cos(TWA) and the true wind speed, so the solver
has exact derivatives and no angle wrap). Courses inside the no-go zone
(`no_go_rad`) are infeasible, so beating upwind — tacks — is what the
optimisation produces: a tack is a jump of the course across the no-go zone
between two intervals, penalised like any change of course.

Obstacles: a hard clearance `margin_m` (at the nodes and at the midpoints of
the segments, which bounds the continuous path) and a soft penalty out to
`soft_margin_m`. Cost: the distance to the goal integrated over the horizon
(the sooner the closer, the better) plus a terminal estimate of the time
still needed (distance over the best velocity made good), course changes,
and the first course's change from the present heading.

Each plan tries the previous plan shifted in time (warm start) and a few
tack patterns, and keeps the best feasible answer.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from autopilot.planner.polar_setup import (
    BEAT_MARGIN_RAD,
    DEAD_RUN_FIT_DEG,
    CostWeights,
    SpeedModel,
    beating,
    polar_function,
    polar_setup,
)
from autopilot.planner.problem import (
    Plan,
    PlanRequest,
    clearances,
    constraint_violation,
)
from autopilot.planner.steering import clear_course
from sailcommon.polar import Polar

__all__ = ["PolarPlannerParams", "PolarPlanner", "DEAD_RUN_FIT_DEG"]

_polar_function = polar_function  # the tests reach it by this name

SLOT_CAPACITIES = (0, 2)
"""solvers are built for this many obstacle slots per stage: each stage is kept clear of the obstacles
nearest to it (chosen per plan from the guess, checked against all of them after the solve)"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PolarPlannerParams(CostWeights):
    max_iterations: int = 100
    feasibility_tolerance: float = 1e-4
    """a solve stopped by the iteration bound is used when its constraints hold to this"""
    slot_rounds: int = 2
    """solves per guess at most: the second re-chooses each stage's obstacle slots from the first's path"""
    switch_gain: float = 0.1
    """re-planning, another tack pattern is tried only when its guess costs this fraction less than the plan kept"""
    explore_iterations: int = 30
    """IPOPT iterations for further guesses once a usable plan is in hand"""
    warm_mu_init: float = 1e-3
    """IPOPT's first barrier parameter for a re-plan started from the previous plan's multipliers"""
    clearance_slack_m: float = 0.25
    """a solution is accepted when its continuous path (sampled between the nodes too) keeps the margin to within
    this: the constraints hold at nodes and midpoints, which bounds the dip between them (mm for circles, up to
    ~0.2 m past a wall's end)"""


class PolarPlanner:
    def __init__(self, polar: Polar, params: PolarPlannerParams | None = None) -> None:
        self.params = params or PolarPlannerParams()
        self.polar = polar
        self.model = SpeedModel(polar)
        self._speed_of = self.model.spline
        self._solvers: dict[int, _Solvers] = {}
        self._solver_for(0)

    def _solver_for(self, count: int) -> tuple[int, _Solvers]:
        """The solver with obstacle slots for `count` obstacles (at most the largest capacity), built once."""
        capacity = next((c for c in SLOT_CAPACITIES if c >= count), SLOT_CAPACITIES[-1])
        if capacity not in self._solvers:
            self._solvers[capacity] = self._build(capacity)
        return capacity, self._solvers[capacity]

    def build_all(self) -> None:
        """Build every solver now (a vehicle does so at start, so the first fence does not wait for it)."""
        for capacity in SLOT_CAPACITIES:
            self._solver_for(capacity)

    def _build(self, capacity: int) -> _Solvers:
        p = self.params
        speed_of = self._speed_of
        n = p.steps
        dt = ca.SX.sym("dt")  # the interval: the horizon shrinks as the goal comes within reach
        course = ca.SX.sym("course", n)
        xy = ca.SX.sym("xy", 2, n + 1)
        start = ca.SX.sym("start", 3)  # x, y, heading
        wind = ca.SX.sym("wind", 2)  # wind_from (rad), tws
        goal = ca.SX.sym("goal", 2)
        next_leg = ca.SX.sym("next_leg", 2)  # the course onto the next leg at the goal, and 1 if it counts (else 0)
        vmg = ca.SX.sym("vmg")  # best speed made good toward the goal (beating: to windward), for the terminal cost
        beat_cos = ca.SX.sym("beat_cos")  # beating: cos of the best-VMG angle off the wind; else 0

        def distance_equivalent(point):
            """The distance to the goal, or, beating, what the time still needed makes of it at `vmg`: inside
            the laylines only the windward part counts (two boards of any split take the same time), beyond
            them the way is longer. So a plan is not drawn back to the rhumb line by needless tacks."""
            offset = goal - point
            distance = ca.sqrt(ca.sumsqr(offset) + 1e-6)
            windward = offset[0] * ca.cos(wind[0]) + offset[1] * ca.sin(wind[0])
            # max(windward, distance * beat_cos), smoothed over about a metre so IPOPT sees a smooth cost
            beyond = distance * beat_cos
            smooth_max = 0.5 * (windward + beyond + ca.sqrt((windward - beyond) ** 2 + 1.0))
            return ca.if_else(beat_cos > 0, smooth_max, distance)

        tack_lock = ca.SX.sym("tack_lock")  # +1/-1: stay on this side of the wind for the first intervals; 0: free
        lock_steps = ca.SX.sym("lock_steps")
        # Per stage k, `capacity` capsules (ax, ay, bx, by, radius) that its midpoint and end node keep clear of.
        slots = ca.SX.sym("slots", 5, capacity * n)
        constraints, lower, upper = [xy[:, 0] - start[:2]], [0.0, 0.0], [0.0, 0.0]
        cost = p.w_first_turn * (course[0] - start[2]) ** 2
        no_go_rows = []  # their bound is the request's no-go zone, set per plan (the NLP is the same)
        for k in range(n):
            cos_twa = ca.cos(course[k] - wind[0])
            # >= 0: the spline rings next to the table's stalled (zero) courses
            speed = ca.fmax(speed_of(ca.vertcat(ca.fmin(ca.fmax(cos_twa, -1.0), 1.0), wind[1])), 0.0)
            step = dt * speed * ca.vertcat(ca.cos(course[k]), ca.sin(course[k]))
            constraints.append(xy[:, k + 1] - xy[:, k] - step)
            lower += [0.0, 0.0]
            upper += [0.0, 0.0]
            constraints.append(cos_twa)  # outside the no-go zone
            no_go_rows.append(len(lower))
            lower.append(-ca.inf)
            upper.append(0.0)
            locked = ca.if_else(k < lock_steps, tack_lock, 0.0)
            constraints.append(locked * ca.sin(course[k] - wind[0]))
            lower.append(0.0)
            upper.append(ca.inf)
            cost += p.w_distance * dt * distance_equivalent(xy[:, k + 1])
            if k > 0:
                cost += p.w_turn * (course[k] - course[k - 1]) ** 2
            midpoint = 0.5 * (xy[:, k] + xy[:, k + 1])
            for j in range(capacity):
                capsule = slots[:, k * capacity + j]
                for point in (midpoint, xy[:, k + 1]):
                    d2 = _squared_distance_to_segment(point, capsule[0:2], capsule[2:4])
                    constraints.append(d2 - (capsule[4] + p.margin_m) ** 2)
                    lower.append(0.0)
                    upper.append(ca.inf)
                    soft = capsule[4] + p.soft_margin_m
                    cost += p.w_soft_obstacle * ca.fmax(0.0, soft - ca.sqrt(d2 + 1e-6)) ** 2
        cost += p.w_terminal * distance_equivalent(xy[:, n]) / ca.fmax(vmg, 0.05) * p.w_distance
        # The next waypoint in view: the turn at the goal is charged like a course change within the plan
        # (2 (1 - cos d) ~ d^2 for small turns, bounded for a tack), so the approach sets up the next leg.
        cost += next_leg[1] * p.w_next_leg * p.w_turn * 2.0 * (1.0 - ca.cos(course[n - 1] - next_leg[0]))
        nlp = {
            "x": ca.vertcat(course, ca.vec(xy)),
            "p": ca.vertcat(start, wind, goal, next_leg, vmg, beat_cos, dt, tack_lock, lock_steps, ca.vec(slots)),
            "f": cost,
            "g": ca.vertcat(*constraints),
        }
        options: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.sb": "yes",
            "ipopt.max_iter": p.max_iterations,
            "ipopt.tol": 1e-4,
            "ipopt.acceptable_tol": 1e-2,
            "ipopt.acceptable_iter": 5,
        }
        # A re-plan starts from the shifted previous solution and its multipliers: told to trust them (a small
        # barrier parameter, no push away from active bounds) IPOPT needs ~4 iterations instead of ~11.
        warm_options = {
            **options,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": p.warm_mu_init,
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_slack_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
        }
        explore_options = {**options, "ipopt.max_iter": p.explore_iterations}
        return _Solvers(
            cold=ca.nlpsol(f"polar_planner_{capacity}", "ipopt", nlp, options),
            explore=ca.nlpsol(f"polar_planner_explore_{capacity}", "ipopt", nlp, explore_options),
            warm=ca.nlpsol(f"polar_planner_warm_{capacity}", "ipopt", nlp, warm_options),
            objective=ca.Function(f"polar_cost_{capacity}", [nlp["x"], nlp["p"]], [cost]),
            lbg=np.array(lower, dtype=float),
            ubg=np.array(upper, dtype=float),
            no_go_rows=np.array(no_go_rows, dtype=int),
        )

    # -- guesses ---------------------------------------------------------------------------------

    @staticmethod
    def _rollout(request: PlanRequest, courses: np.ndarray, speed: Callable, dt: float) -> np.ndarray:
        start = np.array([request.x_m, request.y_m])
        steps = dt * speed(courses)[:, None] * np.stack([np.cos(courses), np.sin(courses)], axis=1)
        return np.vstack([start, start + np.cumsum(steps, axis=0)])

    def _guesses(
        self, request: PlanRequest, wind_from: float, speed: Callable, dt: float, table: np.ndarray
    ) -> tuple[list[np.ndarray], bool]:
        """Initial courses, and whether the goal is upwind (beating). Upwind: for each tack, sail it to
        the layline, then tack onto the other (the classic two-leg beat); the solver moves the tack."""
        p = self.params
        n = p.steps
        goal = np.array(request.goal_xy_m)
        bearing = math.atan2(goal[1] - request.y_m, goal[0] - request.x_m)
        unwrap = lambda angle: request.yaw_rad + math.remainder(angle - request.yaw_rad, 2 * math.pi)  # noqa: E731
        close = request.no_go_rad + BEAT_MARGIN_RAD
        if not beating(request, wind_from):
            guesses = [np.full(n, unwrap(bearing))]
            for side in (1, -1) if len(table) else ():  # the straight line may cross one: around either side
                steered = np.array([unwrap(c) for c in self._steered(request, table, wind_from, speed, dt, side)])
                if not any(np.allclose(steered, g) for g in guesses):
                    guesses.append(steered)
            return guesses, False
        guesses = []
        step_of = lambda course: dt * float(speed(course)) * np.array([math.cos(course), math.sin(course)])  # noqa: E731
        near = lambda point: len(table) and float(np.min(clearances(point[None, :], table))) < p.margin_m + 2.0  # noqa: E731
        for first in (1, -1):  # +1: courses counter-clockwise of the wind
            courses, position, side = [], np.array([request.x_m, request.y_m]), first
            for _ in range(n):
                to_goal = goal - position
                goal_twa = math.remainder(math.atan2(to_goal[1], to_goal[0]) - wind_from, 2 * math.pi)
                if goal_twa * side < 0 and abs(goal_twa) >= close:
                    side = -side  # on the layline: the other tack fetches the goal
                elif near(position + step_of(unwrap(wind_from + side * close))) and not near(
                    position + step_of(unwrap(wind_from - side * close))
                ):
                    side = -side  # a fence or an obstacle ahead: tack before it (short tacks up a channel)
                course = unwrap(wind_from + side * close)
                courses.append(course)
                position = position + step_of(course)
            guesses.append(np.array(courses))
        return guesses, True

    def _steered(
        self, request: PlanRequest, table: np.ndarray, wind_from: float, speed: Callable, dt: float, side: int
    ) -> list[float]:
        """Courses of a roll-out that steers for the goal and, when an obstacle lies ahead, takes the nearest
        clear course turning to `side` first (held while it stays clear): a path around the obstacles."""
        p = self.params
        goal = np.array(request.goal_xy_m)
        position, held, courses = np.array([request.x_m, request.y_m]), None, []
        for _ in range(p.steps):
            bearing = math.atan2(goal[1] - position[1], goal[0] - position[0])
            step_m = dt * float(speed(bearing))
            course = clear_course(
                table,
                position_xy_m=position,
                course_rad=bearing,
                wind_from_rad=wind_from,
                no_go_rad=request.no_go_rad,
                margin_m=p.margin_m + 1.0,
                lookahead_m=max(10.0, 4.0 * step_m),
                held_course_rad=held,
                side=side,
            )
            course = bearing if course is None else course
            held = None if course == bearing else course
            courses.append(course)
            position = position + dt * float(speed(course)) * np.array([math.cos(course), math.sin(course)])
        return courses

    # -- solving -------------------------------------------------------------------------------------

    def plan(
        self,
        request: PlanRequest,
        *,
        t_s: float = 0.0,
        previous: tuple[float, Plan] | None = None,
        budget_s: float | None = None,
    ) -> Plan:
        """The best plan from here; `previous` = (its start time, the plan) warm-starts it, shifted to t_s.
        A function of its arguments: the solvers it keeps are built once and hold no run state.

        budget_s: in real time, no further guess is tried once this much wall time is spent (the
        answer then depends on the machine's speed, so lockstep runs pass None: iteration bounds only)."""
        p = self.params
        start = time.perf_counter()  # the whole answer is timed: guesses and roll-outs too, not only the solves
        setup = polar_setup(request, self.model, p)
        wind_from, dt, table, speed = setup.wind_from_rad, setup.dt_s, setup.table, setup.speed
        capacity, solvers = self._solver_for(len(table))
        solvers = solvers.for_no_go(request.no_go_rad)
        parameters = setup.parameters(request)
        candidates, is_beat = self._guesses(request, wind_from, speed, dt, table)
        warm: np.ndarray | None = None
        warm_duals = None
        if previous is not None and previous[1].success:
            then, old = previous
            shift = int(round((t_s - then) / (old.t_s[1] - old.t_s[0])))
            if 0 <= shift < p.steps:
                if old.duals is not None and old.duals[0] == capacity:
                    warm_duals = _shifted_duals(old.duals[1], shift, p.steps)
                shifted = np.concatenate([old.course_rad[shift:], np.full(shift, old.course_rad[-1])])
                shifted = shifted + (
                    request.yaw_rad + math.remainder(shifted[0] - request.yaw_rad, 2 * math.pi) - shifted[0]
                )
                warm = shifted
        best, best_is_warm, solves = None, False, 0
        guesses = ([warm] if warm is not None else []) + candidates
        x0s = [self._initial(request, courses, speed, dt) for courses in guesses]
        if is_beat:
            # Every tack pattern is a basin of its own (no local solver moves a course across the no-go
            # zone). Solve the warm plan, or else the most promising pattern, then only those whose guess
            # already costs less than the best solution so far.
            guess_costs = [
                float(solvers.objective(x0, np.concatenate([parameters, _slots(_xy_of(x0, p.steps), table, capacity)])))
                for x0 in x0s
            ]
            order = list(range(len(guesses))) if warm is not None else list(np.argsort(guess_costs))
        else:
            order = list(range(len(guesses)))
        for rank, index in enumerate(order):
            courses = guesses[index]
            if rank > 0 and budget_s is not None and time.perf_counter() - start > budget_s:
                break  # at least one guess is always solved
            if (
                is_beat
                and best is not None
                and guess_costs[index] >= best[0] * (1.0 - (p.switch_gain if best_is_warm else 0.0))
            ):
                continue  # re-planning, another tack pattern must promise a clear gain (no dithering)
            solves += 1
            ok, value, solution, status, duals = self._solve(
                solvers,
                x0s[index],
                parameters,
                table,
                capacity,
                duals=warm_duals if courses is warm else None,
                explore=best is not None,
            )
            if ok and (best is None or value < best[0]):
                best = (value, solution, status, duals)
                best_is_warm = courses is warm
            if is_beat or not ok:
                continue  # a failure: try the next guess
            if courses is not warm or _same_side(courses, candidates[0], wind_from):
                break  # off the wind, the first success settles it (the warm plan, unless the direct course
                # lies on the other side of the wind, a basin the solver cannot reach from it)
        elapsed = time.perf_counter() - start
        if best is None:
            return Plan(
                t_s=np.arange(p.steps + 1) * dt,
                xy_m=np.zeros((p.steps + 1, 2)),
                course_rad=np.full(p.steps, request.yaw_rad),
                success=False,
                status="infeasible",
                solve_s=elapsed,
                solves=solves,
            )
        solution = best[1]
        return Plan(
            t_s=np.arange(p.steps + 1) * dt,
            xy_m=_xy_of(solution, p.steps),
            course_rad=solution[: p.steps].copy(),
            success=True,
            status=best[2],
            solve_s=elapsed,
            solves=solves,
            duals=(capacity, best[3]),
        )

    def _initial(self, request: PlanRequest, courses: np.ndarray, speed: Callable, dt: float) -> np.ndarray:
        return np.concatenate([courses, self._rollout(request, courses, speed, dt).T.ravel(order="F")])

    def _solve(
        self,
        solvers: _Solvers,
        x0: np.ndarray,
        parameters: np.ndarray,
        table: np.ndarray,
        capacity: int,
        *,
        duals: np.ndarray | None,
        explore: bool,
    ) -> tuple[bool, float, np.ndarray, str, np.ndarray]:
        """One guess: (usable, cost, solution, status, constraint multipliers). With `duals` (a re-plan) the
        warm-start solver goes first; should it fail, the guess is solved the ordinary way. explore: a usable
        plan is already in hand, so this guess gets the tighter iteration bound."""
        ordinary = solvers.explore if explore else solvers.cold
        if duals is None:
            return self._solve_rounds(solvers, x0, parameters, table, capacity, None, ordinary)
        answer = self._solve_rounds(solvers, x0, parameters, table, capacity, duals, solvers.cold)
        slots = _slots(_xy_of(x0, self.params.steps), table, capacity)
        guess_cost = float(solvers.objective(x0, np.concatenate([parameters, slots])))
        if answer[0] and answer[1] <= guess_cost + 1e-3 * abs(guess_cost):
            return answer
        # Trusting the shifted multipliers can end on a stationary point that costs more than its own guess
        # (measured on a long beat: the straight board came back with a loop round through the stern onto the
        # same board, kept re-plan after re-plan until sailed): then solve the guess the ordinary way too.
        again = self._solve_rounds(solvers, x0, parameters, table, capacity, None, ordinary)
        return answer if answer[0] and (not again[0] or answer[1] <= again[1]) else again

    def _solve_rounds(
        self,
        solvers: _Solvers,
        x0: np.ndarray,
        parameters: np.ndarray,
        table: np.ndarray,
        capacity: int,
        duals: np.ndarray | None,
        ordinary: ca.Function,
    ) -> tuple[bool, float, np.ndarray, str, np.ndarray]:
        """Each stage's obstacle slots come from where the guess, then the last solution, goes; a solution is
        usable only when its continuous path clears every obstacle, not only the ones in its slots."""
        p = self.params
        lbg, ubg = solvers.lbg, solvers.ubg
        for round_ in range(p.slot_rounds):
            slots = _slots(_xy_of(x0, p.steps), table, capacity)
            arguments = dict(x0=x0, p=np.concatenate([parameters, slots]), lbg=lbg, ubg=ubg)
            solver = ordinary
            if round_ == 0 and duals is not None:  # re-slotted rows no longer match the old multipliers
                solver = solvers.warm
                arguments.update(lam_g0=duals, lam_x0=np.zeros(x0.size))
            result = solver(**arguments)
            stats = solver.stats()
            ok = (
                stats["success"]
                or stats["return_status"] == "Solved_To_Acceptable_Level"
                or (
                    stats["return_status"] == "Maximum_Iterations_Exceeded"
                    and constraint_violation(np.array(result["g"]).ravel(), lbg, ubg) < p.feasibility_tolerance
                )
            )
            x0 = np.array(result["x"]).ravel()
            clear = len(table) <= capacity or (
                _continuous_clearance(_xy_of(x0, p.steps), table) >= p.margin_m - p.clearance_slack_m
            )
            if not ok or clear:
                break
        return ok and clear, float(result["f"]), x0, stats["return_status"], np.array(result["lam_g"]).ravel()


@dataclasses.dataclass(frozen=True, slots=True)
class _Solvers:
    """One NLP (for a number of obstacle slots), built once."""

    cold: ca.Function
    explore: ca.Function
    """the same NLP with a tighter iteration bound: further guesses once a usable plan is in hand"""
    warm: ca.Function
    """the same NLP, started from given multipliers (re-plans)"""
    objective: ca.Function
    lbg: np.ndarray
    ubg: np.ndarray
    no_go_rows: np.ndarray
    """rows of `ubg` that bound cos(TWA): the no-go zone"""

    def for_no_go(self, no_go_rad: float) -> _Solvers:
        ubg = self.ubg.copy()
        ubg[self.no_go_rows] = math.cos(no_go_rad)
        return dataclasses.replace(self, ubg=ubg)


def _shifted_duals(duals: np.ndarray, shift: int, steps: int) -> np.ndarray:
    """The previous plan's constraint multipliers moved `shift` stages earlier, as its courses are: the two
    start rows, then one block of rows per stage; the stages shifted in start with none (inactive)."""
    stages = duals[2:].reshape((steps, -1))
    moved = np.vstack([stages[shift:], np.zeros((shift, stages.shape[1]))])
    return np.concatenate([duals[:2], moved.ravel()])


def _xy_of(x: np.ndarray, steps: int) -> np.ndarray:
    return x[steps:].reshape((2, steps + 1), order="F").T


def _squared_distance_to_segment(point, a, b):
    along = b - a
    t = ca.fmin(ca.fmax(ca.dot(point - a, along) / (ca.sumsqr(along) + 1e-9), 0.0), 1.0)
    return ca.sumsqr(point - a - t * along)


_FAR_SLOT = np.array([1e5, 1e5, 1e5, 1e5, 0.0])  # an unused slot: a point far away


def _slots(xy: np.ndarray, table: np.ndarray, capacity: int) -> np.ndarray:
    """For each stage, the `capacity` capsules nearest its midpoint or end node, as solver parameters."""
    steps = len(xy) - 1
    chosen = np.tile(_FAR_SLOT, (steps, capacity, 1))
    if capacity and len(table):
        points = np.concatenate([0.5 * (xy[:-1] + xy[1:]), xy[1:]])
        nearest = np.minimum(*np.split(clearances(points, table), 2))  # (steps, M)
        order = np.argsort(nearest, axis=1)[:, :capacity]
        chosen[:, : order.shape[1]] = table[order]
    return chosen.reshape((steps * capacity, 5)).T.ravel(order="F")


def _continuous_clearance(xy: np.ndarray, table: np.ndarray, samples_per_segment: int = 4) -> float:
    fractions = np.linspace(0.0, 1.0, samples_per_segment, endpoint=False)
    points = xy[:-1, None, :] * (1 - fractions[None, :, None]) + xy[1:, None, :] * fractions[None, :, None]
    return float(np.min(clearances(np.concatenate([points.reshape(-1, 2), xy[-1:]]), table)))


def _same_side(a: np.ndarray, b: np.ndarray, wind_from: float) -> bool:
    """Both first courses on the same side of the wind: the solver can move one into the other."""
    return math.sin(a[0] - wind_from) * math.sin(b[0] - wind_from) > 0
