"""The LQR-designed heading PID: design oracle, wrap, saturation, anti-windup, bad input."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.heading import (
    HeadingControllerState,
    design_heading_gains,
    update_heading,
)
from autopilot.control.params import ControlParams, load_control_params
from sailcommon.boat import ParamsError, reference_boat_params

BOAT = reference_boat_params()
PARAMS = ControlParams()
GAINS = design_heading_gains(BOAT, PARAMS)
MOVING = dict(yaw_rate_rad_s=0.0, speed_m_s=1.0, roll_rad=0.0, drift_rad=0.0, dt_s=0.1)


def update(state=HeadingControllerState(), **kwargs):
    inputs = {**MOVING, **kwargs}
    return update_heading(state, gains=GAINS, params=PARAMS, **inputs)


def test_gains_solve_the_riccati_equation():
    a = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / BOAT.yaw_time_constant_s, 0.0], [-1.0, 0.0, 0.0]])
    b = np.array([[0.0], [1.0], [1.0]])
    q = np.diag([0.1, 1.0, 0.3])
    r = 30.0
    k = np.array([[GAINS.k_p, GAINS.k_d, -GAINS.k_i]])
    p = scipy.linalg.solve_continuous_are(a, b, q, np.array([[r]]))
    np.testing.assert_allclose(k, b.T @ p / r, rtol=1e-12)
    residual = a.T @ p + p @ a - p @ b @ b.T @ p / r + q
    assert np.max(np.abs(residual)) < 1e-10
    assert np.all(np.linalg.eigvals(a - b @ k).real < 0)  # the design is stable
    # Analytic check: the integral gain of this design is sqrt(q_integral / r).
    assert math.isclose(GAINS.k_i, math.sqrt(0.3 / 30.0), rel_tol=1e-9)


def test_plant_gain_from_boat_parameters():
    assert math.isclose(GAINS.plant_gain, 1.24 * 0.13 * math.pi * 1000.0 / 1066.0, rel_tol=1e-12)
    heavier = design_heading_gains(BOAT.replace(moi_z_kg_m2=2132.0), PARAMS)
    assert math.isclose(heavier.plant_gain, GAINS.plant_gain / 2, rel_tol=1e-12)


def test_heading_error_wraps_across_pi():
    """From 179 deg to -179 deg is 2 degrees to port (counter-clockwise), not 358 to starboard."""
    command = update(heading_ref_rad=math.radians(-179.0), heading_rad=math.radians(179.0))
    assert math.isclose(command.heading_error_rad, math.radians(2.0), rel_tol=1e-9)
    assert command.rudder_ref_rad < 0  # negative rudder turns counter-clockwise
    assert not command.saturated
    mirror = update(heading_ref_rad=math.radians(179.0), heading_rad=math.radians(-179.0))
    assert math.isclose(mirror.rudder_ref_rad, -command.rudder_ref_rad, rel_tol=1e-9)


def test_control_law_by_hand():
    command = update(
        heading_ref_rad=0.1, heading_rad=0.0, yaw_rate_rad_s=0.02, speed_m_s=1.5, roll_rad=0.1, drift_rad=0.01, dt_s=0.3
    )
    integral = 0.3 * (0.1 - 0.01)
    expected = -(GAINS.k_p * 0.1 + GAINS.k_i * integral - GAINS.k_d * 0.02) / (
        GAINS.plant_gain * 1.5**2 * math.cos(0.1)
    )
    assert math.isclose(command.rudder_ref_rad, expected, rel_tol=1e-12)
    assert math.isclose(command.state.integral_rad_s, integral, rel_tol=1e-12)


def test_zero_interval_does_not_integrate():
    state = HeadingControllerState(integral_rad_s=0.05)
    command = update(state, heading_ref_rad=0.1, heading_rad=0.0, dt_s=0.0)
    assert command.valid
    assert command.state.integral_rad_s == 0.05


def test_boat_at_rest_gets_a_finite_saturated_rudder():
    command = update(heading_ref_rad=1.0, heading_rad=0.0, speed_m_s=0.0)
    assert command.valid and command.saturated
    assert command.rudder_ref_rad == -PARAMS.rudder_limit_rad


def test_anti_windup_resets_the_integral_to_the_limit():
    state = HeadingControllerState(integral_rad_s=50.0)  # wound up far beyond the limit
    command = update(state, heading_ref_rad=0.5, heading_rad=0.0, speed_m_s=0.8, yaw_rate_rad_s=0.01, roll_rad=0.2)
    assert command.saturated
    schedule = GAINS.plant_gain * 0.8**2 * math.cos(0.2)
    unclipped = -(GAINS.k_p * 0.5 + GAINS.k_i * command.state.integral_rad_s - GAINS.k_d * 0.01) / schedule
    assert math.isclose(unclipped, command.rudder_ref_rad, rel_tol=1e-12)
    assert abs(command.rudder_ref_rad) == PARAMS.rudder_limit_rad


@pytest.mark.parametrize(
    "field", ["heading_ref_rad", "heading_rad", "yaw_rate_rad_s", "speed_m_s", "roll_rad", "drift_rad", "dt_s"]
)
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_input_holds_the_last_command(field, bad):
    state = HeadingControllerState(integral_rad_s=0.2, rudder_ref_rad=0.07)
    inputs = {**MOVING, "heading_ref_rad": 0.3, "heading_rad": 0.0, field: bad}
    command = update_heading(state, gains=GAINS, params=PARAMS, **inputs)
    assert not command.valid
    assert command.rudder_ref_rad == 0.07
    assert command.state == state


def test_negative_interval_is_invalid():
    command = update(heading_ref_rad=0.3, heading_rad=0.0, dt_s=-0.1)
    assert not command.valid and command.rudder_ref_rad == 0.0


@given(
    ref=st.floats(-10, 10),
    heading=st.floats(-10, 10),
    rate=st.floats(-2, 2),
    speed=st.floats(0, 5),
    roll=st.floats(-1.5, 1.5),
    drift=st.floats(-1, 1),
    integral=st.floats(-100, 100),
)
def test_rudder_is_always_within_the_limit(ref, heading, rate, speed, roll, drift, integral):
    command = update(
        HeadingControllerState(integral_rad_s=integral),
        heading_ref_rad=ref,
        heading_rad=heading,
        yaw_rate_rad_s=rate,
        speed_m_s=speed,
        roll_rad=roll,
        drift_rad=drift,
    )
    assert command.valid
    # No apparent wind given: never past the normal limit (the boost needs the boat outside a tack).
    assert abs(command.rudder_ref_rad) <= PARAMS.rudder_limit_rad
    assert math.isfinite(command.state.integral_rad_s)


def test_control_params_file_states_only_what_it_changes(tmp_path):
    path = tmp_path / "tune.toml"
    path.write_text("[control]\nlqr_r = 10.0\n")
    params = load_control_params(path)
    assert params.lqr_r == 10.0 and params.rudder_limit_rad == PARAMS.rudder_limit_rad
    path.write_text("[control]\nrudder_limit_rad = 3.0\n")
    with pytest.raises(
        ParamsError, match=r"'rudder_limit_rad' = 3\.0 \[rad\] breaks the rule: must be > 0 and <= 1\.5708"
    ):
        load_control_params(path)
    path.write_text("[control]\nrudder_limt_rad = 0.2\n")
    with pytest.raises(ParamsError, match="unknown key"):
        load_control_params(path)


def test_control_params_validate_on_construction():
    with pytest.raises(ParamsError, match="heading_period_s"):
        dataclasses.replace(PARAMS, heading_period_s=0.0)


# The seaway filters and the helm relief.

from autopilot.control.heading import low_pass  # noqa: E402


def test_low_pass_is_the_exact_first_order_filter():
    """Oracle: for a held input the filter 1/(tau s + 1) gives 1 - exp(-t/tau); DC gain 1; no history passes through."""
    tau, dt = 3.0, 0.1
    y = 0.0
    for step in range(1, 301):
        y = low_pass(y, 1.0, dt_s=dt, tau_s=tau)
        assert y == pytest.approx(1.0 - math.exp(-step * dt / tau), rel=1e-12)
    assert low_pass(math.nan, 0.7, dt_s=dt, tau_s=tau) == 0.7
    assert low_pass(0.2, 0.7, dt_s=dt, tau_s=0.0) == 0.7
    # Sampled sinusoid at the wave encounter frequency: amplitude 1 / sqrt(1 + (w tau)^2) in steady state.
    w, y, peak = 1.7, 0.0, 0.0
    for step in range(6000):
        y = low_pass(y, math.sin(w * step * 0.01), dt_s=0.01, tau_s=tau)
        if step > 3000:
            peak = max(peak, abs(y))
    assert peak == pytest.approx(1.0 / math.sqrt(1.0 + (w * tau) ** 2), rel=0.02)


def test_filters_pass_a_steady_input_unchanged():
    """In steady sailing the filtered speed and leeway equal the measured ones: calm-water behaviour is the spec's."""
    state = HeadingControllerState()
    for _ in range(50):
        command = update(state, heading_ref_rad=0.1, heading_rad=0.1, speed_m_s=0.8, drift_rad=0.05)
        state = command.state
    assert state.speed_m_s == pytest.approx(0.8, rel=1e-12)
    assert state.drift_rad == pytest.approx(0.05, rel=1e-12)


def test_leeway_correction_is_limited():
    """A wave that stops the boat makes the drift angle meaningless (up to 180 deg): the integral sees at most the limit."""
    command = update(heading_ref_rad=0.0, heading_rad=0.0, drift_rad=math.pi * 0.99, dt_s=0.1)
    assert command.state.integral_rad_s == pytest.approx(-0.1 * PARAMS.drift_limit_rad, rel=1e-12)


def test_a_brief_saturation_on_course_holds_the_integral():
    """A wave's yaw rate saturates the rudder near the course: the integral (the mean helm) is kept, not reset."""
    state = HeadingControllerState(integral_rad_s=0.3, speed_m_s=0.8)
    command = update(state, heading_ref_rad=0.02, heading_rad=0.0, yaw_rate_rad_s=0.3, speed_m_s=0.8)
    assert command.saturated
    assert command.state.integral_rad_s == 0.3
    # Far off course (a course change) the spec's reset applies.
    far = update(state, heading_ref_rad=1.0, heading_rad=0.0, speed_m_s=0.8)
    assert far.saturated and far.state.integral_rad_s != pytest.approx(0.3 + 0.1 * 1.0)


def test_helm_relief_comes_in_under_heavy_helm_and_out_slowly():
    heavy = HeadingControllerState(helm_rad=-PARAMS.rudder_limit_rad)
    command = update(heavy, heading_ref_rad=0.5, heading_rad=0.0, dt_s=1.0)  # saturated: full helm
    assert command.state.sail_relief_rad == pytest.approx(PARAMS.sail_helm_relief_rate_rad_s * 1.0, rel=0.05)
    light = HeadingControllerState(helm_rad=0.0, sail_relief_rad=0.3)
    command = update(light, heading_ref_rad=0.0, heading_rad=0.0, dt_s=1.0)
    assert 0.3 - PARAMS.sail_helm_release_rate_rad_s * 1.0 <= command.state.sail_relief_rad < 0.3
    mid = HeadingControllerState(helm_rad=0.5 * PARAMS.rudder_limit_rad, sail_relief_rad=0.3)
    assert update(mid, heading_ref_rad=0.0, heading_rad=0.0, dt_s=0.1).state.sail_relief_rad > 0.29


def test_every_weight_a_ground_station_can_set_gives_a_working_controller():
    """The corners of the weights' ranges (and the speed floor's): the design succeeds with finite gains."""
    import dataclasses
    import itertools

    from sailcommon.params import specs

    rules = specs(ControlParams)
    names = ("lqr_q_heading", "lqr_q_yaw_rate", "lqr_q_integral", "lqr_r", "min_control_speed_m_s")
    corners = [(rules[n].minimum, rules[n].maximum) for n in names]
    assert all(low is not None and high is not None for low, high in corners)
    for values in itertools.product(*corners):
        params = dataclasses.replace(ControlParams(), **dict(zip(names, values, strict=True)))
        gains = design_heading_gains(BOAT, params)
        numbers = [v for v in dataclasses.astuple(gains) if isinstance(v, float)]
        assert numbers and all(math.isfinite(v) for v in numbers), values


# The rudder past its normal limit while the sail overpowers it (ControlParams.rudder_boost_*).
LIMIT, BOOST = PARAMS.rudder_limit_rad, PARAMS.rudder_boost_limit_rad
ROUNDING_UP = dict(heading_ref_rad=0.8, heading_rad=0.0, speed_m_s=0.7, apparent_wind_angle_rad=math.radians(80.0))
# The course lies 46 deg to port (CCW), so the law wants a negative rudder (a positive one turns clockwise),
# and the boat swings clockwise (yaw rate < 0) against the rudder already on its stop.


def overpowered_for(seconds: float, **changes) -> HeadingControllerState:
    state = HeadingControllerState(rudder_ref_rad=-LIMIT)
    for _ in range(round(seconds / 0.1)):
        state = update(state, **{**ROUNDING_UP, "yaw_rate_rad_s": -0.05, **changes}).state
    return state


def test_an_overpowered_rudder_goes_past_its_limit_after_the_delay_and_no_further():
    early = update(overpowered_for(0.2), **ROUNDING_UP, yaw_rate_rad_s=-0.05)
    assert early.rudder_ref_rad == pytest.approx(-LIMIT)  # the first moments of any turn swing the old way
    late = update(overpowered_for(PARAMS.rudder_boost_after_s + 0.2), **ROUNDING_UP, yaw_rate_rad_s=-0.05)
    assert -BOOST <= late.rudder_ref_rad < -LIMIT - 1e-6
    # It lasts once the swing has stopped, until the heading is within CTL's hold error of the course.
    stopped = update(late.state, **ROUNDING_UP, yaw_rate_rad_s=0.0)
    assert stopped.state.overpowered_s > PARAMS.rudder_boost_after_s
    near = update(late.state, **{**ROUNDING_UP, "heading_rad": 0.75}, yaw_rate_rad_s=-0.05)
    assert near.state.overpowered_s == 0.0 and abs(near.rudder_ref_rad) <= LIMIT


@pytest.mark.parametrize(
    "changes",
    [
        {"apparent_wind_angle_rad": math.radians(20.0)},  # in a tack: more rudder brakes the boat head to wind
        {"apparent_wind_angle_rad": math.nan},  # the wind not known
        {"speed_m_s": 0.1},  # no way on: the rudder does nothing
        {"yaw_rate_rad_s": 0.05},  # the boat turning the way the rudder asks
    ],
    ids=["tack_zone", "no_wind", "no_way", "answering"],
)
def test_the_rudder_keeps_its_limit_unless_overpowered(changes):
    state = overpowered_for(PARAMS.rudder_boost_after_s + 1.0, **changes)
    command = update(state, **{**ROUNDING_UP, "yaw_rate_rad_s": -0.05, **changes})
    assert abs(command.rudder_ref_rad) == pytest.approx(LIMIT)


def test_a_boost_no_larger_than_the_limit_never_boosts():
    params = dataclasses.replace(PARAMS, rudder_boost_limit_rad=LIMIT)
    state = HeadingControllerState(rudder_ref_rad=-LIMIT)
    for _ in range(30):
        state = update_heading(
            state, gains=GAINS, params=params, **{**MOVING, **ROUNDING_UP, "yaw_rate_rad_s": -0.05}
        ).state
    assert abs(state.rudder_ref_rad) == pytest.approx(LIMIT)


def test_going_astern_the_rudder_reverses_only_when_asked():
    reversing = dataclasses.replace(PARAMS, astern_reversal=1.0)

    def rudder(params, **changes):
        inputs = {**MOVING, "heading_ref_rad": 0.2, "heading_rad": 0.0, **changes}
        return update_heading(HeadingControllerState(), gains=GAINS, params=params, **inputs).rudder_ref_rad

    assert rudder(PARAMS) < 0.0 and rudder(reversing) == rudder(PARAMS)  # going ahead: a turn to port
    astern = {"drift_rad": math.pi}  # the water from astern
    assert rudder(reversing, **astern) == pytest.approx(-rudder(PARAMS, **astern))
    creeping = {"drift_rad": math.pi, "speed_m_s": 0.02}  # below the threshold the surge's sign is noise
    assert rudder(reversing, **creeping) == rudder(PARAMS, **creeping)
