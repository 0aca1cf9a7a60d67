"""Property tests of the model: finiteness, mirror symmetry, coming to rest, the dead run."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from sitl.model import BoatModel, Wave

angle = st.floats(-math.pi, math.pi)


def operating_state():
    """States over the whole operating range of a 4 m boat (and a bit beyond)."""
    return st.tuples(
        st.floats(-5000, 5000),
        st.floats(-5000, 5000),
        st.floats(-1.0, 1.0),  # position
        st.floats(-1.2, 1.2),
        st.floats(-0.5, 0.5),
        st.floats(-2 * math.pi, 2 * math.pi),  # roll pitch yaw
        st.floats(-3.0, 6.0),
        st.floats(-3.0, 3.0),
        st.floats(-2.0, 2.0),  # u v w
        st.floats(-3.0, 3.0),
        st.floats(-2.0, 2.0),
        st.floats(-2.0, 2.0),  # p q r
        st.floats(-0.8, 0.8),
        st.floats(0.0, math.pi / 2),  # rudder, sail
    ).map(np.array)


def wind():
    return st.tuples(st.floats(-25, 25), st.floats(-25, 25))


def wave():
    return st.builds(Wave, length_m=st.floats(1.0, 300.0), direction_rad=angle, amplitude_m=st.floats(0.0, 2.0))


PROPERTY_SETTINGS = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Mirror in the world x-z plane: y, roll, yaw, sway, roll and yaw rates and the
# rudder change sign; the rest does not.
MIRROR = np.array([1, -1, 1, -1, 1, -1, 1, -1, 1, -1, 1, -1, -1, 1], dtype=float)


@PROPERTY_SETTINGS
@given(
    t=st.floats(0, 1000),
    state=operating_state(),
    rudder=st.floats(-0.8, 0.8),
    sail=st.floats(0, math.pi / 2),
    wind_xy=wind(),
    waves=wave(),
    boom=st.sampled_from([None, 1, -1]),
)
def test_derivatives_are_finite_over_the_operating_range(model, t, state, rudder, sail, wind_xy, waves, boom):
    xdot = model.derivatives(
        t, state, rudder_ref_rad=rudder, sail_ref_rad=sail, wind_xy_m_s=wind_xy, wave=waves, boom_side=boom
    )
    assert np.all(np.isfinite(xdot))


def test_derivatives_are_finite_at_the_singular_points(model):
    """Boat at rest in calm air: V = 0 and AWS = 0 make the friction terms 0/0 if unguarded."""
    for boom in (None, 1, -1):
        xdot = model.derivatives(
            0.0, np.zeros(14), rudder_ref_rad=0.1, sail_ref_rad=0.5, wind_xy_m_s=(0.0, 0.0), boom_side=boom
        )
        assert np.all(np.isfinite(xdot))
        assert np.all(xdot[:12] == 0.0)


def mirrored(model, t, state, rudder, sail, wind_xy, waves, boom):
    mirror_wave = Wave(length_m=waves.length_m, direction_rad=-waves.direction_rad, amplitude_m=waves.amplitude_m)
    return model.derivatives(
        t,
        MIRROR * state,
        rudder_ref_rad=-rudder,
        sail_ref_rad=sail,
        wind_xy_m_s=(wind_xy[0], -wind_xy[1]),
        wave=mirror_wave,
        boom_side=None if boom is None else -boom,
    )


@PROPERTY_SETTINGS
@given(
    t=st.floats(0, 1000),
    state=operating_state(),
    rudder=st.floats(-0.8, 0.8),
    sail=st.floats(0, math.pi / 2),
    wind_xy=wind(),
    waves=wave(),
    boom=st.sampled_from([1, -1]),
)
def test_mirror_symmetry_with_the_boom_held(model, t, state, rudder, sail, wind_xy, waves, boom):
    xdot = model.derivatives(
        t, state, rudder_ref_rad=rudder, sail_ref_rad=sail, wind_xy_m_s=wind_xy, wave=waves, boom_side=boom
    )
    xdot_mirror = mirrored(model, t, state, rudder, sail, wind_xy, waves, boom)
    np.testing.assert_allclose(xdot_mirror, MIRROR * xdot, rtol=1e-9, atol=1e-9)


@PROPERTY_SETTINGS
@given(
    t=st.floats(0, 1000),
    state=operating_state(),
    rudder=st.floats(-0.8, 0.8),
    sail=st.floats(0, math.pi / 2),
    wind_xy=wind(),
    waves=wave(),
)
def test_mirror_symmetry_of_the_reference_boom_rule(model, t, state, rudder, sail, wind_xy, waves):
    # sign(AWA) is ambiguous where the apparent wind has no sideways part
    # (exactly head to wind or dead astern, signed zeros): mirror-symmetric only off that line.
    apparent_y = -wind_xy[0] * math.sin(state[5]) + wind_xy[1] * math.cos(state[5]) - state[7]
    assume(abs(apparent_y) > 1e-6)
    xdot = model.derivatives(t, state, rudder_ref_rad=rudder, sail_ref_rad=sail, wind_xy_m_s=wind_xy, wave=waves)
    xdot_mirror = mirrored(model, t, state, rudder, sail, wind_xy, waves, None)
    np.testing.assert_allclose(xdot_mirror, MIRROR * xdot, rtol=1e-9, atol=1e-9)


@settings(max_examples=15, deadline=None)
@given(
    u=st.floats(-1.0, 3.0),
    v=st.floats(-1.0, 1.0),
    r=st.floats(-0.5, 0.5),
    roll=st.floats(-0.4, 0.4),
    z=st.floats(-0.2, 0.2),
    rudder=st.floats(-0.3, 0.3),
    sail=st.floats(0.0, 1.5),
)
def test_boat_in_calm_air_and_flat_water_comes_to_rest(model, u, v, r, roll, z, rudder, sail):
    state = np.zeros(14)
    state[[2, 3, 6, 7, 11, 12, 13]] = (z, roll, u, v, r, rudder, sail)
    result = None
    for i in range(30):  # 300 s in 10 s intervals, carrying the boom and step size
        result = model.advance(
            10.0 * i,
            state,
            10.0,
            rudder_ref_rad=0.0,
            sail_ref_rad=sail,
            wind_xy_m_s=(0.0, 0.0),
            boom_side=None if result is None else result.boom_side,
            first_step_s=None if result is None else result.next_step_s,
        )
        state = result.state
    assert np.all(np.abs(state[6:12]) < 1e-3), state[6:12]  # velocities and rates
    assert np.all(np.abs(state[[2, 3, 4]]) < 1e-3), state[2:5]  # afloat at the waterline, upright
    assert abs(state[12]) < 1e-3  # rudder centred


def dead_run(model, *, hold_heading: bool, duration_s: float = 150.0, dt_s: float = 0.1):
    """5 m/s true wind exactly from astern (boat heading +x, wind blowing toward +x), sail out."""
    state = np.zeros(14)
    state[13] = 1.4
    result = None
    substeps = 0
    gybes: list[float] = []
    for i in range(int(round(duration_s / dt_s))):
        # A PD helm on heading 0 (positive rudder turns to starboard) keeps the
        # apparent wind swinging a few degrees about dead astern: the hard case.
        helm = 2.0 * math.remainder(state[5], 2 * math.pi) + 10.0 * state[11]
        rudder = float(np.clip(helm, -0.26, 0.26)) if hold_heading else 0.0
        result = model.advance(
            i * dt_s,
            state,
            dt_s,
            rudder_ref_rad=rudder,
            sail_ref_rad=1.5,
            wind_xy_m_s=(5.0, 0.0),
            boom_side=None if result is None else result.boom_side,
            first_step_s=None if result is None else result.next_step_s,
        )
        state = result.state
        substeps += result.substeps
        gybes.extend(result.boom_flip_times_s)
    return state, substeps, gybes


@pytest.mark.parametrize("hold_heading", [False, True], ids=["rudder_fixed", "heading_held"])
def test_dead_run_integrates_150_s_without_crawling(model, hold_heading):
    state, substeps, gybes = dead_run(model, hold_heading=hold_heading)
    assert np.all(np.isfinite(state))
    # "Not crawling" measured in work, not wall time: about one sub-step per
    # 0.1 s interval, where the original's step size collapses to zero.
    assert substeps < 3 * 1500, substeps
    if hold_heading:
        assert gybes == []  # the boom stays out
        assert abs(math.remainder(state[5], 2 * math.pi)) < 0.1  # still running downwind
        assert state[6] > 0.3  # and moving
    else:
        assert len(gybes) <= 2, gybes


def test_reference_rule_would_chatter_where_the_boom_holds():
    """With no hysteresis the boom flips on every crossing of dead astern; with it, it waits."""
    from sailcommon.boat import reference_boat_params

    instant = BoatModel(reference_boat_params().replace(gybe_hysteresis_rad=0.0))
    _, substeps, gybes_instant = dead_run(instant, hold_heading=True, duration_s=30.0)
    assert len(gybes_instant) > 5
    assert substeps < 3 * 300  # still no crawl: flips happen between sub-steps


def test_a_gybe_is_an_event_when_the_wind_clearly_crosses(model):
    """Bear away through dead downwind: the boom crosses once, after the wind is past the hysteresis."""
    hysteresis = model.params.gybe_hysteresis_rad
    wind = (5.0, 0.0)
    state = np.zeros(14)
    state[5] = 0.5  # broad reach, wind over the starboard quarter
    state[6] = 1.0
    state[13] = 1.2
    result = model.advance(0.0, state, 0.1, rudder_ref_rad=0.0, sail_ref_rad=1.2, wind_xy_m_s=wind)
    side_before = result.boom_side
    gybe_times = []
    t = 0.1
    for _ in range(600):
        result = model.advance(
            t,
            result.state,
            0.1,
            rudder_ref_rad=0.25,
            sail_ref_rad=1.2,
            wind_xy_m_s=wind,
            boom_side=result.boom_side,
            first_step_s=result.next_step_s,
        )
        t += 0.1
        gybe_times.extend(result.boom_flip_times_s)
        if gybe_times:
            break
    assert len(gybe_times) == 1
    assert result.boom_side == -side_before
    # At the event the apparent wind is on the new side, past dead astern by the hysteresis.
    awa_side = model.boom_side_for(result.state, wind_xy_m_s=wind)
    assert awa_side == result.boom_side
    yaw, u, v = result.state[5], result.state[6], result.state[7]
    a_x = wind[0] * math.cos(yaw) - u
    a_y = -wind[0] * math.sin(yaw) - v
    awa = math.atan2(-a_y, -a_x)
    assert abs(awa) <= math.pi - hysteresis + 0.05
