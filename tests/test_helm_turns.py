"""The helm in turns, measured on the closed loop as benchmarks/helm.py measures it (docs/control.md,
"The helm in turns"), and the one sheet rule the vehicle and the closed loop share."""

import math

import pytest

from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad, update_sheet
from runner.helm_trials import SEAS, manoeuvre, new_course_rad

PARAMS = ControlParams()
S_S = 0.961


def test_update_sheet_keeps_the_sail_law_cadence_and_a_good_trim():
    common = dict(apparent_wind_speed_m_s=5.0, sail_stretching=S_S, params=PARAMS)
    due = update_sheet(0.3, 10.0, t_s=10.0, apparent_wind_angle_rad=math.radians(60.0), **common)
    expected = sail_reference_rad(apparent_wind_angle_rad=math.radians(60.0), **common)
    assert due.sail_ref_rad == pytest.approx(expected)
    assert due.next_update_s == pytest.approx(10.0 + PARAMS.sail_period_s)
    held = update_sheet(0.3, 10.0, t_s=9.0, apparent_wind_angle_rad=math.radians(60.0), **common)
    assert (held.sail_ref_rad, held.next_update_s) == (0.3, 10.0)
    bad = update_sheet(0.3, 10.0, t_s=10.0, apparent_wind_angle_rad=math.nan, **common)
    assert bad.sail_ref_rad == 0.3  # a non-finite trim keeps the last good one
    assert bad.next_update_s == pytest.approx(10.0 + PARAMS.sail_period_s)


def test_the_trials_courses_put_the_wind_where_they_say():
    # Wind from 45 deg off the port bow of a boat on yaw 0 (from the north-east in ENU): bearing away to
    # 150 deg TWA turns 105 deg to starboard; tacking to 45 deg on the other side turns 90 deg to port.
    assert new_course_rad(45.0, 150.0, other_side=False) == pytest.approx(math.radians(-105.0))
    assert new_course_rad(45.0, 45.0, other_side=True) == pytest.approx(math.radians(90.0))
    assert new_course_rad(150.0, 150.0, other_side=True) == pytest.approx(math.radians(300.0))


# The target for a bear-away in flat water (5 m/s): settled within 5 deg in <= 15 s, the rudder on
# its limit <= 10 % of the time (met in calm; in waves not: docs/control.md).
@pytest.mark.parametrize(
    "from_twa, to_twa", [(45.0, 150.0), (45.0, 170.0), (80.0, 150.0), (80.0, 170.0), (140.0, 170.0)]
)
def test_a_calm_bear_away_settles_within_15_s_with_the_rudder_rarely_on_its_limit(model, from_twa, to_twa):
    result = manoeuvre(model, sea=SEAS[0], from_twa_deg=from_twa, to_twa_deg=to_twa)
    assert result.settle_s <= 15.0
    assert result.rudder_at_limit <= 0.10
    assert result.boom_crossings == 0
    assert result.final_speed_m_s > 0.6


def test_the_steep_sea_outruns_the_helm_off_the_beam_and_not_on_it(model):
    """Issue 22, goal 2: where the 20 m sea's courses are not held, the yaw the sea and sail impose is more
    than any rudder (to the boost's limit) and sheet can stop, a fifth of the time or more; on the beam
    reaches that are held, almost never (docs/control.md, "The helm's envelope")."""
    from runner.helm_trials import hold_course, yaw_authority
    from runner.polar_tool import wind_for

    steep = SEAS[2]
    shares = {}
    for twa in (60.0, 90.0, 140.0):
        trial = hold_course(model, twa_deg=twa, sea=steep)
        wind = wind_for(twa_rad=math.radians(twa), tws_m_s=5.0)
        shares[twa] = yaw_authority(model, trial.trajectory, wind_xy_m_s=wind, wave=steep.wave(wind)).beyond_share
    assert shares[90.0] <= 0.02 and shares[60.0] >= 0.2 and shares[140.0] >= 0.2, shares
    calm = hold_course(model, twa_deg=140.0, sea=SEAS[0])
    wind = wind_for(twa_rad=math.radians(140.0), tws_m_s=5.0)
    assert yaw_authority(model, calm.trajectory, wind_xy_m_s=wind, wave=SEAS[0].wave(wind)).beyond_share == 0.0
