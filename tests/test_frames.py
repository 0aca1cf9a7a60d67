"""Frame and direction conversions: round trips and independent oracles."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sailcommon.frames import (
    LocalFrame,
    attitude_flu_from_frd,
    attitude_frd_from_flu,
    awa_cw_from_model,
    awa_model_from_cw,
    compass_rad,
    course_over_ground_ned_rad,
    quaternion_from_euler,
    rates_flu_from_frd,
    rates_frd_from_flu,
    velocity_enu_from_ned,
    velocity_ned_from_enu,
    wind_from_compass,
    wind_toward_enu_rad,
    wind_vector_from_compass,
    wind_vector_toward_enu,
    yaw_enu_from_ned,
    yaw_ned_from_enu,
)

angle = st.floats(-10.0, 10.0)


def same_angle(a, b, tol=1e-9):
    return abs(math.remainder(a - b, 2 * math.pi)) < tol


@pytest.mark.parametrize("yaw_enu_deg, compass_deg", [(0, 90), (90, 0), (180, 270), (-90, 180), (45, 45), (-135, 225)])
def test_yaw_to_compass_by_hand(yaw_enu_deg, compass_deg):
    assert math.degrees(compass_rad(yaw_ned_from_enu(math.radians(yaw_enu_deg)))) == pytest.approx(compass_deg)


@given(angle)
def test_yaw_round_trip(yaw):
    assert same_angle(yaw_enu_from_ned(yaw_ned_from_enu(yaw)), yaw)


def test_compass_range():
    assert compass_rad(-1e-12) < 2 * math.pi
    assert compass_rad(2 * math.pi) == 0.0
    assert compass_rad(-math.pi / 2) == pytest.approx(1.5 * math.pi)


def test_the_papers_upwind_wind():
    """--wind 5@-135 blows toward -x/-y, i.e. comes from the north-east: compass 045."""
    wind = wind_vector_toward_enu(5.0, math.radians(-135.0))
    assert wind[0] < 0 and wind[1] < 0
    speed, from_ned = wind_from_compass(wind)
    assert speed == pytest.approx(5.0)
    assert math.degrees(from_ned) == pytest.approx(45.0)


@pytest.mark.parametrize("from_deg, vector", [(0, (0, -1)), (90, (-1, 0)), (180, (0, 1)), (270, (1, 0))])
def test_wind_from_compass_by_hand(from_deg, vector):
    """A northerly (from 0) blows toward the south (-y); an easterly toward the west."""
    np.testing.assert_allclose(wind_vector_from_compass(1.0, math.radians(from_deg)), vector, atol=1e-12)


@given(st.floats(0.01, 40.0), angle)
def test_wind_round_trips(speed, direction):
    vector = wind_vector_from_compass(speed, direction)
    back_speed, back_from = wind_from_compass(vector)
    assert back_speed == pytest.approx(speed)
    assert same_angle(back_from, direction, 1e-7)
    assert same_angle(wind_toward_enu_rad(wind_vector_toward_enu(speed, direction)), direction, 1e-9)


def test_calm_wind_has_direction_zero():
    assert wind_from_compass((0.0, 0.0)) == (0.0, 0.0)


@given(angle)
def test_awa_round_trip_and_sign(awa):
    assert same_angle(awa_model_from_cw(awa_cw_from_model(awa)), awa)
    # Wind from port: positive in the model (counter-clockwise), negative clockwise.
    assert awa_cw_from_model(math.radians(30.0)) == pytest.approx(math.radians(-30.0))


def test_velocity_and_course():
    assert velocity_ned_from_enu(1.0, 2.0, 3.0) == (2.0, 1.0, -3.0)
    assert velocity_enu_from_ned(*velocity_ned_from_enu(1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    assert math.degrees(course_over_ground_ned_rad(0.0, 1.0)) == pytest.approx(90.0)  # moving east
    assert math.degrees(course_over_ground_ned_rad(-1.0, 0.0)) == pytest.approx(180.0)


def rotation(roll, pitch, yaw):
    """ZYX Euler rotation matrix, body to world."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    return rz @ ry @ rx


ENU_TO_NED = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]])
FLU_TO_FRD = np.diag([1, -1, -1])


@given(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), angle)
def test_attitude_conversion_is_the_same_rotation(roll, pitch, yaw):
    """Oracle: R_ned_frd = T R_enu_flu S, with T, S the axis swaps."""
    expected = ENU_TO_NED @ rotation(roll, pitch, yaw) @ FLU_TO_FRD
    np.testing.assert_allclose(rotation(*attitude_frd_from_flu(roll, pitch, yaw)), expected, atol=1e-12)
    back = attitude_flu_from_frd(*attitude_frd_from_flu(roll, pitch, yaw))
    assert back[0] == roll and back[1] == pitch and same_angle(back[2], yaw)


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3))
def test_rates_are_the_same_vector(p, q, r):
    np.testing.assert_allclose(FLU_TO_FRD @ np.array([p, q, r]), rates_frd_from_flu(p, q, r))
    assert rates_flu_from_frd(*rates_frd_from_flu(p, q, r)) == (p, q, r)


@given(st.floats(-1.2, 1.2), st.floats(-1.2, 1.2), angle)
def test_quaternion_matches_the_rotation(roll, pitch, yaw):
    w, x, y, z = quaternion_from_euler(roll, pitch, yaw)
    matrix = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    np.testing.assert_allclose(matrix, rotation(roll, pitch, yaw), atol=1e-12)


HOME = LocalFrame(47.2667, 8.6667, 400.0)


@given(st.floats(-20000, 20000), st.floats(-20000, 20000), st.floats(-5, 5))
def test_local_geodetic_round_trip(east, north, up):
    lat, lon, alt = HOME.to_geodetic(east, north, up)
    back = HOME.to_local(lat, lon, alt)
    np.testing.assert_allclose(back, (east, north, up), atol=1e-6)


def test_geodetic_by_hand():
    """One minute of latitude is one nautical mile, give or take the ellipsoid (1852 m at 45 deg)."""
    lat, lon, _ = HOME.to_geodetic(0.0, 1852.0, 0.0)
    assert (lat - HOME.home_lat_deg) * 60 == pytest.approx(1.0, rel=3e-3)
    assert lon == pytest.approx(HOME.home_lon_deg, abs=1e-9)
    _, lon_east, _ = HOME.to_geodetic(1000.0, 0.0, 0.0)
    assert lon_east > HOME.home_lon_deg


@pytest.mark.parametrize("args", [(91.0, 0.0), (0.0, 181.0), (math.nan, 0.0), (0.0, 0.0, math.inf)])
def test_bad_home_is_refused(args):
    with pytest.raises(ValueError, match="home"):
        LocalFrame(*args)


def test_the_geodetic_conversions_are_pymap3ds_to_the_last_bit():
    """LocalFrame does pymap3d's arithmetic with the home's terms cached (issue 23): not merely close but
    equal, so that no GPS fix (rounded to 1e-7 deg on the wire) rounds otherwise and no run changes."""
    import numpy as np
    import pymap3d

    rng = np.random.default_rng(23)
    for _ in range(2000):
        home = (float(rng.uniform(-80, 80)), float(rng.uniform(-180, 180)), float(rng.uniform(-10, 100)))
        frame = LocalFrame(*home)
        east, north, up = (float(v) for v in rng.uniform(-3000, 3000, 3) * 10 ** rng.uniform(-3, 0))
        assert frame.to_geodetic(east, north, up) == tuple(
            float(v) for v in pymap3d.enu2geodetic(east, north, up, *home)
        )
        point = (home[0] + float(rng.uniform(-0.01, 0.01)), home[1] + float(rng.uniform(-0.01, 0.01)), 3.0)
        assert frame.to_local(*point) == tuple(float(v) for v in pymap3d.geodetic2enu(*point, *home))
