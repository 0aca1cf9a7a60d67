"""Wind (shifts, gusts), sensors and the world transition: pure, seeded, documented units."""

import math

import numpy as np
import pytest

from sailcommon.frames import LocalFrame, awa_cw_from_model, wind_vector_toward_enu
from sailcommon.mavlink_setup import new_link
from sailcommon.simlink import (
    ActuatorCommand,
    ApparentWind,
    Attitude,
    GpsFix,
    SimLinkError,
    decode_actuators,
    decode_attitude,
    decode_gps,
    decode_named_value,
    encode_actuators,
    encode_apparent_wind,
    encode_attitude,
    encode_gps,
    rudder_angle_from_norm,
    rudder_norm_from_angle,
    sail_angle_from_norm,
)
from sitl.environment import (
    GustState,
    WindParams,
    WindShift,
    mean_wind,
    step_gusts,
    true_wind_xy,
)
from sitl.sensors import NORMALS_PER_FRAME, SensorParams
from sitl.world import advance, initial_world, sense

HOME = LocalFrame(47.2667, 8.6667, 0.0)


def test_mean_wind_follows_scheduled_shifts():
    params = WindParams(
        speed_m_s=4.0,
        toward_rad=0.0,
        shifts=(
            WindShift(at_s=100.0, speed_m_s=6.0, toward_rad=math.radians(-30.0), ramp_s=60.0),
            WindShift(at_s=300.0, speed_m_s=2.0, toward_rad=math.radians(170.0), ramp_s=0.0),
        ),
    )
    assert mean_wind(params, 50.0) == (4.0, 0.0)
    speed, toward = mean_wind(params, 130.0)  # half way through the first ramp
    assert speed == pytest.approx(5.0) and math.degrees(toward) == pytest.approx(-15.0)
    assert mean_wind(params, 200.0) == pytest.approx((6.0, math.radians(-30.0)))
    speed, toward = mean_wind(params, 300.0)  # a step
    assert speed == pytest.approx(2.0) and math.degrees(toward) == pytest.approx(170.0)


def test_shift_turns_the_short_way_round():
    params = WindParams(
        speed_m_s=5.0,
        toward_rad=math.radians(170.0),
        shifts=(WindShift(at_s=0.0, speed_m_s=5.0, toward_rad=math.radians(-170.0), ramp_s=20.0),),
    )
    _, toward = mean_wind(params, 10.0)
    assert abs(math.degrees(toward)) == pytest.approx(180.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(speed_m_s=-1.0, toward_rad=0.0),
        dict(speed_m_s=5.0, toward_rad=math.nan),
        dict(speed_m_s=5.0, toward_rad=0.0, gust_tau_s=0.0),
        dict(speed_m_s=5.0, toward_rad=0.0, gust_sigma_m_s=-1.0),
    ],
)
def test_bad_wind_is_refused(kwargs):
    with pytest.raises(ValueError):
        WindParams(**kwargs)


def test_gusts_have_the_stated_intensity_and_time_constant():
    params = WindParams(
        speed_m_s=5.0, toward_rad=0.0, gust_sigma_m_s=1.0, gust_direction_sigma_rad=math.radians(5.0), gust_tau_s=10.0
    )
    rng = np.random.default_rng(3)
    state, speeds, directions = GustState(), [], []
    for _ in range(200_000):
        n = rng.standard_normal(2)
        state = step_gusts(state, params, dt_s=0.1, normal_speed=n[0], normal_direction=n[1])
        speeds.append(state.speed_m_s)
        directions.append(state.direction_rad)
    speeds = np.array(speeds)
    assert np.std(speeds) == pytest.approx(1.0, rel=0.05)
    assert np.std(directions) == pytest.approx(math.radians(5.0), rel=0.05)
    lag = int(10.0 / 0.1)  # autocorrelation at one time constant is 1/e
    correlation = np.corrcoef(speeds[:-lag], speeds[lag:])[0, 1]
    assert correlation == pytest.approx(math.exp(-1.0), abs=0.05)


def test_without_gusts_the_wind_is_the_mean():
    params = WindParams(speed_m_s=5.0, toward_rad=math.radians(-135.0))
    state = step_gusts(GustState(), params, dt_s=0.1, normal_speed=3.0, normal_direction=-2.0)
    assert true_wind_xy(params, state, 0.0) == pytest.approx(wind_vector_toward_enu(5.0, math.radians(-135.0)))


def perfect_sensors(**kwargs):
    return SensorParams(**kwargs).scaled(0.0)


def moving_boat():
    state = np.zeros(14)
    state[[0, 1, 3, 4, 5, 6, 7, 9, 10, 11]] = (30.0, -20.0, 0.1, 0.02, 0.3, 1.0, -0.1, 0.01, 0.02, 0.03)
    return state


def test_perfect_sensors_report_the_truth_in_mavlink_frames():
    world = initial_world(boat_state=moving_boat())
    wind = WindParams(speed_m_s=5.0, toward_rad=math.radians(-90.0))  # from the north
    readings = sense(world, wind=wind, sensors=perfect_sensors(), frame=HOME, normals=np.ones(NORMALS_PER_FRAME))
    att = readings.attitude
    assert att.roll_rad == pytest.approx(0.1) and att.pitch_rad == pytest.approx(-0.02)
    assert att.yaw_ned_rad == pytest.approx(math.pi / 2 - 0.3)
    assert (att.roll_rate_rad_s, att.pitch_rate_rad_s, att.yaw_rate_rad_s) == pytest.approx((0.01, -0.02, -0.03))
    gps = readings.gps
    assert HOME.to_local(gps.lat_deg, gps.lon_deg, gps.alt_m) == pytest.approx((30.0, -20.0, 0.0), abs=1e-6)
    east = 1.0 * math.cos(0.3) + 0.1 * math.sin(0.3)
    north = -0.1 * math.cos(0.3) + 1.0 * math.sin(0.3)
    assert (gps.north_m_s, gps.east_m_s) == pytest.approx((north, east))
    assert gps.fix_type == 3
    # Wind from the north on a boat heading ~73 deg (compass): it comes from the port bow.
    assert readings.wind.awa_cw_rad < 0
    a_x = -5.0 * math.sin(0.3) - 1.0
    a_y = -5.0 * math.cos(0.3) + 0.1
    assert readings.wind.awa_cw_rad == pytest.approx(awa_cw_from_model(math.atan2(-a_y, -a_x)))
    assert readings.wind.aws_m_s == pytest.approx(math.hypot(a_x, a_y))


def test_sensor_rates_follow_the_frame_grid():
    sensors = perfect_sensors(frame_rate_hz=10.0, gps_rate_hz=5.0, wind_rate_hz=2.0)
    world = initial_world(boat_state=moving_boat())
    wind = WindParams(speed_m_s=5.0, toward_rad=0.0)
    gps_frames, wind_frames = [], []
    for index in range(10):
        readings = sense(world, wind=wind, sensors=sensors, frame=HOME, normals=np.zeros(NORMALS_PER_FRAME))
        if readings.gps:
            gps_frames.append(index)
        if readings.wind:
            wind_frames.append(index)
        world = advance(
            world,
            model=_model(),
            wind=wind,
            sensors=sensors,
            rudder_rad=0.0,
            sail_rad=0.5,
            normals=np.zeros(NORMALS_PER_FRAME),
        )
    assert gps_frames == [0, 2, 4, 6, 8]
    assert wind_frames == [0, 5]
    assert world.time_us == 1_000_000


_MODEL = None


def _model():
    global _MODEL
    if _MODEL is None:
        from sitl.model import BoatModel

        _MODEL = BoatModel()
    return _MODEL


def test_noise_has_the_documented_size():
    sensors = SensorParams()
    world = initial_world(boat_state=moving_boat())
    wind = WindParams(speed_m_s=5.0, toward_rad=0.0)
    rng = np.random.default_rng(1)
    headings = [
        sense(
            world, wind=wind, sensors=sensors, frame=HOME, normals=rng.standard_normal(NORMALS_PER_FRAME)
        ).attitude.yaw_ned_rad
        for _ in range(4000)
    ]
    assert np.std(headings) == pytest.approx(math.radians(1.0), rel=0.1)


@pytest.mark.parametrize(
    "kwargs", [dict(frame_rate_hz=3.0), dict(frame_rate_hz=0.0), dict(gps_rate_hz=20.0), dict(awa_sigma_rad=-1.0)]
)
def test_bad_sensor_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        SensorParams(**kwargs)


def test_sensor_messages_round_trip():
    link = new_link(system_id=1, component_id=158)
    fix = GpsFix(
        time_usec=1_200_000,
        lat_deg=47.2667123,
        lon_deg=8.6667456,
        alt_m=0.25,
        north_m_s=0.5,
        east_m_s=-0.25,
        down_m_s=0.01,
    )
    message = link.decode(bytearray(encode_gps(link, fix).pack(link)))
    back = decode_gps(message)
    assert back.lat_deg == pytest.approx(fix.lat_deg, abs=1e-7) and back.north_m_s == pytest.approx(0.5)
    assert message.cog == pytest.approx((math.degrees(math.atan2(-0.25, 0.5)) % 360) * 100, abs=1)
    attitude = Attitude(
        time_usec=1_200_000,
        roll_rad=0.1,
        pitch_rad=-0.02,
        yaw_ned_rad=1.0,
        roll_rate_rad_s=0.01,
        pitch_rate_rad_s=0.0,
        yaw_rate_rad_s=-0.03,
    )
    back = decode_attitude(link.decode(bytearray(encode_attitude(link, attitude).pack(link))))
    assert back.time_usec == 1_200_000 and back.yaw_ned_rad == pytest.approx(1.0)
    names = [
        decode_named_value(link.decode(bytearray(m.pack(link))))
        for m in encode_apparent_wind(link, ApparentWind(time_usec=1_200_000, awa_cw_rad=-0.5, aws_m_s=5.5))
    ]
    assert names == [("AWA_RAD", 1_200_000, pytest.approx(-0.5)), ("AWS_M_S", 1_200_000, pytest.approx(5.5))]


def test_actuator_commands_are_checked_and_clipped():
    link = new_link(system_id=1, component_id=1)
    message = link.decode(
        bytearray(
            encode_actuators(
                link, ActuatorCommand(time_usec=100_000, rudder_norm=1.5, sail_norm=-0.2, lockstep=True)
            ).pack(link)
        )
    )
    command, clipped = decode_actuators(message)
    assert (command.rudder_norm, command.sail_norm, command.lockstep) == (1.0, 0.0, True)
    assert len(clipped) == 2
    bad = link.decode(
        bytearray(encode_actuators(link, ActuatorCommand(time_usec=1, rudder_norm=math.nan, sail_norm=0.5)).pack(link))
    )
    with pytest.raises(SimLinkError, match="non-finite"):
        decode_actuators(bad)


def test_normalised_actuator_scale():
    assert rudder_angle_from_norm(0.5, rudder_max_angle_rad=0.6) == pytest.approx(0.3)
    assert rudder_norm_from_angle(-0.9, rudder_max_angle_rad=0.6) == -1.0
    assert sail_angle_from_norm(2.0, sail_max_angle_rad=1.5) == 1.5
