"""The safety layer (autopilot.safety): the predicted path against geometry by hand, and the course it
gives for walls ahead, a plan that turns away in time, a boat set sideways, and a boat boxed in."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.planner.problem import WallObstacle, capsule_table, clearances
from autopilot.safety import SAMPLE_S, Motion, SafetyLimits, path_clearances, predicted_paths, safe_course

D = math.radians
WIND_FROM_SOUTH = D(-90.0)  # ENU: where the wind comes from
NO_GO = D(45.0)
LIMITS = SafetyLimits(margin_m=2.0, horizon_s=15.0, turn_radius_m=8.0)


def motion(*, x=0.0, y=0.0, heading_deg=0.0, speed=0.7, leeway_deg=0.0):
    return Motion(position_xy_m=(x, y), heading_rad=D(heading_deg), speed_m_s=speed, leeway_rad=D(leeway_deg))


def paths(m, courses_deg, limits=LIMITS):
    samples = int(round(limits.horizon_s / SAMPLE_S))
    schedules = np.repeat(np.radians(np.atleast_1d(courses_deg))[:, None], samples, axis=1)
    return predicted_paths(m, schedules, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=limits)


def test_a_held_course_is_a_straight_line_at_the_present_speed():
    path = paths(motion(heading_deg=0.0, speed=0.7), [0.0])[0]
    np.testing.assert_allclose(path[-1], (0.7 * 15.0, 0.0), atol=1e-9)
    np.testing.assert_allclose(path[:, 1], 0.0, atol=1e-12)


def test_a_turn_follows_the_turning_circle_then_the_new_course():
    """Heading East, asked for North: the boat turns left on a circle of 8 m about (0, 8) (chords of it,
    one per sample), then holds North."""
    path = paths(motion(heading_deg=0.0, speed=1.0), [90.0])[0]
    turn_step = 1.0 * SAMPLE_S / 8.0  # rad per sample
    quarter = int((math.pi / 2) // turn_step)
    radii = np.hypot(path[: quarter + 1, 0], path[: quarter + 1, 1] - 8.0)
    np.testing.assert_allclose(radii, 8.0, rtol=1e-3)  # chords of the circle: R (1 + (v dt / R)^2 / 24)
    heading_late = np.arctan2(*(path[-1] - path[-2])[::-1])
    assert heading_late == pytest.approx(math.pi / 2, abs=1e-9)


def test_leeway_sets_the_track_off_the_heading():
    path = paths(motion(heading_deg=0.0, speed=0.5, leeway_deg=90.0), [0.0])[0]
    np.testing.assert_allclose(path[-1], (0.0, 0.5 * 15.0), atol=1e-9)  # sideways, to the left


def test_head_to_wind_the_boat_loses_way():
    path = paths(motion(heading_deg=-90.0, speed=1.0), [-90.0])[0]  # pointing into the wind from the south
    travelled = float(np.hypot(*(path[-1] - path[0])))
    tau = LIMITS.stall_s
    # The sum of a geometric series of speeds (one decay per sample): well short of 15 m, near tau * speed.
    expected = sum(1.0 * math.exp(-k * SAMPLE_S / tau) * SAMPLE_S for k in range(30))
    assert travelled == pytest.approx(expected, rel=1e-9) and travelled < 0.4 * 15.0


WALL_AHEAD = capsule_table((WallObstacle(10.0, -50.0, 10.0, 50.0),))


def test_a_course_clear_of_everything_stands():
    assert safe_course(
        motion=motion(),
        course_rad=D(180.0),
        table=WALL_AHEAD,
        wind_from_rad=WIND_FROM_SOUTH,
        no_go_rad=NO_GO,
        limits=LIMITS,
    ) == (D(180.0), False)


def test_a_wall_ahead_turns_the_course_to_the_nearest_clear_one():
    course, guarded = safe_course(
        motion=motion(), course_rad=0.0, table=WALL_AHEAD, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS
    )
    assert guarded
    path = paths(motion(), [math.degrees(course)])[0]
    assert float(np.min(clearances(path, WALL_AHEAD))) >= LIMITS.margin_m
    # Nearest: 5 deg less turn would not do.
    for nearer in (course - math.copysign(D(5.0), course),):
        assert float(np.min(clearances(paths(motion(), [math.degrees(nearer)])[0], WALL_AHEAD))) < LIMITS.margin_m


def test_the_prediction_sees_the_turn_a_straight_look_ahead_misses():
    """Heading East at 1 m/s at a wall 9 m ahead, asked for 80 deg: a straight look-ahead along 80 deg keeps
    6.4 m from the wall, but turning there on an 8 m circle the boat first runs almost 8 m on toward it."""
    wall = capsule_table((WallObstacle(9.0, -50.0, 9.0, 50.0),))
    heading_east = motion(heading_deg=0.0, speed=1.0)
    ray = np.array([[t * math.cos(D(80.0)), t * math.sin(D(80.0))] for t in np.arange(0.0, 15.5, 0.5)])
    assert float(np.min(clearances(ray, wall))) > 6.0
    turning = paths(heading_east, [80.0])[0]
    assert float(np.min(clearances(turning, wall))) < 2.0
    _, guarded = safe_course(
        motion=heading_east,
        course_rad=D(80.0),
        table=wall,
        wind_from_rad=WIND_FROM_SOUTH,
        no_go_rad=NO_GO,
        limits=LIMITS,
    )
    assert guarded


def test_a_plan_that_turns_away_in_time_stands():
    """The plan heads for the wall for 2 s then turns North: clear, so it is not overridden, where holding its
    first course would be."""
    samples = int(round(LIMITS.horizon_s / SAMPLE_S))
    schedule = np.concatenate([np.zeros(4), np.full(samples - 4, D(90.0))])
    near = motion(x=-4.0, speed=1.0)  # 14 m from the wall: holding East crosses it, the plan's turn keeps 4 m
    kwargs = dict(table=WALL_AHEAD, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS)
    assert safe_course(motion=near, course_rad=0.0, schedule_rad=schedule, **kwargs) == (0.0, False)
    assert safe_course(motion=near, course_rad=0.0, **kwargs)[1]


def test_a_boat_set_sideways_onto_a_wall_is_steered_off():
    """Heading North along a wall 4 m to the East, but set East by the sea (leeway 60 deg): its held course
    closes the wall; the layer turns it away (to port, West)."""
    wall = capsule_table((WallObstacle(4.0, -50.0, 4.0, 50.0),))
    drifting = motion(heading_deg=90.0, speed=0.4, leeway_deg=-60.0)
    course, guarded = safe_course(
        motion=drifting, course_rad=D(90.0), table=wall, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS
    )
    assert guarded and math.cos(course) < math.cos(D(90.0))  # turned toward the West


def test_boxed_in_the_course_that_keeps_farthest_off_is_taken():
    box = capsule_table(
        tuple(
            WallObstacle(*a, *b)
            for a, b in [((-6, -6), (6, -6)), ((6, -6), (6, 6)), ((6, 6), (-6, 6)), ((-6, 6), (-6, -6))]
        )
    )
    here = motion(speed=0.7)
    course, guarded = safe_course(
        motion=here, course_rad=0.0, table=box, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS
    )
    assert guarded

    def least_s(course_rad: float) -> float:
        return float(path_clearances(paths(here, [math.degrees(course_rad)]), box).min())

    # Nothing keeps 2 m for 15 s from the middle of a 12 m box at 0.7 m/s on an 8 m turning circle: the
    # course taken keeps farthest off of all (head to wind among them).
    candidates = [*np.radians(np.arange(-180.0, 180.0, 5.0)), WIND_FROM_SOUTH]
    assert max(least_s(c) for c in candidates) < LIMITS.margin_m
    assert least_s(course) == pytest.approx(max(least_s(c) for c in candidates)) and least_s(course) > least_s(0.0)


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-30, 30),
    st.floats(-30, 30),
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 3.0),
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),
    st.floats(-math.pi, math.pi),
)
def test_any_situation_gives_a_finite_course_and_a_clear_one_when_the_layer_says_clear(
    x, y, heading, speed, leeway, course, wind
):
    wall = capsule_table((WallObstacle(10.0, -50.0, 10.0, 50.0), WallObstacle(-40.0, 20.0, 40.0, 20.0)))
    m = Motion(position_xy_m=(x, y), heading_rad=heading, speed_m_s=speed, leeway_rad=leeway)
    result, guarded = safe_course(
        motion=m, course_rad=course, table=wall, wind_from_rad=wind, no_go_rad=NO_GO, limits=LIMITS
    )
    assert math.isfinite(result)
    now = float(np.min(clearances(np.array([[x, y]]), wall)))
    floor = min(max(LIMITS.margin_m, 0.5), now)
    path = predicted_paths(m, np.full((1, 30), result), wind_from_rad=wind, no_go_rad=NO_GO, limits=LIMITS)
    if not guarded:  # the course stood: its path keeps the margin (or, already closer, comes no closer)
        assert result == course and float(path_clearances(path, wall).min()) >= floor - 1e-9


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-1e3, 1e3),
    st.floats(-7.0, 7.0),
    st.floats(0.0, 60.0),
    st.floats(-0.5, 0.5) | st.just(math.nan),
    st.floats(1.0, 20.0),
    st.floats(0.5, 10.0),
    st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=60),
    st.floats(-4.0, 4.0),
    st.floats(0.0, 1.5),
)
def test_one_schedule_is_predicted_to_the_bit_as_many_are(
    x, heading, speed, leeway, radius, stall, courses, wind, no_go
):
    """The one-schedule path (floats, sample by sample) is the vectorised one's, bit for bit: the vehicle
    checks one course per frame that way, the candidates together."""
    m = Motion(position_xy_m=(x, -x / 3), heading_rad=heading, speed_m_s=speed, leeway_rad=leeway)
    limits = SafetyLimits(margin_m=2.0, horizon_s=15.0, turn_radius_m=radius, stall_s=stall)
    schedules = np.array([courses, courses[::-1]])
    both = predicted_paths(m, schedules, wind_from_rad=wind, no_go_rad=no_go, limits=limits)
    for i in range(2):
        one = predicted_paths(m, schedules[i : i + 1], wind_from_rad=wind, no_go_rad=no_go, limits=limits)
        assert one.shape == both[i : i + 1].shape and np.array_equal(one[0], both[i])


@settings(max_examples=200, deadline=None)
@given(st.floats(-150, 150), st.floats(-150, 150), st.floats(0.0, 3.0), st.floats(-0.3, 0.3))
def test_far_from_every_edge_the_course_stands_and_its_path_keeps_the_bound(x, y, speed, aside):
    """Far from everything, the layer says clear without predicting; the prediction agrees: the path keeps
    at least the clearance the verdict gives, and the margin. The boat heads (nearly) straight for the
    nearest wall, where a bound too bold would first be wrong."""
    from autopilot.safety import check_course

    walls = (WallObstacle(10.0, -50.0, 10.0, 50.0), WallObstacle(-40.0, 20.0, 40.0, 20.0))
    table = capsule_table(walls)
    nearest = min(
        ((min(max(x, -40.0), 40.0), 20.0), (10.0, min(max(y, -50.0), 50.0))), key=lambda p: math.dist(p, (x, y))
    )
    course = math.atan2(nearest[1] - y, nearest[0] - x) + aside
    m = Motion(position_xy_m=(x, y), heading_rad=course, speed_m_s=speed, leeway_rad=0.0)
    verdict = check_course(
        motion=m, course_rad=course, table=table, wind_from_rad=course + math.pi, no_go_rad=NO_GO, limits=LIMITS
    )
    path = predicted_paths(m, np.full((1, 30), course), wind_from_rad=course + math.pi, no_go_rad=NO_GO, limits=LIMITS)
    least = float(path_clearances(path, table).min())
    now = float(np.min(clearances(np.array([[x, y]]), table)))
    if now - max(speed, LIMITS.min_speed_m_s) * 15.0 >= LIMITS.margin_m:  # beyond the boat's reach
        assert not verdict.changed and verdict.clearance_m <= least + 1e-9
    if not verdict.changed:
        assert least >= min(LIMITS.margin_m, now) - 1e-9


# -- in the vehicle: every commanded course, a plan's too -----------------------------------


def _vehicle_with_plan(courses_deg, xy, *, obstacle_east_m):
    """Armed in AUTO for (40, 0), an exclusion circle of 5 m on the line, following a plan made now with
    these interval courses and nodes; the boat at the origin heading East at 0.7 m/s."""
    import dataclasses as dc

    from test_autopilot_core import BOAT, GAINS, HOME, PARAMS, armed_in_auto, frame

    from autopilot.core import set_fence, set_plan, step
    from autopilot.mission import Circle, Fence
    from autopilot.planner.problem import Plan

    state = armed_in_auto(points=((40.0, 0.0),))
    lat, lon, _ = HOME.to_geodetic(obstacle_east_m, 0.0, 0.0)
    state = set_fence(state, Fence(circles=(Circle(lat, lon, 5.0, inclusion=False),)))
    moving = [frame(0.3 + 0.1 * i, ve=0.7) for i in range(30)]  # 3 s of way on: the mean motion settles
    for f in moving[:-1]:
        state, _ = step(state, f, params=PARAMS, gains=GAINS, boat=BOAT)
    steps = len(courses_deg)
    plan = Plan(
        t_s=np.linspace(0.0, 60.0, steps + 1),
        xy_m=np.array(xy, dtype=float),
        course_rad=np.radians(courses_deg),
        success=True,
        status="Solve_Succeeded",
        solve_s=0.0,
    )
    state, _ = set_plan(state, plan, t_s=moving[-1].attitude.time_usec * 1e-6, target_xy=(40.0, 0.0))
    state = dc.replace(state, plan_requested_s=moving[-1].attitude.time_usec * 1e-6)  # no new request now
    state, out = step(state, moving[-1], params=PARAMS, gains=GAINS, boat=BOAT)
    return state, out


def test_a_stale_plan_into_an_obstacle_is_overridden():
    """The paper's planner, after a failed solve, flies its last plan on: here straight through the fence."""
    state, _ = _vehicle_with_plan([0.0] * 3, [(0, 0), (14, 0), (28, 0), (42, 0)], obstacle_east_m=8.0)
    assert state.fence_guard_s == pytest.approx(3.2)  # the layer steers, now (it did for the baseline before)
    assert abs(math.remainder(state.course_ref_rad, 2 * math.pi)) > D(10.0)


def test_a_clear_plan_round_the_obstacle_stands():
    """A plan that passes north of the circle with more than its margin: the layer leaves it alone."""
    state, _ = _vehicle_with_plan([45.0, 0.0, -45.0], [(0, 0), (10, 10), (30, 10), (40, 0)], obstacle_east_m=12.0)
    assert state.fence_guard_s is None or state.fence_guard_s < 3.15  # not steering now (3.2 s)
    assert state.course_ref_rad == pytest.approx(D(45.0))


def test_a_path_beyond_a_wall_counts_as_inside_one_round_its_end_does_not():
    wall = capsule_table((WallObstacle(10.0, -5.0, 10.0, 5.0),))
    across = np.array([[[0.0, 0.0], [9.9, 0.0], [10.1, 0.0], [20.0, 0.0]]])
    around = np.array([[[0.0, 0.0], [10.0, 8.0], [20.0, 8.0]]])  # past the wall's end
    assert path_clearances(across, wall).min() < 0 < path_clearances(around, wall).min()


def test_head_to_wind_chosen_last_is_not_held_for_its_own_sake():
    """Head to wind (the last resort) keeps off only by stopping: chosen last, it is not kept as the held
    course when a sailable one would be taken afresh, or the boat would lie in irons."""
    wall = capsule_table((WallObstacle(7.0, -50.0, 7.0, 50.0),))
    here = motion(speed=0.5)
    kwargs = dict(table=wall, wind_from_rad=WIND_FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS)
    fresh, _ = safe_course(motion=here, course_rad=0.0, **kwargs)
    held, _ = safe_course(motion=here, course_rad=0.0, held_course_rad=WIND_FROM_SOUTH, **kwargs)
    assert abs(math.remainder(fresh - WIND_FROM_SOUTH, 2 * math.pi)) >= NO_GO  # a sailable course, afresh
    assert held == pytest.approx(fresh)
