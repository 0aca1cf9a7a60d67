"""Tacks and gybes: one rule (sailcommon.manoeuvres) for the vehicle's announcements, the polar planner's
tack lock and the results' count; the planner finishes a tack it has begun and does not tack back to the
rhumb line on a beat (issue 14, goal 2 and 3)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.core import VehicleState
from autopilot.core.manoeuvres import announced_manoeuvre
from autopilot.estimation import Estimate
from autopilot.params import VehicleParams
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.planner.polar_setup import _tack_lock
from autopilot.planner.problem import PlanRequest
from autopilot.polar import reference_polar
from runner.metrics import count_tacks, summarise
from runner.record import RunRecord
from sailcommon.frames import wind_vector_toward_enu
from sailcommon.manoeuvres import COMMITTED_RAD, through_bow, wind_side

NO_GO_RAD = VehicleParams().nav_no_go_rad
D = math.radians


@pytest.fixture(scope="module")
def planner():
    return PolarPlanner(reference_polar())


def test_the_side_of_the_wind_by_hand():
    wind_from = D(90.0)  # from the north (ENU)
    assert wind_side(D(45.0), wind_from) == -1  # north-east: clockwise of the wind
    assert wind_side(D(135.0), wind_from) == 1
    assert wind_side(D(90.0), wind_from) == 0 and wind_side(D(-90.0), wind_from) == 0
    assert wind_side(D(100.0), wind_from, committed_rad=COMMITTED_RAD) == 0  # 10 deg off: not committed
    assert wind_side(D(-80.0), wind_from, committed_rad=COMMITTED_RAD) == 0  # 10 deg off dead downwind
    assert wind_side(D(110.0), wind_from, committed_rad=COMMITTED_RAD) == 1


def test_tack_or_gybe_by_hand():
    wind_from = D(90.0)
    assert through_bow(D(45.0), D(135.0), wind_from)  # close-hauled to close-hauled
    assert not through_bow(D(-45.0), D(-135.0), wind_from)  # broad reach to broad reach: a gybe
    assert through_bow(D(45.0 + 360.0), D(135.0 - 720.0), wind_from)  # turns counted modulo 2 pi


@given(st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10))
def test_a_tack_one_way_is_a_tack_the_other_way_and_turning_the_wind_turns_nothing(a, b, wind):
    assert through_bow(a, b, wind) == through_bow(b, a, wind)
    assert through_bow(a + 1.0, b + 1.0, wind + 1.0) == through_bow(a, b, wind)


def _estimate(wind_toward_deg: float) -> Estimate:
    return Estimate(true_wind_xy_m_s=wind_vector_toward_enu(5.0, D(wind_toward_deg)))


def _announce(courses_deg, wind_toward_deg=-90.0):
    state, said = VehicleState(), []
    for course in courses_deg:
        sides = announced_manoeuvre(state, D(course), _estimate(wind_toward_deg))
        state = dataclasses.replace(
            state, course_side=sides.course_side, committed_course_rad=sides.committed_course_rad
        )
        said.append(sides.manoeuvre)
    return said


def test_the_commanded_course_announces_each_change_of_side_once():
    # From the north: 45 and 135 deg are the two close-hauled courses; -45 and -135 the broad reaches.
    assert _announce([45, 45, 135, 135, 45]) == [None, None, "Tack", None, "Tack"]
    assert _announce([-45, -135, -45]) == [None, "Gybe", "Gybe"]
    # Through the uncommitted band and out on the same side: nothing; a wobble about dead downwind: nothing.
    assert _announce([45, 85, 60]) == [None, None, None]
    assert _announce([-80, -95, -85, -100]) == [None] * 4
    # A tack in steps (a plan's course swinging through the wind over several frames): one tack.
    assert _announce([45, 70, 90, 100, 135]) == [None, None, None, None, "Tack"]
    # A jump onto the other side is judged from the last committed course, the short way round.
    assert _announce([20, 160, -60]) == [None, "Tack", "Gybe"]


def test_no_wind_estimate_announces_nothing():
    sides = announced_manoeuvre(VehicleState(), 1.0, Estimate())
    assert sides.manoeuvre is None and sides.course_side == 0


def _upwind_request(*, yaw_deg, course_ref_deg=None, speed=0.7, start=(0.0, 0.0), goal=(0.0, 150.0)):
    return PlanRequest(
        no_go_rad=NO_GO_RAD,
        x_m=start[0],
        y_m=start[1],
        yaw_rad=D(yaw_deg),
        surge_m_s=speed,
        sway_m_s=0.0,
        wind_xy_m_s=wind_vector_toward_enu(5.0, D(-90.0)),  # from the north
        goal_xy_m=goal,
        course_ref_rad=None if course_ref_deg is None else D(course_ref_deg),
    )


def _first_side(plan) -> int:
    return wind_side(float(plan.course_rad[0]), D(90.0), committed_rad=COMMITTED_RAD)


def test_a_tack_begun_is_finished(planner):
    """Heading 60 deg, clockwise of a wind from the north (90 deg), with the commanded course at 135 deg
    across the wind: a tack under way. Slowed by it, the boat would be locked to its heading's side (back
    into irons); the plan finishes the tack instead."""
    ahead = planner.plan(_upwind_request(yaw_deg=60.0, course_ref_deg=135.0, speed=0.2))
    assert ahead.success and _first_side(ahead) == 1
    # Without the tack under way, the slow boat keeps its own side.
    kept = planner.plan(_upwind_request(yaw_deg=60.0, course_ref_deg=45.0, speed=0.2))
    assert kept.success and _first_side(kept) == -1
    # A gybe under way is not a tack: nothing is forced by it.
    lock = _tack_lock(_upwind_request(yaw_deg=-60.0, course_ref_deg=-120.0, speed=0.7), D(90.0), 0.7, 0.6)
    assert lock == 0.0


@pytest.mark.parametrize("offset_m", [-25.0, 25.0])
def test_a_beat_off_the_rhumb_line_keeps_its_board(planner, offset_m):
    """Well inside the laylines, 25 m to one side of the line to a target 150 m upwind, heading away from
    it, at speed: two boards of any split take the same time, so the plan keeps sailing its board instead
    of tacking back toward the line (what a distance-to-the-goal cost does: more tacks than the baseline)."""
    heading = 45.0 if offset_m > 0 else 135.0  # away from the line
    plan = planner.plan(_upwind_request(yaw_deg=heading, course_ref_deg=heading, start=(offset_m, 0.0)))
    assert plan.success
    sides = {wind_side(float(c), D(90.0), committed_rad=COMMITTED_RAD) for c in plan.course_rad}
    assert sides == {_first_side(plan)} and _first_side(plan) == (-1 if offset_m > 0 else 1)


def test_announced_tacks_end_with_the_target(tmp_path):
    """A tack the vehicle commands in the frame it reports the last waypoint is after the run."""
    from runner.scenario import parse_scenario

    scenario = parse_scenario(
        'name = "x"\n[environment]\nwind = "5@-90"\n[[waypoints]]\nx_m = 0.0\ny_m = 20.0\n', source="x"
    )
    record = RunRecord(backend="in-process", texts=["Tack", "Gybe", "Reached waypoint #1 dist 4.0 m", "Tack"])
    result = summarise(scenario, record)
    assert result["announced_tacks"] == 1 and result["announced_gybes"] == 1


def test_the_results_count_the_same_way_as_the_vehicle_announces():
    """The truth's count (per frame) and the vehicle's rule (per commanded course) on one heading history."""
    wind = np.tile(wind_vector_toward_enu(5.0, D(-90.0)), (7, 1))
    headings = [45, 70, 90, 110, 135, -135, -45]
    assert count_tacks(np.radians(headings), wind) == (1, 1)
    assert _announce(headings).count("Tack") == 1 and _announce(headings).count("Gybe") == 1


def test_a_warm_start_never_ends_on_a_loop_its_own_guess_beats(planner):
    """A re-plan recorded on a 250 m beat (tests/data/replan_loop_case.json): trusting the previous plan's
    shifted multipliers, IPOPT came back with the straight board turned into a loop round through the stern
    onto the same board (45 -> -2 -> -121 -> -208 -> -315 deg), kept re-plan after re-plan until the boat
    sailed it. The re-plan must be the straight board, as a cold start finds."""
    import json
    from pathlib import Path

    from autopilot.planner.problem import Plan

    case = json.loads((Path(__file__).parent / "data" / "replan_loop_case.json").read_text())
    fields = dict(case["request"])
    fields["wind_xy_m_s"], fields["goal_xy_m"] = tuple(fields["wind_xy_m_s"]), tuple(fields["goal_xy_m"])
    previous = case["previous"]
    old = Plan(
        t_s=np.array(previous["t_s"]),
        xy_m=np.array(previous["xy_m"]),
        course_rad=np.array(previous["course_rad"]),
        success=True,
        status=previous["status"],
        solve_s=0.0,
        duals=(previous["duals_capacity"], np.array(previous["duals"])),
    )
    plan = planner.plan(PlanRequest(**fields), t_s=case["t_s"], previous=(case["previous_t_s"], old))
    assert plan.success
    assert np.ptp(plan.course_rad) < D(10.0), np.degrees(plan.course_rad).round().tolist()


def test_in_irons_the_plan_keeps_the_side_it_steers_for(planner):
    """At rest in irons, the heading swung past head to wind (the wind from 90 deg, north) while the
    vehicle steers for 45 deg: the plan keeps that side, not the side the heading happens to be on (before
    issue 14 a slow boat was locked to its heading's side, and the plan flipped at every re-plan)."""
    for yaw_deg in (95.0, 110.0):
        plan = planner.plan(_upwind_request(yaw_deg=yaw_deg, course_ref_deg=45.0, speed=0.02))
        assert plan.success and _first_side(plan) == -1, yaw_deg


def test_the_mean_motion_is_a_first_order_low_pass_and_its_leeway_wraps():
    from autopilot.estimation import MEAN_MOTION_TAU_S, _low_pass

    # A step from rest to 1 m/s East, fed every 0.2 s: 1 - exp(-t / tau) of it after t.
    value, time_s = (0.0, 0.0), 0.0
    for _ in range(20):
        value, time_s = _low_pass(value, (1.0, 0.0), time_s, time_s + 0.2), time_s + 0.2
    assert value[0] == pytest.approx(1.0 - math.exp(-4.0 / MEAN_MOTION_TAU_S), rel=1e-9) and value[1] == 0.0
    assert _low_pass((0.3, 0.1), (5.0, 5.0), None, 1.0) == (5.0, 5.0)  # the first reading is taken as it is
    # Heading just under 180 deg, track just over it (-179 deg): the leeway is 2 deg, not -358.
    heading, track = D(179.0), D(-179.0)
    estimate = Estimate(
        mean_velocity_xy_m_s=(math.cos(track), math.sin(track)), mean_heading_xy=(math.cos(heading), math.sin(heading))
    )
    assert estimate.mean_leeway_rad == pytest.approx(D(2.0))
    assert Estimate(mean_heading_xy=(1.0, 0.0)).mean_leeway_rad == 0.0  # no way on: no leeway
