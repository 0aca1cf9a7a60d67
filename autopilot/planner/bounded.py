"""The bounded polar planner: a valid plan every time, within a bound, then made better while time allows.

1. Search (`candidates`): hundreds of course sequences of a few straight legs, tacks and sides of the
   obstacles, with the shifted previous plan among them; the cheapest whose path is clear (the exact
   distance from every segment to every obstacle, not samples) is the answer from here on. Their costs
   without obstacles bound their costs with them from below, so only the few that could win are checked.
2. Improve inside that shape: projected Newton steps on the courses (positions follow from them), the
   cost's gradient and Hessian from CasADi, each course boxed to its side of the no-go zone (a tack stays a
   tack, no course enters the zone). A step is kept only when the path stays clear and the cost falls, so
   every iterate is a valid plan; it stops at an iteration cap or the deadline, whichever is first.

The cost is the IPOPT planner's (`course_cost`), so the two compare. Time comes from the caller: with no
budget only the iteration caps bound the work (a lockstep run gives the same plan every time); with one
the improvement stops when the caller's clock says so.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable

import numpy as np

from autopilot.envelope import HelmEnvelope
from autopilot.planner.candidates import Density, candidate_courses, unwrapped
from autopilot.planner.course_cost import CourseCost, rollout, stage_clearances, stage_slots
from autopilot.planner.polar_setup import CostWeights, PolarSetup, SpeedModel, polar_setup
from autopilot.planner.problem import (
    Plan,
    PlanRequest,
    capsule_table,
    clearances,
    mover_clearances,
    mover_table,
    path_clearance,
    path_clearances,
)
from autopilot.planner.step_qp import StepQP
from sailcommon.polar import Polar

__all__ = ["BoundedPlannerParams", "BoundedPlanner"]

_SHAPE_NEAR_M = 10.0
"""an obstacle a path passes within this of counts in its shape (which side of it)"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class BoundedPlannerParams(CostWeights):
    first_iterations: int = 12
    """Newton steps for a first plan (no previous one)"""
    replan_iterations: int = 4
    """Newton steps for a re-plan: it starts from the last plan, so over the re-plans of a leg the steps add
    up (as a real-time iteration scheme's do)"""
    other_shape_iterations: int = 6
    """Newton steps for the best candidate of each further shape (the other tack, the other side)"""
    switch_gain: float = 0.1
    """re-planning, another shape replaces the last plan's only when it costs this fraction less"""
    chunk: int = 16
    """candidates checked for clearance at a time, cheapest bound first"""
    first_chunk: int = 4
    """the first time, this many (the last plan, shifted, is usually the cheapest and clear)"""
    max_step_rad: float = 0.5
    """the largest change of any course in one Newton step"""
    step_clearance_m: float = 0.1
    """a step's linearised clearances aim this far beyond the valid path's floor (the exact check follows)"""
    step_band_m: float = 3.0
    """clearances within this of that aim constrain a step (farther ones cannot be reached by it)"""
    tolerance: float = 1e-4
    """the Newton steps stop when the decrease the next one promises is below this fraction of the cost"""
    shapes: int = 3
    """a first plan improves the best candidate of this many of the cheapest shapes"""


class BoundedPlanner:
    """Built once (CasADi functions, the speed curves); holds no run state, so a plan is a function of its
    arguments. Not re-entrant: the derivatives and the QP call through buffers of their own, so one plan at
    a time per instance (the vehicle plans on one worker thread)."""

    def __init__(
        self, polar: Polar, params: BoundedPlannerParams | None = None, *, envelope: HelmEnvelope | None = None
    ) -> None:
        self.params = params or BoundedPlannerParams()
        self.polar = polar
        self.model = SpeedModel(polar, envelope)
        self.cost = CourseCost(self.params)
        self._qp = StepQP(self.params.steps, 2 * self.params.steps)

    def plan(
        self,
        request: PlanRequest,
        *,
        t_s: float = 0.0,
        previous: tuple[float, Plan] | None = None,
        budget_s: float | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> Plan:
        """The best plan from here; `previous` = (its start time, the plan) is shifted to t_s and kept unless
        another shape is clearly better. budget_s: the improvement stops once the clock has run this long
        (None: iteration caps only, so the answer depends on nothing but the arguments)."""
        p = self.params
        started = clock()
        unfit = _unfit(request)
        if unfit:
            return _refusal(request, f"request refused: {unfit}", p.steps, clock() - started)
        # Planned about a heading within one turn (a heading of 1e15 rad unwrapped about itself has no digits
        # left); the courses are handed back about the caller's own heading (its cost is theirs then).
        turns = request.yaw_rad - math.remainder(request.yaw_rad, 2 * math.pi)
        request = dataclasses.replace(
            request,
            yaw_rad=math.remainder(request.yaw_rad, 2 * math.pi),
            course_ref_rad=None
            if request.course_ref_rad is None
            else math.remainder(request.course_ref_rad, 2 * math.pi),
        )
        setup = polar_setup(request, self.model, p)
        floor = self._floor(request, setup.table)
        movers = _Movers.of(request, setup)
        warm = _shifted(previous, t_s, request, setup.dt_s, p.steps)
        if warm is not None:  # the wind may have moved: what is checked must be what is improved
            warm = np.clip(warm, *_box(warm, setup, request.no_go_rad, p.steps))
        shapes: list[tuple[np.ndarray, bool, float]] = []
        checked = 0
        for density in ("coarse", "fine", "wide") if warm is not None else ("fine", "wide"):
            shapes, count = self._search(request, setup, warm, floor, movers, density=density)
            checked += count
            if shapes:
                break
        if not shapes:
            return self._fallback(request, setup, warm, started, clock, checked, movers)
        caps = [p.replan_iterations if warm is not None else p.first_iterations]
        caps += [p.other_shape_iterations] * (len(shapes) - 1)
        best: tuple[float, np.ndarray, str] | None = None
        for (courses, is_warm, candidate_cost), cap in zip(shapes, caps, strict=True):
            if best is not None:
                if budget_s is not None and clock() - started > budget_s:
                    break
                if warm is not None and candidate_cost >= best[0]:
                    break  # re-planning, another shape is improved only when it already wins as it is
            improved, value, status = self._improve(
                request, setup, courses, floor, movers, cap, budget_s, started, clock
            )
            ranked = value * (1.0 - p.switch_gain) if is_warm else value
            if best is None or ranked < best[0]:
                best = (ranked, improved, status)
        assert best is not None
        courses = best[1]
        xy = rollout(request, setup, courses)
        # Every iterate was checked; this checks the checking (a plan is never called valid untested).
        twa = setup.twa(courses)
        clear = bool(not len(setup.table) or path_clearance(xy, setup.table) >= floor)
        clear = clear and bool(np.all(twa >= request.no_go_rad - 1e-9)) and bool(np.all(np.isfinite(xy)))
        clear = clear and bool(movers.clear(xy[None])[0])
        return Plan(
            t_s=np.arange(p.steps + 1) * setup.dt_s,
            xy_m=xy,
            course_rad=courses + turns,
            success=clear and (floor > 0.0 or not len(setup.table)),
            status=best[2] if clear else "internal error: the plan kept is not clear",
            solve_s=clock() - started,
            solves=len(shapes),
            held_bins=setup.held_bins,
            envelope_relaxed=setup.envelope_relaxed,
        )

    def _floor(self, request: PlanRequest, table: np.ndarray) -> float:
        """The clearance a valid path keeps: the margin, or, when the boat is already nearer, a little less
        than it has now (a path that closes no obstacle)."""
        p = self.params
        if not len(table):
            return -math.inf
        now = float(np.min(clearances([[request.x_m, request.y_m]], table)))
        return min(p.margin_m, now - 0.05)

    def _search(
        self,
        request: PlanRequest,
        setup: PolarSetup,
        warm: np.ndarray | None,
        floor: float,
        movers: _Movers,
        *,
        density: Density,
    ) -> tuple[list[tuple[np.ndarray, bool, float]], int]:
        """The candidates to improve, best first, each with whether it is the last plan and its cost as
        ranked; and how many candidates were checked for clearance.

        Re-planning: the cheapest clear candidate alone (the last plan, unless another is switch_gain
        cheaper), found cheapest bound first. A first plan: the cheapest clear candidate of each of the
        `shapes` cheapest shapes (which side of each obstacle, which tacks): the Newton steps cannot move a
        path from one shape into another, and the best shape as sketched is not always the best improved
        (the paper's channel: round the north of it as sketched, through it once improved)."""
        p = self.params
        courses = candidate_courses(request, setup, density=density, margin_m=p.margin_m)
        if warm is not None:
            courses = np.concatenate([warm[None, :], courses])
        bound = self.cost.costs(request, setup, courses, obstacles=False)
        if warm is not None:
            bound[0] *= 1.0 - p.switch_gain
            return self._cheapest(request, setup, courses, bound, floor, movers)
        paths = rollout(request, setup, courses)
        nearest = least = None
        keep = movers.clear(paths)
        if len(setup.table):
            nearest, least = _obstacle_passes(paths, setup.table)  # (C, M) each
            clear = np.flatnonzero((np.min(least, axis=1) >= floor) & keep)
            nearest, least = nearest[clear], least[clear]
        else:
            clear = np.flatnonzero(keep)
        if not len(clear):
            return [], len(courses)
        values = self.cost.costs(request, setup, courses[clear], paths=paths[clear])
        keys = _shape_keys(courses[clear], paths[clear], nearest, least, setup)
        best: dict[tuple[int, ...], int] = {}
        for rank in np.argsort(values, kind="stable"):
            best.setdefault(keys[rank], int(rank))
        chosen = sorted(best.values(), key=lambda rank: values[rank])[: p.shapes]
        return [(courses[clear[rank]], False, float(values[rank])) for rank in chosen], len(courses)

    def _cheapest(
        self,
        request: PlanRequest,
        setup: PolarSetup,
        courses: np.ndarray,
        bound: np.ndarray,
        floor: float,
        movers: _Movers,
    ) -> tuple[list[tuple[np.ndarray, bool, float]], int]:
        """Branch and bound: clearance and the full cost for the candidates of least bound, a chunk at a
        time, until the next bound exceeds the best clear cost found (row 0 is the last plan)."""
        p = self.params
        order = np.argsort(bound, kind="stable")
        best: tuple[float, int] | None = None
        checked, begin, size = 0, 0, p.first_chunk
        while begin < len(order) and (best is None or bound[order[begin]] <= best[0]):
            chunk = order[begin : begin + size]
            begin, size = begin + size, p.chunk
            checked += len(chunk)
            paths = rollout(request, setup, courses[chunk])
            clear = movers.clear(paths)
            if len(setup.table):
                clear &= path_clearance(paths, setup.table) >= floor
            if len(movers.table) or len(setup.table):
                chunk, paths = chunk[clear], paths[clear]
            if not len(chunk):
                continue
            values = self.cost.costs(request, setup, courses[chunk], paths=paths)
            values = np.where(chunk == 0, values * (1.0 - p.switch_gain), values)
            least = int(np.argmin(values))
            if best is None or values[least] < best[0]:
                best = (float(values[least]), int(chunk[least]))
        if best is None:
            return [], checked
        return [(courses[best[1]], best[1] == 0, best[0])], checked

    def _improve(
        self,
        request: PlanRequest,
        setup: PolarSetup,
        courses: np.ndarray,
        floor: float,
        movers: _Movers,
        iterations: int,
        budget_s: float | None,
        started: float,
        clock: Callable[[], float],
    ) -> tuple[np.ndarray, float, str]:
        """Newton steps (each a QP: the courses' box, the clearances near an obstacle linearised) inside the
        shape; a step is kept when the path stays clear and the cost falls, so every iterate is valid."""
        p = self.params
        table = setup.table
        low, high = _box(courses, setup, request.no_go_rad, p.steps)
        theta = np.clip(courses, low, high)
        xy = rollout(request, setup, theta)
        near = stage_clearances(xy, table) if len(table) else None
        value = float(self.cost.costs(request, setup, theta[None, :], paths=xy[None], near=_batch(near))[0])
        status = "iteration cap"
        for _ in range(iterations):
            if budget_s is not None and clock() - started > budget_s:
                status = "deadline"
                break
            slots = stage_slots(xy, table, near)
            gradient, hessian, moves = self.cost.derivatives(request, setup, theta, xy, slots)
            rows, row_lower = _clearance_rows(xy, table, near, moves, floor + p.step_clearance_m, p.step_band_m)
            step = self._qp.step(
                hessian,
                gradient,
                np.maximum(low - theta, -p.max_step_rad),
                np.minimum(high - theta, p.max_step_rad),
                rows,
                row_lower,
            )
            if step is None:
                status = "no step"
                break
            largest = float(np.max(np.abs(step)))
            slope = float(gradient @ step)
            if -slope < p.tolerance * (1.0 + abs(value)) or largest < 1e-7:
                status = "converged"
                break
            fraction, taken = 1.0, None
            for _ in range(8):
                trial = np.clip(theta + fraction * step, low, high)
                path = rollout(request, setup, trial)
                if (not len(table) or path_clearance(path, table) >= floor) and movers.clear(path[None])[0]:
                    trial_near = stage_clearances(path, table) if len(table) else None
                    trial_value = float(
                        self.cost.costs(request, setup, trial[None, :], paths=path[None], near=_batch(trial_near))[0]
                    )
                    if trial_value < value + 1e-4 * fraction * slope:
                        taken = (trial, path, trial_near, trial_value)
                        break
                fraction *= 0.5
            if taken is None:
                status = "converged"
                break
            theta, xy, near, value = taken
        return theta, value, status

    def _fallback(
        self,
        request: PlanRequest,
        setup: PolarSetup,
        warm: np.ndarray | None,
        started: float,
        clock: Callable[[], float],
        checked: int,
        movers: _Movers,
    ) -> Plan:
        """No candidate keeps the floor (the boat inside an obstacle, or boxed in, or no way round a vessel):
        the one that keeps farthest off (the fence first: of the paths that keep its floor, the one farthest
        from the vessels), marked unsuccessful so the vehicle falls back on its own rules."""
        courses = candidate_courses(request, setup, density="wide", margin_m=self.params.margin_m)
        if warm is not None:
            courses = np.concatenate([warm[None, :], courses])
        if not len(courses) or not (len(setup.table) or len(movers.table)):
            return _refusal(request, f"no clear path among {checked} candidates", self.params.steps, clock() - started)
        paths = rollout(request, setup, courses)
        fence = (
            np.min(_obstacle_passes(paths, setup.table)[1], axis=1) if len(setup.table) else np.full(len(paths), 1e9)
        )
        if len(movers.table):
            vessels = np.min(movers.margins(paths), axis=1)
            score = np.where(fence >= self._floor(request, setup.table), vessels, fence - 1e6)
        else:
            score = fence
        farthest = int(np.argmax(score))
        # Round vessels only (the fence kept): the path that keeps farthest off them is flown, a best effort, not
        # a failure; keeping an older plan, or the baseline, which knows nothing of them, steered nearer.
        fence_kept = bool(fence[farthest] >= self._floor(request, setup.table)) if len(setup.table) else True
        vessels_only = bool(len(movers.table)) and fence_kept and bool(np.all(np.isfinite(paths[farthest])))
        status = f"no clear path among {checked} candidates"
        if vessels_only:
            short_m = -float(np.min(movers.margins(paths[farthest][None])))
            status = f"no path keeps every vessel's margin: the one farthest off ({short_m:.1f} m short)"
        return Plan(
            t_s=np.arange(self.params.steps + 1) * setup.dt_s,
            xy_m=paths[farthest],
            course_rad=courses[farthest],
            success=vessels_only,
            status=status,
            solve_s=clock() - started,
            solves=0,
        )


@dataclasses.dataclass(frozen=True, slots=True)
class _Movers:
    """The vessels within reach of this plan (mover_table rows), the plan's node times, and the clearance
    each must keep: 0 (its margin), or, when the boat is already within it, a little less than it has now
    (a path that closes none of them)."""

    table: np.ndarray
    t_s: np.ndarray
    floors: np.ndarray

    @staticmethod
    def of(request: PlanRequest, setup: PolarSetup) -> _Movers:
        t = np.arange(setup.steps + 1) * setup.dt_s
        table = mover_table(request.movers)
        if len(table):
            # Only a vessel the two could close on within the horizon constrains the plan.
            speed = np.hypot(table[:, 2], table[:, 3])
            near = np.hypot(table[:, 0] - request.x_m, table[:, 1] - request.y_m) - np.hypot(table[:, 4], table[:, 5])
            reach = setup.horizon_s * (speed + 2.0 * max(request.speed_m_s, 1.0) + table[:, 7]) + table[:, 6]
            table = table[near < reach]
        now = mover_clearances(np.array([[[request.x_m, request.y_m]] * 2]), t[:2] * 0.0, table)[0]
        return _Movers(table, t, np.minimum(0.0, now - 0.05))

    def margins(self, paths: np.ndarray) -> np.ndarray:
        """(C, T) each path's clearance from each vessel beyond the floor it must keep."""
        return mover_clearances(paths, self.t_s, self.table) - self.floors

    def clear(self, paths: np.ndarray) -> np.ndarray:
        """(C,) whether each path keeps clear of every vessel."""
        if not len(self.table):
            return np.ones(len(paths), dtype=bool)
        return np.all(self.margins(paths) >= 0.0, axis=1)


_FARTHEST_M = 1e7
"""positions beyond this from the origin are refused (10,000 km: squared, farther ones overflow and a
clearance became NaN, which dropped the obstacle)"""


def _unfit(request: PlanRequest) -> str:
    """What is wrong with the request ('' when nothing): a field that is not a finite number, a position
    beyond _FARTHEST_M, a no-go zone outside [0, 90) deg."""
    fields: list[tuple[str, object]] = [
        ("x_m", request.x_m),
        ("y_m", request.y_m),
        ("yaw_rad", request.yaw_rad),
        ("surge_m_s", request.surge_m_s),
        ("sway_m_s", request.sway_m_s),
        ("wind_xy_m_s", request.wind_xy_m_s),
        ("goal_xy_m", request.goal_xy_m),
        ("no_go_rad", request.no_go_rad),
        ("next_goal_xy_m", request.next_goal_xy_m or ()),
        ("course_ref_rad", () if request.course_ref_rad is None else request.course_ref_rad),
        ("obstacles", capsule_table(request.obstacles)),
        ("movers", mover_table(request.movers)),
    ]
    for name, value in fields:
        if not np.all(np.isfinite(np.asarray(value, dtype=float))):
            return f"{name} not finite"
    positions = ("x_m", "y_m", "goal_xy_m", "next_goal_xy_m", "obstacles", "movers")
    for name, value in fields:
        if name in positions and np.any(np.abs(np.asarray(value, dtype=float)) > _FARTHEST_M):
            return f"{name} beyond {_FARTHEST_M:.0e} m"
    if not 0.0 <= request.no_go_rad < math.pi / 2:
        return "no_go_rad outside [0, 90) deg"
    if not request.hold_limit_rad > 0.0:  # inf is the envelope off; NaN fails this too
        return "hold_limit_rad not > 0"
    return ""


def _refusal(request: PlanRequest, status: str, steps: int, solve_s: float) -> Plan:
    """An unsuccessful plan that is still finite: hold the heading from the start (where they are numbers)."""
    start = np.nan_to_num(np.array([request.x_m, request.y_m], dtype=float), nan=0.0, posinf=0.0, neginf=0.0)
    heading = request.yaw_rad if math.isfinite(request.yaw_rad) else 0.0
    return Plan(
        t_s=np.arange(steps + 1, dtype=float),
        xy_m=np.tile(start, (steps + 1, 1)),
        course_rad=np.full(steps, heading),
        success=False,
        status=status,
        solve_s=solve_s,
        solves=0,
    )


def _batch(near: np.ndarray | None) -> np.ndarray | None:
    return None if near is None else near[None]


def _clearance_rows(
    xy_m: np.ndarray, table: np.ndarray, near: np.ndarray | None, moves: np.ndarray, target_m: float, band_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """The step QP's rows: each stage's midpoint and end node (2N), its clearance from the nearest capsule
    linearised in the courses (the outward normal times the point's Jacobian), bounded below so that a
    clearance short of target_m does not shrink and one above it stops there; inactive (-inf) beyond band_m."""
    steps = len(xy_m) - 1
    rows = np.zeros((2 * steps, steps))
    lower = np.full(2 * steps, -np.inf)
    if near is None:
        return rows, lower
    points = np.concatenate([0.5 * (xy_m[:-1] + xy_m[1:]), xy_m[1:]])
    nearest = np.argmin(near, axis=1)
    clearance = near[np.arange(len(points)), nearest]
    active = np.flatnonzero(clearance < target_m + band_m)
    if not len(active):
        return rows, lower
    capsule = table[nearest[active]]
    a, b = capsule[:, 0:2], capsule[:, 2:4]
    along = b - a
    t = np.clip(np.sum((points[active] - a) * along, axis=1) / np.maximum(np.sum(along**2, axis=1), 1e-12), 0, 1)
    offset = points[active] - a - t[:, None] * along
    length = np.hypot(offset[:, 0], offset[:, 1])
    normal = offset / np.maximum(length, 1e-9)[:, None]
    # d(node k)/d(courses): rows 2(k-1), 2(k-1)+1 of moves (k = 1..N); a midpoint: the mean of its two ends
    node = moves.reshape((steps, 2, steps))
    previous = np.concatenate([np.zeros((1, 2, steps)), node[:-1]])
    jacobian = np.concatenate([0.5 * (previous + node), node])[active]  # (active, 2, N)
    rows[active] = np.einsum("ad,adn->an", normal, jacobian)
    lower[active] = np.minimum(target_m - clearance[active], 0.0)
    lower[active[length < 1e-9]] = -np.inf  # on the axis itself: no direction to keep
    return rows, lower


def _shifted(
    previous: tuple[float, Plan] | None, t_s: float, request: PlanRequest, dt_s: float, steps: int
) -> np.ndarray | None:
    """The previous plan's courses from now on, at this plan's intervals (the horizon shrinks toward the
    goal, so they differ from the last plan's): each the course the last plan held at its middle (its last
    one after its end), unwrapped about the heading. None when there is none to follow."""
    if previous is None or not previous[1].success:
        return None
    then, old = previous
    if not (np.all(np.isfinite(old.course_rad)) and np.all(np.isfinite(old.t_s)) and len(old.t_s) >= 2):
        return None  # nothing to follow
    elapsed = t_s - then
    if not (math.isfinite(elapsed) and 0.0 <= elapsed < float(old.t_s[-1])):
        return None
    middles = elapsed + (np.arange(steps) + 0.5) * dt_s
    index = np.clip(np.searchsorted(old.t_s, middles, side="right") - 1, 0, len(old.course_rad) - 1)
    return unwrapped(old.course_rad[index][None, :], request.yaw_rad)[0]


def _box(courses: np.ndarray, setup: PolarSetup, no_go_rad: float, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Each course's bounds: the stretch between two no-go zones it lies in (a course inside one is moved to
    its nearer edge first), and for the tack lock's intervals the locked side's half of it."""
    wind = setup.wind_from_rad
    window = 2 * math.pi - 2 * no_go_rad
    turns = np.floor((courses - wind - no_go_rad) / (2 * math.pi))
    low = wind + no_go_rad + 2 * math.pi * turns
    high = low + window
    beyond = courses > high  # inside the no-go zone after this window: the next window's start may be nearer
    nearer_next = beyond & (courses - high > low + 2 * math.pi - courses)
    low, high = np.where(nearer_next, low + 2 * math.pi, low), np.where(nearer_next, high + 2 * math.pi, high)
    if setup.tack_lock:
        locked = np.arange(steps) < setup.lock_steps
        middle = low + window / 2  # dead downwind: where the two sides meet
        low = np.where(locked & (setup.tack_lock < 0), middle, low)
        high = np.where(locked & (setup.tack_lock > 0), middle, high)
    return low, high


def _obstacle_passes(paths: np.ndarray, table: np.ndarray, chunk: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """For paths (C, N + 1, 2): each obstacle's nearest segment and its exact clearance from it, (C, M)
    each, a chunk of paths at a time (all the segment distances at once took gigabytes for a fence of
    hundreds of walls)."""
    nearest = np.zeros((len(paths), len(table)), dtype=int)
    least = np.zeros((len(paths), len(table)))
    for begin in range(0, len(paths), chunk):
        segments = path_clearances(paths[begin : begin + chunk], table)  # (c, N, M)
        nearest[begin : begin + chunk] = np.argmin(segments, axis=1)
        least[begin : begin + chunk] = np.min(segments, axis=1)
    return nearest, least


def _shape_keys(
    courses: np.ndarray, paths: np.ndarray, nearest: np.ndarray | None, least: np.ndarray | None, setup: PolarSetup
) -> list[tuple[int, ...]]:
    """A key per candidate that is the same for paths one could be bent into the other without crossing
    an obstacle or the no-go zone: its first side of the wind and how often it changes side (tacks and
    gybes), and for each obstacle it passes within _SHAPE_NEAR_M of, the side it leaves it on."""
    sides = np.sin(courses - setup.wind_from_rad) >= 0
    changes = np.sum(sides[:, 1:] != sides[:, :-1], axis=1)
    columns = [sides[:, 0].astype(int), changes]
    if nearest is not None and least is not None:
        start = np.take_along_axis(paths[:, :-1], nearest[..., None], axis=1)
        direction = np.take_along_axis(paths[:, 1:], nearest[..., None], axis=1) - start
        table = setup.table
        centre = 0.5 * (table[None, :, 0:2] + table[None, :, 2:4]) - start
        cross = direction[..., 0] * centre[..., 1] - direction[..., 1] * centre[..., 0]
        near = least < _SHAPE_NEAR_M
        columns.append(np.where(near, np.sign(cross), 0).astype(int))
    return [tuple(int(v) for v in row) for row in np.column_stack(columns)]
