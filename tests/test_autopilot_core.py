"""The vehicle core in one process: estimation, guidance, modes, failsafes, missions (sensor time only)."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.control.heading import design_heading_gains
from autopilot.core import (
    Mode,
    SensorFrame,
    VehicleState,
    request_arm,
    request_mode,
    set_fence,
    set_mission,
    step,
)
from autopilot.estimation import Estimate, update_gps, update_wind
from autopilot.guidance import GuidanceState, guide
from autopilot.mission import Circle, Fence, point_in_polygon
from autopilot.params import ParameterTable, VehicleParams
from inprocess import HOME, mission_through, polygon, scenario_text
from runner.in_process import run_in_process
from runner.scenario import parse_scenario
from sailcommon.boat import reference_boat_params
from sailcommon.frames import awa_cw_from_model
from sailcommon.mavlink_setup import mavlink
from sailcommon.simlink import ApparentWind, Attitude, GpsFix

M = mavlink
PARAMS = ParameterTable()
BOAT = reference_boat_params()
GAINS = design_heading_gains(BOAT, PARAMS.control)


def frame(
    t_s, *, east=0.0, north=0.0, yaw_ned=math.pi / 2, gps=True, wind=True, awa_cw=-math.pi / 2, aws=5.0, vn=0.0, ve=0.0
):
    t_us = int(round(t_s * 1e6))
    lat, lon, _ = HOME.to_geodetic(east, north, 0.0)
    return SensorFrame(
        attitude=Attitude(
            time_usec=t_us,
            roll_rad=0.0,
            pitch_rad=0.0,
            yaw_ned_rad=yaw_ned,
            roll_rate_rad_s=0.0,
            pitch_rate_rad_s=0.0,
            yaw_rate_rad_s=0.0,
        ),
        gps=GpsFix(time_usec=t_us, lat_deg=lat, lon_deg=lon, alt_m=0.0, north_m_s=vn, east_m_s=ve, down_m_s=0.0)
        if gps
        else None,
        wind=ApparentWind(time_usec=t_us, awa_cw_rad=awa_cw, aws_m_s=aws) if wind else None,
    )


def run_frames(state, frames, *, params=PARAMS, **kwargs):
    outputs = []
    for f in frames:
        state, out = step(state, f, params=params, gains=GAINS, boat=BOAT, **kwargs)
        outputs.append(out)
    return state, outputs


# -- estimation -----------------------------------------------------------------------------


def test_true_wind_from_apparent_wind_and_boat_velocity():
    """Boat heading East at 1 m/s; true wind 5 m/s from the North: apparent from ahead-left."""
    estimate = update_gps(Estimate(), frame(0.0, ve=1.0).gps)
    estimate = dataclasses.replace(estimate, yaw_rad=0.0)
    true = np.array([0.0, -5.0])
    apparent = true - np.array([1.0, 0.0])  # air relative to the boat, blowing toward
    awa_model = math.atan2(-apparent[1], -apparent[0])  # yaw 0: body = world
    reading = ApparentWind(time_usec=0, awa_cw_rad=awa_cw_from_model(awa_model), aws_m_s=float(np.hypot(*apparent)))
    estimate = update_wind(estimate, reading, tau_s=10.0)
    assert estimate.true_wind_xy_m_s == pytest.approx((0.0, -5.0), abs=1e-9)


def test_wind_is_filtered_on_the_circle():
    """Alternating readings from 350 and 10 degrees average to North, not South."""
    estimate = dataclasses.replace(Estimate(), yaw_rad=0.0)
    for i in range(1000):  # 100 s = 10 time constants: the start value is forgotten
        from_deg = 350.0 if i % 2 else 10.0
        awa_cw = math.radians(from_deg - 90.0)  # boat heading East (compass 90)
        estimate = update_wind(
            estimate, ApparentWind(time_usec=i * 100_000, awa_cw_rad=awa_cw, aws_m_s=5.0), tau_s=10.0
        )
    toward = math.degrees(estimate.true_wind_toward_rad)
    assert toward == pytest.approx(-90.0, abs=1.0)  # blowing South: from the North


# -- guidance -------------------------------------------------------------------------------

NAV = VehicleParams()


def test_downwind_with_no_obstacle_steers_straight_at_the_target():
    out, _ = guide(
        GuidanceState(),
        position_xy_m=(0.0, 0.0),
        start_xy_m=(0.0, 0.0),
        target_xy_m=(100.0, 40.0),
        wind_toward_rad=math.atan2(40, 100),
        heading_rad=0.0,
        t_s=0.0,
        params=NAV,
    )
    assert out.course_rad == pytest.approx(math.atan2(40, 100))
    assert not out.tacked


@settings(max_examples=200, deadline=None)
@given(
    tx=st.floats(-200, 200),
    ty=st.floats(-200, 200),
    px=st.floats(-50, 50),
    py=st.floats(-50, 50),
    wind=st.floats(-math.pi, math.pi),
    heading=st.floats(-math.pi, math.pi),
)
def test_guidance_never_points_into_the_no_go_zone(tx, ty, px, py, wind, heading):
    out, _ = guide(
        GuidanceState(),
        position_xy_m=(px, py),
        start_xy_m=(0.0, 0.0),
        target_xy_m=(tx, ty),
        wind_toward_rad=wind,
        heading_rad=heading,
        t_s=0.0,
        params=NAV,
    )
    twa = math.remainder(out.course_rad - (wind + math.pi), 2 * math.pi)
    assert abs(twa) >= NAV.nav_no_go_rad - 1e-9


def test_beating_tacks_at_the_corridor_and_not_too_often():
    wind = -math.pi / 2  # blowing South: the target North is dead upwind
    state = GuidanceState()
    out, state = guide(
        state,
        position_xy_m=(0.0, 0.0),
        start_xy_m=(0.0, 0.0),
        target_xy_m=(0.0, 200.0),
        wind_toward_rad=wind,
        heading_rad=math.radians(45),
        t_s=0.0,
        params=NAV,
    )
    assert state.beating and out.course_rad == pytest.approx(math.radians(45))  # the tack nearer the heading
    # Out of the corridor on the side this tack leads to (right of a northbound track): tack.
    out, state = guide(
        state,
        position_xy_m=(NAV.nav_corridor_m + 1, 50.0),
        start_xy_m=(0.0, 0.0),
        target_xy_m=(0.0, 200.0),
        wind_toward_rad=wind,
        heading_rad=math.radians(45),
        t_s=20.0,
        params=NAV,
    )
    assert out.tacked and out.course_rad == pytest.approx(math.radians(135))
    # Out on the other side a few seconds later: the minimum tack interval holds the tack.
    out, state = guide(
        state,
        position_xy_m=(-NAV.nav_corridor_m - 1, 60.0),
        start_xy_m=(0.0, 0.0),
        target_xy_m=(0.0, 200.0),
        wind_toward_rad=wind,
        heading_rad=math.radians(135),
        t_s=25.0,
        params=NAV,
    )
    assert not out.tacked


# -- modes, arming, failsafes ---------------------------------------------------------------


def test_prearm_needs_gps_and_wind_and_auto_needs_a_mission():
    state, _ = run_frames(VehicleState(), [frame(0.1 * i, gps=False, wind=False) for i in range(5)])
    _, result, text = request_arm(state, arm=True, force=False, params=PARAMS)
    assert result == M.MAV_RESULT_DENIED and "no GPS fix" in text and "wind sensor not alive" in text
    state, _ = run_frames(state, [frame(1.0 + 0.1 * i) for i in range(3)])
    _, result, text = request_mode(state, Mode.AUTO, PARAMS)
    assert result == M.MAV_RESULT_DENIED and "mission" in text
    state, result, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    assert result == M.MAV_RESULT_ACCEPTED and state.armed


def test_hold_eases_the_sail_and_centres_the_rudder():
    state, _ = run_frames(VehicleState(), [frame(0.1 * i) for i in range(3)])
    state, _, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    _, outs = run_frames(state, [frame(0.3)])
    assert outs[0].rudder_rad == 0.0 and outs[0].sail_rad == PARAMS.control.sail_max_rad


def armed_in_auto(points=((40.0, 40.0),)):
    state = set_mission(VehicleState(), mission_through(list(points)))
    state, _ = run_frames(state, [frame(0.1 * i) for i in range(3)])
    state, _, _ = request_mode(state, Mode.AUTO, PARAMS)
    state, result, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    assert result == M.MAV_RESULT_ACCEPTED
    return state


def test_gps_loss_is_a_failsafe_and_resumes():
    state = armed_in_auto()
    state, outs = run_frames(state, [frame(0.3 + 0.1 * i, gps=False) for i in range(25)])
    texts = [e.text for out in outs for e in out.events]
    assert any("Failsafe: GPS lost" in t for t in texts)
    assert outs[-1].rudder_rad == 0.0 and outs[-1].sail_rad == PARAMS.control.sail_max_rad
    state, outs = run_frames(state, [frame(3.0)])
    assert any("GPS back" in e.text for e in outs[0].events) and state.failsafe is None and state.mode == Mode.AUTO


def test_fence_breach_triggers_rtl():
    state = armed_in_auto()
    lat, lon, _ = HOME.to_geodetic(10.0, 0.0, 0.0)
    state = set_fence(state, Fence(circles=(Circle(lat, lon, 5.0, inclusion=False),)))
    state, outs = run_frames(state, [frame(0.5, east=10.0, north=1.0)])
    assert any("Fence breach: inside exclusion circle 1, RTL" in e.text for e in outs[0].events)
    assert state.mode == Mode.RTL


@pytest.mark.parametrize("action, mode", [(0, Mode.AUTO), (1, Mode.RTL), (2, Mode.HOLD)])
def test_ground_station_loss_action(action, mode):
    params = PARAMS.with_value("FS_GCS_ACTION", action)
    state = armed_in_auto()
    state, outs = run_frames(state, [frame(0.5, east=50.0)], params=params, gcs_lost=True)  # away from home
    assert any("ground station lost" in e.text for e in outs[0].events)
    assert state.mode == mode


# -- missions in one process with the simulated world -------------------------------------


def sail(text: str):
    """A scenario (TOML) sailed by the runner's in-process backend: -> (record, its true track)."""
    record = run_in_process(parse_scenario(text, source="test.toml"))
    running = record.truth[record.truth[:, 0] >= record.release_s]
    return record, running[:, 1:3]


def test_a_dead_upwind_waypoint_is_reached_by_tacking():
    record, track = sail(scenario_text(points=[(40.0, 40.0)], wind="5@-135"))
    assert [seq for _, seq in record.reached] == [1]
    assert sum(1 for text in record.texts if text == "Tack") >= 1
    assert np.hypot(*(track[-1] - (40.0, 40.0))) < 5.0 + 3.0  # acceptance radius + GPS error (1 m sigma per axis)


def test_in_process_runs_are_deterministic():
    text = scenario_text(points=[(40.0, 40.0), (80.0, 10.0)], wind="5@-135", seed=5)
    (first, first_track), (second, second_track) = sail(text), sail(text)
    assert first_track.tobytes() == second_track.tobytes() and first.reached == second.reached


def test_guided_goes_to_the_point_then_loiters():
    from autopilot.core import set_guided_target

    state = armed_in_auto()
    lat, lon, _ = HOME.to_geodetic(30.0, 0.0, 0.0)
    state, result, _ = set_guided_target(state, lat, lon)
    assert result == M.MAV_RESULT_ACCEPTED and state.mode == Mode.GUIDED
    state, _ = run_frames(state, [frame(0.5)])
    assert state.target_xy == pytest.approx((30.0, 0.0), abs=1e-6)
    state, outs = run_frames(state, [frame(0.6, east=28.0)])
    assert state.mode == Mode.LOITER and any("arrived" in e.text for e in outs[0].events)
    _, result, _ = set_guided_target(state, math.nan, lon)
    assert result == M.MAV_RESULT_DENIED


def test_rtl_returns_to_the_launch_point():
    state = armed_in_auto()
    state, _, _ = request_mode(state, Mode.RTL, PARAMS)
    state, _ = run_frames(state, [frame(0.5, east=60.0, north=20.0)])
    assert state.target_xy == pytest.approx((0.0, 0.0), abs=1e-6)  # armed at the origin


# -- fences in guidance and planning --------------------------------------------------------


def test_fence_zones_become_planner_walls_and_circles():
    from autopilot.core import INCLUSION_CIRCLE_SIDES, fence_obstacles
    from autopilot.planner.problem import CircleObstacle, WallObstacle, clearance_along

    state = armed_in_auto()
    lat, lon, _ = HOME.to_geodetic(0.0, 0.0, 0.0)
    square = [(20.0, -5.0), (30.0, -5.0), (30.0, 5.0), (20.0, 5.0)]
    state = set_fence(
        state,
        Fence(
            circles=(Circle(lat, lon, 100.0, inclusion=True), Circle(lat, lon, 3.0, inclusion=False)),
            polygons=(polygon(square, inclusion=False),),
        ),
    )
    state, _ = run_frames(state, [frame(0.5)])
    obstacles = fence_obstacles(state)
    walls = [o for o in obstacles if isinstance(o, WallObstacle)]
    assert [o for o in obstacles if isinstance(o, CircleObstacle)] == [
        CircleObstacle(pytest.approx(0.0, abs=1e-6), pytest.approx(0.0, abs=1e-6), 3.0)
    ]
    assert len(walls) == INCLUSION_CIRCLE_SIDES + 4
    ring = np.array([[w.ax_m, w.ay_m] for w in walls[:INCLUSION_CIRCLE_SIDES]])
    np.testing.assert_allclose(np.hypot(*ring.T), 100.0, atol=0.01)  # the inscribed polygon's corners
    square_walls = tuple(walls[INCLUSION_CIRCLE_SIDES:])
    assert clearance_along(np.array([[25.0, 0.0], [25.0, 0.0]]), square_walls) == pytest.approx(5.0, abs=0.01)


def test_the_planned_mission_keeps_out_of_an_exclusion_polygon_and_inside_the_inclusion():
    block = [(15.0, 10.0), (30.0, 10.0), (30.0, 30.0), (15.0, 30.0)]  # across the straight line to (40, 40)
    field = [(-20.0, -20.0), (70.0, -20.0), (70.0, 70.0), (-20.0, 70.0)]
    record, track = sail(scenario_text(points=[(40.0, 40.0)], wind="5@-135", polygons=[(block, False), (field, True)]))
    assert [seq for _, seq in record.reached] == [1]
    assert not any(point_in_polygon(tuple(p), block) for p in track)
    assert all(point_in_polygon(tuple(p), field) for p in track)
    assert not any("Fence breach" in text for text in record.texts)


def test_the_baseline_guidance_never_sails_into_an_exclusion_polygon():
    block = [(25.0, 25.0), (55.0, 25.0), (55.0, 55.0), (25.0, 55.0)]  # the waypoint lies beyond it, downwind
    record, track = sail(
        scenario_text(points=[(70.0, 70.0)], wind="5@45", polygons=[(block, False)], planner="baseline", time_s=300)
    )
    assert not any(point_in_polygon(tuple(p), block) for p in track)
    assert any("Fence guard: steering clear" in text for text in record.texts)


def test_plan_requests_carry_the_next_waypoint_until_the_last():
    from inprocess import waypoint

    state = armed_in_auto(points=((40.0, 0.0), (40.0, 30.0)))
    state, outs = run_frames(state, [frame(0.3)])
    request = outs[0].plan_request
    assert request.goal_xy_m == pytest.approx((40.0, 0.0), abs=0.01)
    assert request.next_goal_xy_m == pytest.approx((40.0, 30.0), abs=0.01)
    state, outs = run_frames(state, [frame(6.0, east=40.0, north=1.0)])  # waypoint 1 reached: the last leg
    assert outs[0].reached_seq == (1,) and outs[0].plan_request.next_goal_xy_m is None
    held = set_mission(
        state, (*mission_through([(40.0, 0.0)])[:1], waypoint(1, 40.0, 0.0, param1=10.0), waypoint(2, 40.0, 30.0))
    )
    state, outs = run_frames(held, [frame(12.0)])
    assert outs[0].plan_request.next_goal_xy_m is None  # a hold at waypoint 1: it stops there


# -- ARMING_CHECK, CTL_PERIOD_S, parameter write-back -------------------------------------------


def test_arming_check_enables_the_checks_by_their_ardupilot_bits():
    blind, _ = run_frames(VehicleState(), [frame(0.1 * i, gps=False, wind=False) for i in range(5)])
    for value, refused in (
        (1, ["no GPS fix", "wind sensor not alive"]),
        (0, []),
        (8, ["no GPS fix"]),
        (512, ["wind sensor not alive"]),
        (8 + 512, ["no GPS fix", "wind sensor not alive"]),
    ):
        params = PARAMS.with_value("ARMING_CHECK", value)
        _, result, text = request_arm(blind, arm=True, force=False, params=params)
        assert (result == M.MAV_RESULT_ACCEPTED) == (not refused), (value, text)
        for reason in refused:
            assert reason in text
    ready, _ = run_frames(VehicleState(), [frame(0.1 * i) for i in range(3)])
    in_auto = dataclasses.replace(ready, mode=Mode.AUTO)  # as if the mission were cleared in AUTO
    assert request_arm(in_auto, arm=True, force=False, params=PARAMS)[1] == M.MAV_RESULT_DENIED
    without_mission_check = PARAMS.with_value("ARMING_CHECK", 8 + 512)
    assert request_arm(in_auto, arm=True, force=False, params=without_mission_check)[1] == M.MAV_RESULT_ACCEPTED


def test_the_heading_loop_runs_every_ctl_period_and_holds_the_rudder_between():
    state = armed_in_auto()
    params = PARAMS.with_value("CTL_PERIOD_S", 0.3)
    headings = [math.pi / 2 + 0.3 * math.sin(i) for i in range(12)]  # a heading that keeps changing
    rudders = []
    for i, yaw in enumerate(headings):
        state, out = step(state, frame(0.3 + 0.1 * (i + 1), yaw_ned=yaw, ve=0.5), params=params, gains=GAINS, boat=BOAT)
        rudders.append(out.rudder_rad)
    changes = [i for i in range(1, len(rudders)) if rudders[i] != rudders[i - 1]]
    assert changes and all((b - a) % 3 == 0 for a, b in itertools.pairwise(changes))  # every third frame only
    _, outs = run_frames(armed_in_auto(), [frame(0.4 + 0.1 * i, yaw_ned=y, ve=0.5) for i, y in enumerate(headings)])
    every = [o.rudder_rad for o in outs]
    assert sum(1 for a, b in itertools.pairwise(every) if a != b) > len(changes)  # the default: every frame


def test_a_parameter_read_as_float32_can_be_written_back():
    read_back = float(np.float32(PARAMS.get("SAIL_MAX_RAD")))  # 1.5707963705 > pi/2, the rule's bound
    assert read_back > math.pi / 2
    assert PARAMS.with_value("SAIL_MAX_RAD", read_back) == PARAMS
    with pytest.raises(Exception, match="breaks the rule"):
        PARAMS.with_value("SAIL_MAX_RAD", 1.6)


def _reached_going_by(offset_east_m: float, *, pass_m: float, past_north_m: float = 2.0):
    """A leg north from (0, 0) to (0, 40); the boat goes by the waypoint offset_east_m to the side, ending
    past_north_m beyond the line through it square to the leg. -> the seqs reported reached."""
    params = PARAMS.with_value("NAV_PASS_M", pass_m)
    state = armed_in_auto([(0.0, 40.0), (0.0, 80.0)])
    state, _ = run_frames(state, [frame(0.3)], params=params)  # the leg starts where the boat is: (0, 0)
    steps = int(round((10.0 + past_north_m) / 0.5))
    frames = [frame(0.4 + 0.1 * i, east=offset_east_m, north=30.0 + i * 0.5, yaw_ned=0.0) for i in range(steps + 1)]
    _, outputs = run_frames(state, frames, params=params)
    return [seq for out in outputs for seq in out.reached_seq]


def test_a_waypoint_passed_abeam_counts_as_reached_as_in_ardupilot_rover():
    assert _reached_going_by(8.0, pass_m=15.0) == [1]  # outside the 5 m circle, but past the line: reached
    assert _reached_going_by(8.0, pass_m=0.0) == []  # the circle only
    assert _reached_going_by(20.0, pass_m=15.0) == []  # went by too far off: not reached, it turns back
    assert _reached_going_by(8.0, pass_m=15.0, past_north_m=-1.0) == []  # not yet abeam
    assert _reached_going_by(3.0, pass_m=0.0, past_north_m=-2.5) == [1]  # the circle, before the line
