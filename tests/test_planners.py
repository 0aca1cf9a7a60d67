"""Planners: clearance on the continuous path, the channel, tacking upwind, straight downwind,
infeasible starts; the paper's planner against the paper's own solving method."""

import dataclasses
import itertools
import math

import numpy as np
import pytest

from autopilot.mission import point_in_polygon
from autopilot.params import VehicleParams
from autopilot.planner.bounded import BoundedPlanner
from autopilot.planner.paper import PaperPlanner, solve_as_the_paper_did
from autopilot.planner.polar_planner import DEAD_RUN_FIT_DEG, PolarPlanner, _polar_function
from autopilot.planner.problem import (
    CircleObstacle,
    PlanRequest,
    WallObstacle,
    capsule_table,
    clearance_along,
    clearances,
)
from autopilot.polar import reference_polar
from sailcommon.frames import wind_vector_toward_enu

NO_GO_RAD = VehicleParams().nav_no_go_rad  # the vehicle's NAV_NOGO_RAD
# The paper's channel (experiment E, scenarios/paper/channel.toml).
CHANNEL = (CircleObstacle(60.0, 30.0, 10.0), CircleObstacle(60.0, 6.0, 8.0))


def wind_toward(deg: float, speed: float = 5.0) -> tuple[float, float]:
    return wind_vector_toward_enu(speed, math.radians(deg))


POLAR = reference_polar()


@pytest.fixture(scope="module", params=["bounded", "ipopt"])
def polar_planner(request):
    """Both polar planners answer the same problem; what a plan must be holds for each."""
    return BoundedPlanner(POLAR) if request.param == "bounded" else PolarPlanner(POLAR)


@pytest.fixture(scope="module")
def ipopt_planner():
    return PolarPlanner(POLAR)


@pytest.fixture(scope="module")
def paper_planner():
    return PaperPlanner()


def request(
    *, start=(0.0, 0.0), yaw_deg=0.0, speed=0.7, wind_deg=45.0, tws=5.0, goal=(100.0, 40.0), obstacles=()
) -> PlanRequest:
    """A plan request: wind in m/s @ degrees it blows toward, ENU (as the seed paper gives it)."""
    return PlanRequest(
        no_go_rad=NO_GO_RAD,
        x_m=start[0],
        y_m=start[1],
        yaw_rad=math.radians(yaw_deg),
        surge_m_s=speed,
        sway_m_s=0.0,
        wind_xy_m_s=wind_toward(wind_deg, tws),
        goal_xy_m=goal,
        obstacles=tuple(obstacles),
    )


def test_the_spline_polar_matches_the_table_at_its_points():
    speed = _polar_function(POLAR)
    for i in range(0, len(POLAR.twa_rad), 3):
        for j in range(len(POLAR.tws_m_s)):
            value = float(speed(np.array([math.cos(POLAR.twa_rad[i]), POLAR.tws_m_s[j]])))
            exact = math.degrees(POLAR.twa_rad[i]) < DEAD_RUN_FIT_DEG  # the dead-run end is an even fit
            assert value == pytest.approx(POLAR.speed_m_s[i, j], abs=1e-6 if exact else 0.01)


def test_the_dead_run_end_is_smooth_in_the_course():
    """Even about 180 deg and without wiggles: the speed's curvature in the course stays moderate there."""
    speed = _polar_function(POLAR)
    course = np.radians(np.linspace(160.0, 200.0, 161))
    for tws in (2.0, 5.0, 8.0, 10.0):  # the raw table: 1.0, 2.2, 6.2, 2.1 m/s per rad^2
        values = np.array([float(speed(np.array([math.cos(c), tws]))) for c in course])
        np.testing.assert_allclose(values, values[::-1], atol=1e-9)
        curvature = np.diff(values, 2) / (course[1] - course[0]) ** 2
        assert np.max(np.abs(curvature)) < 0.9, f"{tws} m/s: {np.max(np.abs(curvature)):.1f} m/s per rad^2"


@pytest.mark.parametrize(
    "obstacles",
    [
        (CircleObstacle(30.0, 12.0, 5.0),),
        (CircleObstacle(25.0, 8.0, 4.0), CircleObstacle(35.0, 18.0, 3.0)),
        (CircleObstacle(20.0, 5.0, 3.0), CircleObstacle(30.0, 15.0, 4.0), CircleObstacle(40.0, 10.0, 2.0)),
    ],
    ids=["one", "two", "three"],
)
def test_clearance_holds_the_margin_on_the_continuous_path(polar_planner, obstacles):
    plan = polar_planner.plan(request(wind_deg=-90.0, goal=(60.0, 20.0), obstacles=obstacles))
    assert plan.success, plan.status
    assert clearance_along(plan.xy_m, obstacles, samples_per_segment=50) >= polar_planner.params.margin_m - 0.02


def test_random_obstacle_fields_keep_the_margin(polar_planner):
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(8):
        obstacles = tuple(
            CircleObstacle(float(rng.uniform(10, 50)), float(rng.uniform(-15, 25)), float(rng.uniform(1.5, 5)))
            for _ in range(int(rng.integers(1, 5)))
        )
        if min(math.hypot(o.x_m, o.y_m) - o.radius_m for o in obstacles) < 4:
            continue  # the start must be clear of every margin
        plan = polar_planner.plan(
            request(wind_deg=float(rng.uniform(-180, 180)), goal=(60.0, 10.0), obstacles=obstacles)
        )
        if plan.success:
            checked += 1
            assert clearance_along(plan.xy_m, obstacles, samples_per_segment=50) >= polar_planner.params.margin_m - 0.02
    assert checked >= 4


def test_the_channel_is_threaded(ipopt_planner):
    """From the direct course the IPOPT planner stays in the channel's basin. (The bounded planner goes
    round the south of it: by the planners' shared cost that is cheaper, 3091 against 3416 for the way
    through, whose soft margins of 6 m from both circles cost 1146; see the next test.)"""
    plan = ipopt_planner.plan(request(start=(38.0, 12.0), yaw_deg=20.0, goal=(100.0, 40.0), obstacles=CHANNEL))
    assert plan.success
    assert _crossings_at_60(plan.xy_m) == pytest.approx([16.95], abs=1.05)  # between the circles, margin kept


def test_a_channel_that_is_the_only_way_is_threaded(polar_planner):
    """The gap is 6 m: two margins and 2 m to spare (no grid of first legs is that fine: the bounded
    planner's tangents to the obstacles find it). Walls from the circles outward close the ways round."""
    closed = (*CHANNEL, WallObstacle(60.0, 40.0, 60.0, 120.0), WallObstacle(60.0, -2.0, 60.0, -80.0))
    plan = polar_planner.plan(request(start=(45.0, 12.0), yaw_deg=20.0, goal=(78.0, 22.0), obstacles=closed))
    assert plan.success
    assert _crossings_at_60(plan.xy_m) == pytest.approx([17.0], abs=1.0)
    assert clearance_along(plan.xy_m, closed, samples_per_segment=50) >= 2.0 - 0.02


def _crossings_at_60(xy: np.ndarray) -> list[float]:
    """Where the path crosses x = 60 m, the channel's line (eastbound)."""
    crossing = np.flatnonzero((xy[:-1, 0] < 60.0) & (xy[1:, 0] >= 60.0))
    return [
        float(xy[k, 1] + (60.0 - xy[k, 0]) * (xy[k + 1, 1] - xy[k, 1]) / (xy[k + 1, 0] - xy[k, 0])) for k in crossing
    ]


def test_an_upwind_goal_gives_tacks_that_never_point_into_the_no_go_zone(polar_planner):
    plan = polar_planner.plan(request(wind_deg=-135.0, goal=(20.0, 20.0)))
    assert plan.success
    wind_from = math.radians(-135.0) + math.pi
    relative = np.remainder(plan.course_rad - wind_from + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(relative) >= NO_GO_RAD - 1e-6)
    assert np.count_nonzero(np.diff(np.sign(relative))) >= 1  # at least one tack
    assert np.hypot(*(plan.xy_m[-1] - (20.0, 20.0))) < 5.0


def test_downwind_without_obstacles_is_near_straight(polar_planner):
    """Oracle: dead downwind is this boat's fastest way there at 5 m/s (the polar), so the straight line."""
    plan = polar_planner.plan(request(wind_deg=0.0, goal=(40.0, 0.0)))
    assert plan.success
    assert np.max(np.abs(plan.xy_m[:, 1])) < 1.0


def test_a_start_inside_an_obstacle_gives_the_fallback_not_a_crash(polar_planner):
    plan = polar_planner.plan(request(obstacles=(CircleObstacle(1.0, 0.0, 5.0),)))
    assert not plan.success
    assert np.all(np.isfinite(plan.course_rad)) and np.all(np.isfinite(plan.xy_m))


def test_the_paper_planner_built_once_agrees_with_the_papers_own_method(paper_planner):
    """Two ways of solving the same NLP: a parametric solver built once, and Opti rebuilt cold."""
    case = request(speed=0.8, goal=(100.0, 40.0), obstacles=(CircleObstacle(60.0, 30.0, 5.0),))
    ours = paper_planner.plan(case)
    theirs = solve_as_the_paper_did(case)
    assert ours.success and theirs.success
    np.testing.assert_allclose(ours.xy_m, theirs.xy_m, atol=1e-3)
    # The paper's constant-speed model: 50 s at 0.8 m/s.
    assert np.sum(np.hypot(*np.diff(ours.xy_m, axis=0).T)) == pytest.approx(40.0, rel=1e-6)


def test_a_time_budget_stops_further_guesses(ipopt_planner):
    """When the first guess does not give a usable plan, further guesses are tried, unless the budget is spent."""
    case = PlanRequest(
        no_go_rad=NO_GO_RAD,
        x_m=0.0,
        y_m=0.0,
        yaw_rad=1.0673,
        surge_m_s=0.386,
        sway_m_s=0.0,
        wind_xy_m_s=(4.3517, 0.7436),
        goal_xy_m=(-53.866, -52.617),
        obstacles=(CircleObstacle(-38.914, -37.351, 3.102),),
    )
    full = ipopt_planner.plan(case)
    hurried = ipopt_planner.plan(case, budget_s=0.0)
    assert full.success and full.solves > 1
    assert hurried.solves == 1


def walls(*corners):
    return tuple(WallObstacle(*corners[i], *corners[(i + 1) % len(corners)]) for i in range(len(corners)))


def test_the_capsule_distance_matches_geometry():
    table = capsule_table((CircleObstacle(0.0, 0.0, 2.0), WallObstacle(10.0, -5.0, 10.0, 5.0)))
    points = np.array([[5.0, 0.0], [10.0, 9.0], [13.0, 1.0], [0.0, 1.0]])
    expected = np.array([[3.0, 5.0], [math.hypot(10, 9) - 2.0, 4.0], [math.hypot(13, 1) - 2.0, 3.0], [-1.0, 10.0]])
    np.testing.assert_allclose(clearances(points, table), expected, atol=1e-12)


def test_an_exclusion_polygon_is_sailed_around_not_through(polar_planner):
    square = ((25.0, 0.0), (40.0, 0.0), (40.0, 25.0), (25.0, 25.0))
    plan = polar_planner.plan(request(wind_deg=-90.0, goal=(70.0, 15.0), obstacles=walls(*square)))
    assert plan.success, plan.status
    dense = np.concatenate([np.linspace(a, b, 50, endpoint=False) for a, b in itertools.pairwise(plan.xy_m)])
    assert not any(point_in_polygon(tuple(p), square) for p in dense)
    assert clearance_along(plan.xy_m, walls(*square), samples_per_segment=50) >= polar_planner.params.margin_m - 0.25


def test_an_inclusion_corridor_keeps_the_plan_inside(polar_planner):
    corridor = ((-5.0, -6.0), (80.0, -6.0), (80.0, 6.0), (-5.0, 6.0))
    # Beating up a 12 m wide corridor: the tacks must turn before the walls.
    plan = polar_planner.plan(request(yaw_deg=45.0, wind_deg=180.0, goal=(60.0, 0.0), obstacles=walls(*corridor)))
    assert plan.success, plan.status
    dense = np.concatenate([np.linspace(a, b, 50, endpoint=False) for a, b in itertools.pairwise(plan.xy_m)])
    assert all(point_in_polygon(tuple(p), corridor) for p in dense)
    assert clearance_along(plan.xy_m, walls(*corridor), samples_per_segment=50) >= polar_planner.params.margin_m - 0.25
    # It did tack (the straight course lies in the no-go zone): courses on both sides of the wind (from 0 rad).
    relative = np.remainder(plan.course_rad + math.pi, 2 * math.pi) - math.pi
    assert np.any(relative > 0) and np.any(relative < 0)


def test_many_obstacles_beyond_the_slots_are_all_kept_clear(polar_planner):
    rng = np.random.default_rng(11)
    obstacles = []
    while len(obstacles) < 14:
        candidate = CircleObstacle(
            float(rng.uniform(10, 70)), float(rng.uniform(-20, 30)), float(rng.uniform(1.5, 3.5))
        )
        if math.hypot(candidate.x_m, candidate.y_m) > 8 and math.hypot(candidate.x_m - 80, candidate.y_m - 10) > 8:
            obstacles.append(candidate)
    plan = polar_planner.plan(request(wind_deg=-90.0, goal=(80.0, 10.0), obstacles=obstacles))
    assert plan.success, plan.status
    assert clearance_along(plan.xy_m, tuple(obstacles), samples_per_segment=50) >= polar_planner.params.margin_m - 0.25


def test_the_next_waypoint_shapes_the_approach(polar_planner):
    """With the goal within the horizon, the plan arrives pointing more toward the next leg."""

    def arrival(next_goal):
        case = dataclasses.replace(request(wind_deg=0.0, goal=(30.0, 0.0)), next_goal_xy_m=next_goal)
        plan = polar_planner.plan(case)
        assert plan.success
        return math.remainder(plan.course_rad[-1], 2 * math.pi)

    alone, north, south = arrival(None), arrival((30.0, 30.0)), arrival((30.0, -30.0))
    assert abs(alone) < math.radians(5.0)  # downwind, alone: straight at it (oracle above)
    assert north > alone + math.radians(10.0) and south < alone - math.radians(10.0)


def test_a_far_goal_ignores_the_next_waypoint(polar_planner):
    case = request(wind_deg=0.0, goal=(150.0, 0.0))
    with_next = polar_planner.plan(dataclasses.replace(case, next_goal_xy_m=(150.0, 60.0)))
    np.testing.assert_allclose(with_next.course_rad, polar_planner.plan(case).course_rad, atol=1e-9)


@pytest.mark.parametrize("tws", [10.0, 14.0])
def test_wind_beyond_the_table_plans_with_its_strongest_column(polar_planner, tws):
    """The spline is zero outside its support: at or past the last column the boat would seem unable to move."""
    case = request(wind_deg=-90.0, goal=(60.0, 0.0))
    case = dataclasses.replace(case, wind_xy_m_s=(0.0, -tws))
    plan = polar_planner.plan(case)
    assert plan.success
    travelled = float(np.sum(np.hypot(*np.diff(plan.xy_m, axis=0).T)))
    assert travelled / plan.t_s[-1] > 0.8 * float(np.max(POLAR.speed_m_s[:, -1]))  # a beam reach at table speed


def test_a_replan_from_the_previous_multipliers_finds_the_same_plan(ipopt_planner):
    """The warm-start solver (previous plan's multipliers, small barrier) is a faster road to the same optimum."""
    case = request(wind_deg=-90.0, goal=(80.0, 30.0), obstacles=(CircleObstacle(40.0, 14.0, 5.0),))
    first = ipopt_planner.plan(case)
    assert first.success and first.duals is not None
    index = int(np.searchsorted(first.t_s, 5.0))
    later = dataclasses.replace(
        case, x_m=float(first.xy_m[index, 0]) + 0.4, y_m=float(first.xy_m[index, 1]) - 0.3, yaw_rad=first.course_at(5.0)
    )
    warm = ipopt_planner.plan(later, t_s=5.0, previous=(0.0, first))
    primal_only = ipopt_planner.plan(later, t_s=5.0, previous=(0.0, dataclasses.replace(first, duals=None)))
    assert warm.success and primal_only.success
    np.testing.assert_allclose(warm.course_rad, primal_only.course_rad, atol=2e-3)
    np.testing.assert_allclose(warm.xy_m, primal_only.xy_m, atol=2e-2)


def test_shifted_multipliers_follow_their_stages():
    from autopilot.planner.polar_planner import _shifted_duals

    steps, rows = 4, 3
    duals = np.concatenate([[7.0, 8.0], np.arange(steps * rows, dtype=float) + 1.0])
    shifted = _shifted_duals(duals, 1, steps)
    np.testing.assert_array_equal(shifted[:2], [7.0, 8.0])
    np.testing.assert_array_equal(shifted[2:].reshape(steps, rows), [[4, 5, 6], [7, 8, 9], [10, 11, 12], [0, 0, 0]])
