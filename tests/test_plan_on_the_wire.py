"""The plan being flown on the wire (TRAJECTORY_REPRESENTATION_WAYPOINTS) and back in the ground station's
status: an oracle from a plan whose corners are known."""

import dataclasses
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.core import VehicleState
from autopilot.estimation import Estimate
from autopilot.planner.problem import Plan
from autopilot.telemetry import PLAN_POINTS, home_position, plan_corners, plan_waypoints
from groundstation.status import snapshot
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import new_link

LINK = new_link(system_id=1, component_id=1)


def zigzag_plan(courses_deg, *, dt_s=2.0, speed_m_s=1.0):
    courses = np.radians(np.array(courses_deg, dtype=float))
    steps = dt_s * speed_m_s * np.column_stack([np.cos(courses), np.sin(courses)])
    start = np.array([10.0, 5.0])
    xy = np.vstack([start, start + np.cumsum(steps, axis=0)])
    return Plan(
        t_s=dt_s * np.arange(len(courses) + 1), xy_m=xy, course_rad=courses, success=True, status="ok", solve_s=0.01
    )


def test_corners_are_where_the_course_changes():
    plan = zigzag_plan([45, 45, 45, 135, 135, 45, 45, 45])
    assert plan_corners(plan, 0.0) == [0, 3, 5, 8]  # now, two tacks, the end: exact
    assert plan_corners(plan, 7.0) == [3, 5, 8]  # past the first tack
    many = zigzag_plan([45, 135] * 5)
    assert len(plan_corners(many, 0.0)) == PLAN_POINTS  # nine corners: the nearest are kept
    assert plan_corners(many, 0.0) == [0, 1, 2, 3, 4]


def test_the_plan_comes_back_in_metres_from_home():
    plan = zigzag_plan([45, 45, 45, 135, 135, 45, 45, 45])
    origin = LocalFrame(47.2667, 8.6667, 0.0)
    state = VehicleState(
        estimate=Estimate(origin=origin), plan=plan, plan_t_s=100.0, last_frame_s=100.5, home_xy=(3.0, -4.0)
    )
    message = plan_waypoints(LINK, state)
    assert message is not None and message.valid_points == 4
    # NED: x North, y East of the origin; the plan's own ENU points.
    np.testing.assert_allclose(message.pos_x[:4], plan.xy_m[[0, 3, 5, 8], 1], atol=1e-4)
    np.testing.assert_allclose(message.pos_y[:4], plan.xy_m[[0, 3, 5, 8], 0], atol=1e-4)
    assert math.isnan(message.pos_x[4]) and message.command[4] == 65535
    assert abs(math.degrees(message.pos_yaw[0]) - 45.0) < 1e-3  # compass: 45 deg ENU is North-East
    received = new_link(system_id=255, component_id=0).decode(bytearray(message.pack(LINK)))
    home = new_link(system_id=255, component_id=0).decode(bytearray(home_position(LINK, state).pack(LINK)))
    status = snapshot(
        {"TRAJECTORY_REPRESENTATION_WAYPOINTS": received, "HOME_POSITION": home},
        now_s=10.0,
        heard_s={"TRAJECTORY_REPRESENTATION_WAYPOINTS": 9.5},
        vehicle_type=None,
        autopilot=None,
    )
    expected = plan.xy_m[[0, 3, 5, 8]] - np.array([3.0, -4.0])
    np.testing.assert_allclose(np.array(status.plan_xy_m), expected, atol=1e-3)
    stale = snapshot(
        {"TRAJECTORY_REPRESENTATION_WAYPOINTS": received, "HOME_POSITION": home},
        now_s=20.0,
        heard_s={"TRAJECTORY_REPRESENTATION_WAYPOINTS": 9.5},
        vehicle_type=None,
        autopilot=None,
    )
    assert stale.plan_xy_m is None  # the vehicle stopped sending it


def test_no_plan_no_message():
    plan = zigzag_plan([45] * 4)
    assert plan_waypoints(LINK, VehicleState()) is None
    expired = VehicleState(plan=plan, plan_t_s=0.0, last_frame_s=plan.t_s[-1] + 1.0)
    assert plan_waypoints(LINK, expired) is None
    assert plan_waypoints(LINK, dataclasses.replace(expired, last_frame_s=1.0)) is not None


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, 30),
    st.floats(0.1, 10.0),
    st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from([0.0, 1.0, 2.0]),
)
def test_the_interval_a_time_falls_in_is_numpy_searchsorteds(steps, dt_s, elapsed_s):
    """Plan.interval_at (bisect, for speed) against numpy's searchsorted (its oracle), ends and NaN included."""
    t = np.arange(steps + 1) * dt_s
    plan = Plan(t_s=t, xy_m=np.zeros((steps + 1, 2)), course_rad=np.zeros(steps), success=True, status="", solve_s=0.0)
    for elapsed in (elapsed_s, elapsed_s * dt_s):
        expected = int(np.clip(np.searchsorted(t, elapsed, side="right") - 1, 0, steps - 1))
        assert plan.interval_at(elapsed) == expected
