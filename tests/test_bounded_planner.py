"""The bounded polar planner: every answer valid, the work bounded by iteration caps (or the caller's
clock), the cost and its derivatives against second methods, the exact path clearance against dense
sampling, and the multi-start IPOPT plan as the quality reference.

(What a polar plan must be, whichever planner makes it, is in tests/test_planners.py, which runs both.)
"""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_planners import request as planner_request

from autopilot.params import VehicleParams
from autopilot.planner.bounded import BoundedPlanner
from autopilot.planner.candidates import candidate_courses
from autopilot.planner.course_cost import rollout, stage_slots
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.planner.polar_setup import polar_setup
from autopilot.planner.problem import (
    CircleObstacle,
    PlanRequest,
    WallObstacle,
    capsule_table,
    clearance_along_table,
    path_clearance,
    path_clearances,
)
from autopilot.polar import reference_polar

NO_GO_RAD = VehicleParams().nav_no_go_rad
POLAR = reference_polar()


@pytest.fixture(scope="module")
def planner():
    return BoundedPlanner(POLAR)


def case(*, speed=0.6, **fields) -> PlanRequest:
    return planner_request(speed=speed, **fields)


PAPER_FIVE = [
    case(wind_deg=45.0),
    case(wind_deg=-45.0),
    case(wind_deg=-135.0, goal=(40.0, 40.0)),
    case(obstacles=(CircleObstacle(60.0, 30.0, 5.0),)),
    case(obstacles=(CircleObstacle(60.0, 30.0, 10.0), CircleObstacle(60.0, 6.0, 8.0))),
]


def assert_valid(plan, request, planner):
    """A plan the vehicle can fly: finite, clear of every obstacle by the margin along the continuous path
    (or, starting nearer, never nearer than it starts), no course inside the no-go zone."""
    assert plan.success, plan.status
    assert np.all(np.isfinite(plan.course_rad)) and np.all(np.isfinite(plan.xy_m))
    wind_from = math.atan2(request.wind_xy_m_s[1], request.wind_xy_m_s[0]) + math.pi
    twa = np.abs(np.remainder(plan.course_rad - wind_from + math.pi, 2 * math.pi) - math.pi)
    assert np.all(twa >= request.no_go_rad - 1e-9)
    np.testing.assert_allclose(plan.xy_m[0], (request.x_m, request.y_m), atol=1e-9)
    if request.obstacles:
        table = capsule_table(request.obstacles)
        start = float(np.min(path_clearances(np.array([[request.x_m, request.y_m]] * 2), table)))
        floor = min(planner.params.margin_m, start - 0.05)
        assert path_clearance(plan.xy_m, table) >= floor - 1e-9


# -- the exact clearance ------------------------------------------------------------------------------


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(min_value=0, max_value=2**31 - 1))
def test_the_exact_path_clearance_is_the_dense_sampled_one(seed):
    """Second method: sampling each segment 4000 times. The exact one is never larger and within the
    sampling's own error (the spacing; a crossing wall is found at 0 either way)."""
    rng = np.random.default_rng(seed)
    obstacles = [CircleObstacle(*rng.uniform(-20, 20, 2), rng.uniform(0, 5)) for _ in range(3)]
    obstacles += [WallObstacle(*rng.uniform(-20, 20, 4)) for _ in range(3)]
    table = capsule_table(tuple(obstacles))
    xy = np.cumsum(rng.uniform(-8, 8, (6, 2)), axis=0)
    exact = path_clearance(xy, table)
    dense = clearance_along_table(xy, table, samples_per_segment=4000)
    longest = float(np.max(np.hypot(*np.diff(xy, axis=0).T)))
    assert exact <= dense + 1e-9
    assert dense - exact <= longest / 4000 + 1e-9


def test_a_segment_through_a_wall_has_no_clearance_from_it():
    table = capsule_table((WallObstacle(0.0, -5.0, 0.0, 5.0), CircleObstacle(10.0, 0.0, 2.0)))
    through = np.array([[-3.0, 1.0], [3.0, -1.0]])
    np.testing.assert_allclose(path_clearances(through, table), [[0.0, math.hypot(7.0, 1.0) - 2.0]], atol=1e-12)
    # Several paths at once give each path's own figure.
    both = np.stack([through, through + np.array([0.0, 20.0])])  # the second passes 14 m by the wall's end
    np.testing.assert_allclose(path_clearance(both, table), [0.0, math.hypot(3.0, 14.0)], atol=1e-9)


# -- the cost and its derivatives ---------------------------------------------------------------------


@pytest.mark.parametrize("index", range(5))
def test_the_course_cost_is_the_ipopt_planners_objective(planner, index):
    """Second method: the IPOPT planner's NLP objective, at the same courses and the positions they roll
    out to, with the same slots. (The soft penalty's square root has 1e-6 under it in the NLP.)"""
    request = PAPER_FIVE[index]
    ipopt = PolarPlanner(POLAR)
    setup = polar_setup(request, planner.model, planner.params)
    courses = planner.plan(request).course_rad
    xy = rollout(request, setup, courses)
    capacity, solvers = ipopt._solver_for(len(setup.table))
    from autopilot.planner.polar_planner import _slots

    x = np.concatenate([courses, xy.T.ravel(order="F")])
    theirs = float(solvers.objective(x, np.concatenate([setup.parameters(request), _slots(xy, setup.table, capacity)])))
    ours = float(planner.cost.costs(request, setup, courses[None, :])[0])
    assert ours == pytest.approx(theirs, rel=1e-5)


@pytest.mark.parametrize("index", range(5))
def test_the_gradient_and_hessian_match_finite_differences(planner, index):
    """Second method: central differences of the cost (gradient) and of the gradient (Hessian). The speed
    curve is linear between samples 0.5 deg apart and its slopes are central differences, hence the
    tolerances."""
    request = PAPER_FIVE[index]
    setup = polar_setup(request, planner.model, planner.params)
    courses = planner.plan(request).course_rad + 0.05 * np.sin(np.arange(planner.params.steps))
    xy = rollout(request, setup, courses)
    slots = stage_slots(xy, setup.table)
    gradient, hessian, moves = (a.copy() for a in planner.cost.derivatives(request, setup, courses, xy, slots))

    def cost(c):
        return float(planner.cost.costs(request, setup, c[None, :])[0])

    def grad(c):
        return planner.cost.derivatives(request, setup, c, rollout(request, setup, c), slots)[0].copy()

    eye = np.eye(len(courses))
    numeric = np.array([(cost(courses + 1e-6 * e) - cost(courses - 1e-6 * e)) / 2e-6 for e in eye])
    assert np.linalg.norm(gradient - numeric) <= 0.02 * np.linalg.norm(numeric)
    numeric_hessian = np.array([(grad(courses + 1e-4 * e) - grad(courses - 1e-4 * e)) / 2e-4 for e in eye])
    assert np.max(np.abs(hessian - numeric_hessian)) <= 0.05 * np.max(np.abs(numeric_hessian))
    np.testing.assert_allclose(hessian, hessian.T, atol=1e-9)
    # The positions' Jacobian: a course's change moves every later position.
    step = 1e-6 * eye[7]
    moved = (rollout(request, setup, courses + step) - rollout(request, setup, courses - step))[1:] / 2e-6
    np.testing.assert_allclose(moves[:, 7], moved.ravel(), rtol=5e-3, atol=1e-6)  # the slope: central differences


# -- validity, always ---------------------------------------------------------------------------------


@settings(max_examples=100, deadline=None, derandomize=True)
@given(
    seed=st.integers(min_value=0, max_value=2**31 - 1),
    wind_deg=st.floats(-180, 180),
    tws=st.floats(0.5, 14.0),
    yaw_deg=st.floats(-180, 180),
    speed=st.floats(0.0, 1.5),
)
def test_every_answer_is_a_valid_plan(planner, seed, wind_deg, tws, yaw_deg, speed):
    """Any wind, heading and speed; a goal 10-150 m away; 0-12 circles and walls up to 30 m long that do
    not cross, none within 4 m of the start or the goal: the plan is valid, first plan and re-plan.
    (Crossing walls can box the start in, where no plan keeps the margin: the IPOPT planner fails there
    too. Should the bounded planner fail, the IPOPT planner must fail as well.)"""
    rng = np.random.default_rng(seed)
    distance, bearing = rng.uniform(10, 150), rng.uniform(-math.pi, math.pi)
    goal = (distance * math.cos(bearing), distance * math.sin(bearing))
    obstacles: list = []
    for _ in range(int(rng.integers(0, 13))):
        if rng.uniform() < 0.7:
            obstacle = CircleObstacle(*rng.uniform(-60, 60, 2), rng.uniform(1, 10))
        else:
            a = rng.uniform(-60, 60, 2)
            obstacle = WallObstacle(*a, *(a + rng.uniform(-30, 30, 2)))
        ends = np.array([[0.0, 0.0], goal])
        near = path_clearance(np.array([ends[0], ends[0]]), capsule_table((obstacle,))) < 4.0 or (
            path_clearance(np.array([ends[1], ends[1]]), capsule_table((obstacle,))) < 4.0
        )
        walls = [o for o in obstacles if isinstance(o, WallObstacle)]
        crosses = isinstance(obstacle, WallObstacle) and any(
            path_clearance(np.array([[w.ax_m, w.ay_m], [w.bx_m, w.by_m]]), capsule_table((obstacle,))) <= 0.0
            for w in walls
        )
        if not near and not crosses:
            obstacles.append(obstacle)
    request = case(wind_deg=wind_deg, tws=tws, yaw_deg=yaw_deg, speed=speed, goal=goal, obstacles=obstacles)
    first = planner.plan(request)
    if not first.success:
        assert not PolarPlanner(POLAR).plan(request).success, first.status
        return
    assert_valid(first, request, planner)
    x, y = first.xy_m[3]
    later = dataclasses.replace(request, x_m=float(x) + 0.3, y_m=float(y) - 0.2, yaw_rad=float(first.course_rad[2]))
    again = planner.plan(later, t_s=3 * float(first.t_s[1]), previous=(0.0, first))
    if path_clearance(np.array([[later.x_m, later.y_m]] * 2), capsule_table(later.obstacles)) > 0.0:
        if not again.success:
            assert not PolarPlanner(POLAR).plan(later).success, again.status
            return
        assert_valid(again, later, planner)


def test_a_start_inside_the_margin_gets_a_plan_that_closes_nothing(planner):
    """1 m from a circle (the margin is 2 m): still an answer, never nearer than it starts."""
    request = case(start=(0.0, 0.0), wind_deg=-90.0, goal=(60.0, 0.0), obstacles=(CircleObstacle(0.0, 4.0, 3.0),))
    plan = planner.plan(request)
    assert_valid(plan, request, planner)


@pytest.mark.parametrize(
    "field, value",
    [("x_m", math.nan), ("yaw_rad", math.inf), ("wind_xy_m_s", (math.nan, 1.0)), ("goal_xy_m", (math.inf, 0.0))],
)
def test_a_request_that_is_not_finite_is_refused_not_answered(planner, field, value):
    plan = planner.plan(dataclasses.replace(case(), **{field: value}))
    assert not plan.success and "finite" in plan.status
    assert np.all(np.isfinite(plan.course_rad)) and np.all(np.isfinite(plan.xy_m))


def test_a_far_goal_and_no_wind_still_give_a_plan_and_absurd_distances_are_refused(planner):
    far = planner.plan(case(goal=(1e6, -1e6)))
    assert far.success and np.all(np.isfinite(far.xy_m))
    calm = planner.plan(case(tws=0.0))
    assert np.all(np.isfinite(calm.course_rad))
    # Beyond 1e7 m a squared distance overflows and a NaN clearance dropped the wall: a plan went through it.
    wall = planner.plan(case(goal=(0.0, 100.0), obstacles=(WallObstacle(-1e200, 30.0, 1e200, 30.0),)))
    assert not wall.success and "beyond" in wall.status
    assert "beyond" in planner.plan(case(goal=(1e9, 0.0))).status


def test_a_slow_boat_a_few_metres_from_a_goal_across_the_wind_gets_a_plan(planner):
    """The tack lock over a horizon of 10 s: every candidate changed side within it and all were dropped
    (an exception in the vehicle; a hostile review found it in 11 of 250 random worlds). Now the locked
    intervals are held on the boat's side."""
    request = dataclasses.replace(
        case(speed=0.05, goal=(-6.0, 0.0)), wind_xy_m_s=(0.0, -5.0), yaw_rad=0.0, surge_m_s=0.05
    )
    plan = planner.plan(request)
    assert_valid(plan, request, planner)
    setup = polar_setup(request, planner.model, planner.params)
    assert setup.tack_lock != 0.0 and setup.lock_steps >= planner.params.steps - 2
    # A tack under way with the goal on the side it is leaving: finished all the same.
    under_way = dataclasses.replace(
        case(speed=0.9, goal=(5.0, 0.0)),
        wind_xy_m_s=(0.0, -5.0),
        yaw_rad=math.radians(80.0),
        course_ref_rad=math.radians(100.0),
    )
    assert_valid(planner.plan(under_way), under_way, planner)


@pytest.mark.parametrize("no_go_deg", [0.0, 60.0, 89.8, 89.99])
def test_any_no_go_angle_the_parameter_allows_gives_an_answer(planner, no_go_deg):
    request = dataclasses.replace(case(wind_deg=-90.0, goal=(10.0, 80.0)), no_go_rad=math.radians(no_go_deg))
    plan = planner.plan(request)
    assert np.all(np.isfinite(plan.course_rad))
    if plan.success:
        assert_valid(plan, request, planner)


def test_a_boat_inside_a_huge_circle_or_a_broken_previous_plan_ends_nothing(planner):
    inside = planner.plan(case(obstacles=(CircleObstacle(0.0, 0.0, 1e6),)))
    assert not inside.success and np.all(np.isfinite(inside.course_rad))
    request = PAPER_FIVE[3]
    first = planner.plan(request)
    broken = dataclasses.replace(first, course_rad=np.full_like(first.course_rad, math.nan))
    again = planner.plan(request, t_s=1.0, previous=(0.0, broken))
    assert_valid(again, request, planner)
    assert_valid(planner.plan(request, t_s=math.nan, previous=(0.0, first)), request, planner)


@pytest.mark.parametrize("turns", [1e7, 1e15])
def test_a_heading_of_many_turns_keeps_out_of_the_no_go_zone(planner, turns):
    """Unwrapped about a heading of 1e15 rad a plan had lost its digits (TWA 2.4 deg inside the zone). It
    is planned about the heading within one turn and handed back about the caller's: to the resolution of
    a float that large (1e15 rad: 0.125 rad; 1e7: 2e-9)."""
    heading = 2 * math.pi * math.floor(turns / (2 * math.pi)) + 0.3
    request = dataclasses.replace(case(wind_deg=-90.0, goal=(10.0, 80.0)), yaw_rad=heading)
    plan = planner.plan(request)
    assert plan.success
    within_a_turn = dataclasses.replace(request, yaw_rad=0.3)
    resolution = np.spacing(heading)
    np.testing.assert_allclose(
        plan.course_rad - (heading - 0.3), planner.plan(within_a_turn).course_rad, atol=resolution
    )


def test_the_tack_lock_is_kept(planner):
    """Slow, heading 60 deg off a wind from the north, goal dead upwind: the first 10 s stay on this side."""
    request = case(yaw_deg=30.0, speed=0.05, wind_deg=-90.0, goal=(0.0, 100.0))
    setup = polar_setup(request, planner.model, planner.params)
    assert setup.tack_lock == -1.0  # heading clockwise of the wind
    plan = planner.plan(request)
    locked = plan.course_rad[: setup.lock_steps]
    assert np.all(np.sin(locked - setup.wind_from_rad) <= 0.0)
    every = candidate_courses(request, setup, density="fine", margin_m=2.0)
    assert np.all(np.sin(every[:, : setup.lock_steps] - setup.wind_from_rad) <= 0.0)


# -- bounded work, deterministic ----------------------------------------------------------------------


def test_the_same_request_gives_the_same_plan(planner):
    request = PAPER_FIVE[4]
    first, second = planner.plan(request), planner.plan(request)
    np.testing.assert_array_equal(first.course_rad, second.course_rad)
    again = BoundedPlanner(POLAR).plan(request)
    np.testing.assert_array_equal(first.course_rad, again.course_rad)


class FakeClock:
    """Advances a fixed step each time it is read: the planner's decisions depend on the readings only."""

    def __init__(self, step_s: float) -> None:
        self.now, self.step = 0.0, step_s

    def __call__(self) -> float:
        self.now += self.step
        return self.now


def test_a_budget_on_the_callers_clock_stops_the_improvement_and_the_plan_is_still_valid(planner):
    request = PAPER_FIVE[3]
    unhurried = planner.plan(request)
    hurried = planner.plan(request, budget_s=0.0015, clock=FakeClock(0.001))
    assert hurried.status == "deadline"
    assert_valid(hurried, request, planner)
    setup = polar_setup(request, planner.model, planner.params)
    costs = planner.cost.costs(request, setup, np.stack([unhurried.course_rad, hurried.course_rad]))
    assert costs[0] < costs[1]  # the steps it did not take were worth taking
    # The same readings, the same plan; and a budget the clock never reaches changes nothing.
    np.testing.assert_array_equal(
        hurried.course_rad, planner.plan(request, budget_s=0.0015, clock=FakeClock(0.001)).course_rad
    )
    roomy = planner.plan(request, budget_s=1e6, clock=FakeClock(0.001))
    np.testing.assert_array_equal(roomy.course_rad, unhurried.course_rad)


def test_a_replan_keeps_the_last_plans_shape(planner):
    """Re-planning from where the first plan put the boat, the courses continue the first plan's (the
    last plan, shifted, is a candidate and wins unless another is 10 % cheaper)."""
    request = PAPER_FIVE[2]  # beating to a goal upwind: two tack patterns cost about the same
    first = planner.plan(request)
    x, y = first.xy_m[3]
    later = dataclasses.replace(request, x_m=float(x), y_m=float(y), yaw_rad=float(first.course_rad[2]))
    again = planner.plan(later, t_s=float(first.t_s[3]), previous=(0.0, first))
    setup = polar_setup(later, planner.model, planner.params)
    sides_then = np.sign(np.sin(first.course_rad[3:13] - setup.wind_from_rad))
    sides_now = np.sign(np.sin(again.course_rad[:10] - setup.wind_from_rad))
    np.testing.assert_array_equal(sides_now, sides_then)


# -- quality ------------------------------------------------------------------------------------------


def test_on_the_papers_five_the_plan_costs_no_more_than_the_multi_start_ipopt_plan(planner):
    """The reference: today's multi-start IPOPT planner, by the same cost."""
    ipopt = PolarPlanner(POLAR)
    ratios = []
    for request in PAPER_FIVE:
        ours, theirs = planner.plan(request), ipopt.plan(request)
        assert ours.success and theirs.success
        setup = polar_setup(request, planner.model, planner.params)
        costs = planner.cost.costs(request, setup, np.stack([ours.course_rad, theirs.course_rad]))
        ratios.append(costs[0] / costs[1])
    assert max(ratios) <= 1.05, ratios  # the bound at the median; here each of the five


def test_candidates_cover_both_tacks_and_both_sides(planner):
    """The search's shapes: beating, candidates start on either tack; with an obstacle ahead, some pass
    it on either side."""
    beat = case(wind_deg=-90.0, goal=(0.0, 80.0), yaw_deg=90.0)
    setup = polar_setup(beat, planner.model, planner.params)
    first_sides = np.sign(
        np.sin(candidate_courses(beat, setup, density="fine", margin_m=2.0)[:, 0] - setup.wind_from_rad)
    )
    assert {-1.0, 1.0} <= set(first_sides)
    ahead = case(wind_deg=90.0, goal=(0.0, 80.0), yaw_deg=90.0, obstacles=(CircleObstacle(0.0, 40.0, 6.0),))
    setup = polar_setup(ahead, planner.model, planner.params)
    paths = rollout(ahead, setup, candidate_courses(ahead, setup, density="fine", margin_m=2.0))
    at_40 = [float(np.interp(40.0, p[:, 1], p[:, 0])) for p in paths if np.all(np.diff(p[:, 1]) > 0) and p[-1, 1] > 40]
    assert min(at_40) < -8.0 and max(at_40) > 8.0


def test_many_walls_cost_what_few_do(planner):
    """A fence of 40 walls (an inclusion circle's polygon and more): still an answer within its caps."""
    corners = [(60 * math.cos(a), 60 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 41)[:-1]]
    fence = tuple(WallObstacle(*a, *b) for a, b in itertools.pairwise([*corners, corners[0]]))
    request = case(goal=(30.0, 20.0), obstacles=fence)
    assert_valid(planner.plan(request), request, planner)
