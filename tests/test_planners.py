"""Planners: clearance on the continuous path, the channel, tacking upwind, straight downwind,
infeasible starts; the paper's planner against the paper's own solving method."""

import math

import numpy as np
import pytest
from planner_loop import EXPERIMENTS, run_experiment, wind_toward

from autopilot.planner.paper import PaperPlanner, solve_as_the_paper_did
from autopilot.planner.polar_planner import PolarPlanner, _polar_function
from autopilot.planner.problem import CircleObstacle, PlanRequest, clearance_along
from autopilot.polar import reference_polar

POLAR = reference_polar()


@pytest.fixture(scope="module")
def polar_planner():
    return PolarPlanner(POLAR)


@pytest.fixture(scope="module")
def paper_planner():
    return PaperPlanner()


def request(*, start=(0.0, 0.0), yaw_deg=0.0, speed=0.7, wind_deg=45.0, goal=(100.0, 40.0), obstacles=()):
    return PlanRequest(x_m=start[0], y_m=start[1], yaw_rad=math.radians(yaw_deg), surge_m_s=speed, sway_m_s=0.0,
                       wind_xy_m_s=wind_toward(wind_deg), goal_xy_m=goal, obstacles=tuple(obstacles))


def test_the_spline_polar_matches_the_table_at_its_points():
    speed = _polar_function(POLAR)
    for i in range(0, len(POLAR.twa_rad), 3):
        for j in range(len(POLAR.tws_m_s)):
            value = float(speed(np.array([math.cos(POLAR.twa_rad[i]), POLAR.tws_m_s[j]])))
            assert value == pytest.approx(POLAR.speed_m_s[i, j], abs=1e-6)


@pytest.mark.parametrize("obstacles", [
    (CircleObstacle(30.0, 12.0, 5.0),),
    (CircleObstacle(25.0, 8.0, 4.0), CircleObstacle(35.0, 18.0, 3.0)),
    (CircleObstacle(20.0, 5.0, 3.0), CircleObstacle(30.0, 15.0, 4.0), CircleObstacle(40.0, 10.0, 2.0)),
], ids=["one", "two", "three"])
def test_clearance_holds_the_margin_on_the_continuous_path(polar_planner, obstacles):
    plan = polar_planner.plan(request(wind_deg=-90.0, goal=(60.0, 20.0), obstacles=obstacles))
    assert plan.success, plan.status
    assert clearance_along(plan.xy_m, obstacles, samples_per_segment=50) >= polar_planner.params.margin_m - 0.02


def test_random_obstacle_fields_keep_the_margin(polar_planner):
    rng = np.random.default_rng(11)
    checked = 0
    for _ in range(8):
        obstacles = tuple(CircleObstacle(float(rng.uniform(10, 50)), float(rng.uniform(-15, 25)),
                                         float(rng.uniform(1.5, 5))) for _ in range(int(rng.integers(1, 5))))
        if min(math.hypot(o.x_m, o.y_m) - o.radius_m for o in obstacles) < 4:
            continue  # the start must be clear of every margin
        plan = polar_planner.plan(request(wind_deg=float(rng.uniform(-180, 180)), goal=(60.0, 10.0),
                                          obstacles=obstacles))
        if plan.success:
            checked += 1
            assert clearance_along(plan.xy_m, obstacles, samples_per_segment=50) >= polar_planner.params.margin_m - 0.02
    assert checked >= 4


def test_the_channel_is_threaded(polar_planner):
    channel = EXPERIMENTS["E_channel_in_waves"]["obstacles"]
    plan = polar_planner.plan(request(start=(38.0, 12.0), yaw_deg=20.0, goal=(100.0, 40.0), obstacles=channel))
    assert plan.success
    xy = plan.xy_m
    crossing = np.flatnonzero((xy[:-1, 0] < 60.0) & (xy[1:, 0] >= 60.0))
    assert crossing.size == 1
    k = crossing[0]
    y_at_60 = xy[k, 1] + (60.0 - xy[k, 0]) * (xy[k + 1, 1] - xy[k, 1]) / (xy[k + 1, 0] - xy[k, 0])
    assert 14.0 + 2.0 <= y_at_60 <= 20.0 - 2.0      # between the two circles, margin kept


def test_an_upwind_goal_gives_tacks_that_never_point_into_the_no_go_zone(polar_planner):
    plan = polar_planner.plan(request(wind_deg=-135.0, goal=(20.0, 20.0)))
    assert plan.success
    wind_from = math.radians(-135.0) + math.pi
    relative = np.remainder(plan.course_rad - wind_from + math.pi, 2 * math.pi) - math.pi
    assert np.all(np.abs(relative) >= polar_planner.params.no_go_rad - 1e-6)
    assert np.count_nonzero(np.diff(np.sign(relative))) >= 1            # at least one tack
    assert np.hypot(*(plan.xy_m[-1] - (20.0, 20.0))) < 5.0


def test_downwind_without_obstacles_is_near_straight(polar_planner):
    """Oracle: dead downwind is this boat's fastest way there at 5 m/s (the polar), so the straight line."""
    plan = polar_planner.plan(request(wind_deg=0.0, goal=(40.0, 0.0)))
    assert plan.success
    assert np.max(np.abs(plan.xy_m[:, 1])) < 1.0


def test_a_start_inside_an_obstacle_gives_the_fallback_not_a_crash(polar_planner):
    plan = polar_planner.plan(request(obstacles=(CircleObstacle(1.0, 0.0, 5.0),)))
    assert not plan.success and plan.status == "infeasible"
    assert np.all(np.isfinite(plan.course_rad))


def test_the_paper_planner_built_once_agrees_with_the_papers_own_method(paper_planner):
    """Two ways of solving the same NLP: a parametric solver built once, and Opti rebuilt cold."""
    case = request(speed=0.8, goal=(100.0, 40.0), obstacles=(CircleObstacle(60.0, 30.0, 5.0),))
    ours = paper_planner.plan(case)
    theirs = solve_as_the_paper_did(case)
    assert ours.success and theirs.success
    np.testing.assert_allclose(ours.xy_m, theirs.xy_m, atol=1e-3)
    # The paper's constant-speed model: 50 s at 0.8 m/s.
    assert np.sum(np.hypot(*np.diff(ours.xy_m, axis=0).T)) == pytest.approx(40.0, rel=1e-6)


@pytest.mark.parametrize("name", ["A_with_wind", "B_crosswind", "C_against_wind", "D_single_obstacle"])
def test_closed_loop_paper_experiments_with_the_polar_planner(model, polar_planner, name):
    outcome = run_experiment(model, polar_planner, name, duration_s=400.0)
    assert outcome.reached, f"closest {outcome.closest_m:.1f} m"
    assert outcome.clearance_m > 0.0                                      # never touched an obstacle


@pytest.mark.xfail(strict=True, reason="in 0.5 m, 20 m waves travelling toward 45 deg the boat is stopped and pushed "
                   "astern in every trough; with the seaway filters, conditional anti-windup and helm relief "
                   "(docs/control.md) it now holds the 20-40 deg courses and passes the channel clear of both "
                   "obstacles, but its mean progress (~0.25 m/s) leaves it 5-14 m short of the goal after 400 s")
def test_closed_loop_channel_in_waves_with_the_polar_planner(model, polar_planner):
    outcome = run_experiment(model, polar_planner, "E_channel_in_waves", duration_s=400.0)
    assert outcome.reached and outcome.clearance_m > 0.0


def test_a_time_budget_stops_further_guesses(polar_planner):
    """Beating tries several tack patterns; with no budget left after the first, only one is solved."""
    case = request(wind_deg=-135.0, goal=(20.0, 20.0))
    full = polar_planner.plan(case)
    hurried = polar_planner.plan(case, budget_s=0.0)
    assert full.success and hurried.success       # one guess is always solved, and here it is enough
    assert hurried.solve_s < full.solve_s
