"""The inner loop closed around the 6-DoF model in one process (no sockets)."""

import math

import numpy as np
import pytest

from runner.closed_loop import ClosedLoop, start_state
from runner.helm_trials import course_error_deg, settle_time_s
from runner.polar_tool import wind_for

# Measured here (docs/control.md): a 90 degree step settles to within 5 degrees
# of the new course in 12.3 s bearing away (close reach to broad reach) and in
# 26.6 s heading up (broad to close reach: the sheet winch, 10 s time constant,
# has to haul the sail in while the boat turns). Asserted with margin.


def speed(state):
    return math.hypot(state[6], state[7])


def sailing(model, *, twa_deg, tws_m_s=5.0, duration_s=100.0, sail_rad=0.8, speed_m_s=0.5):
    """A boat settled on yaw 0 with the true wind twa_deg off the port bow."""
    loop = ClosedLoop(model, wind_xy_m_s=wind_for(twa_rad=math.radians(twa_deg), tws_m_s=tws_m_s))
    start = loop.initial(start_state(speed_m_s=speed_m_s, sail_rad=sail_rad))
    return loop, loop.run(start, duration_s=duration_s, heading_ref_rad=0.0).final


def test_from_rest_holds_a_beam_reach(model):
    loop = ClosedLoop(model, wind_xy_m_s=wind_for(twa_rad=math.pi / 2, tws_m_s=5.0))
    trajectory = loop.run(loop.initial(start_state()), duration_s=120.0, heading_ref_rad=0.0)
    last_minute = trajectory.states[trajectory.t_s >= 60.0]
    assert np.all(course_error_deg(last_minute, 0.0) < 1.0)
    assert 0.75 < speed(trajectory.states[-1]) < 0.9  # the polar's beam-reach speed, ~0.82 m/s
    assert np.all(np.abs(trajectory.rudder_ref_rad) <= loop.control.rudder_boost_limit_rad)


@pytest.mark.parametrize(
    "twa_deg, new_course_rad, settle_limit_s",
    [(45.0, -math.pi / 2, 20.0), (135.0, math.pi / 2, 40.0)],
    ids=["bear_away_close_to_broad", "head_up_broad_to_close"],
)
def test_heading_step_of_90_degrees_settles(model, twa_deg, new_course_rad, settle_limit_s):
    loop, settled = sailing(model, twa_deg=twa_deg)
    trajectory = loop.run(settled, duration_s=90.0, heading_ref_rad=new_course_rad)
    assert settle_time_s(trajectory, new_course_rad) < settle_limit_s
    assert speed(trajectory.states[-1]) > 0.6


@pytest.mark.parametrize("twa_deg", [45.0, 60.0])
def test_tack_through_the_wind(model, twa_deg):
    """Close reach with the wind on port to the same angle with the wind on starboard."""
    loop, settled = sailing(model, twa_deg=twa_deg, sail_rad=0.5)
    side_before = settled.boom_side
    new_course = math.radians(2 * twa_deg)
    trajectory = loop.run(settled, duration_s=90.0, heading_ref_rad=new_course)
    assert settle_time_s(trajectory, new_course) < 40.0
    assert trajectory.final.boom_side == -side_before  # the boom came across
    assert len(trajectory.boom_flip_times_s) == 1
    assert speed(trajectory.states[-1]) > 0.6  # and the boat sails on at full speed


@pytest.mark.parametrize("twa_deg", [150.0, 160.0])
def test_gybe_on_a_run(model, twa_deg):
    """Broad reach with the wind on the port quarter to the same angle on the starboard quarter."""
    loop, settled = sailing(model, twa_deg=twa_deg, sail_rad=1.2)
    side_before = settled.boom_side
    new_course = -math.radians(2 * (180.0 - twa_deg))
    trajectory = loop.run(settled, duration_s=120.0, heading_ref_rad=new_course)
    assert settle_time_s(trajectory, new_course) < 60.0
    assert trajectory.final.boom_side == -side_before
    assert len(trajectory.boom_flip_times_s) == 1  # one clean gybe, no chatter
    assert speed(trajectory.states[-1]) > 0.6


def noisy_run(model, seed):
    loop, settled = sailing(model, twa_deg=70.0, duration_s=20.0)
    return loop.run(settled, duration_s=60.0, heading_ref_rad=0.3, heading_noise_std_rad=0.02, seed=seed)


def test_a_seeded_run_repeats_exactly(model):
    first, second = noisy_run(model, seed=7), noisy_run(model, seed=7)
    assert first.states.tobytes() == second.states.tobytes()
    assert first.rudder_ref_rad.tobytes() == second.rudder_ref_rad.tobytes()
    other = noisy_run(model, seed=8)
    assert not np.array_equal(first.states, other.states)
