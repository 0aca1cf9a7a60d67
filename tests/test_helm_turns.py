"""The helm in turns: a tack's sheet set for the new course, and the closed loop's manoeuvres measured as
benchmarks/helm.py measures them (docs/control.md, "The helm in turns")."""

import math

import pytest

from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad, turn_sail_reference_rad, update_sheet
from runner.helm_trials import SEAS, manoeuvre

PARAMS = ControlParams()
S_S = 0.961


def trim(awa_deg: float, aws: float = 5.0) -> float:
    return sail_reference_rad(
        apparent_wind_angle_rad=math.radians(awa_deg), apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS
    )


def turn(awa_deg: float, error_deg: float, sail_ref_rad: float) -> float | None:
    return turn_sail_reference_rad(
        apparent_wind_angle_rad=math.radians(awa_deg),
        apparent_wind_speed_m_s=5.0,
        heading_error_rad=math.radians(error_deg),
        sail_ref_rad=sail_ref_rad,
        sail_stretching=S_S,
        params=PARAMS,
    )


def test_mid_tack_the_sheet_is_set_for_the_new_close_hauled_course():
    # Wind 10 deg off the port bow, 35 deg still to turn to port (CCW): the new course has the wind 25 deg
    # off the starboard bow; the trim for it is further out than the sheet hard in.
    result = turn(10.0, 35.0, sail_ref_rad=0.05)
    assert result == pytest.approx(trim(-25.0))
    assert result > 0.05


@pytest.mark.parametrize(
    "awa_deg, error_deg, sail_ref_rad",
    [
        (45.0, -105.0, 0.5),  # bearing away to 150: the trim to come would luff the sail, the law's cadence holds
        (135.0, 90.0, 1.2),  # heading up: the trim to come is further in
        (10.0, 3.0, 0.05),  # within CTL's turn error: no turn
        (10.0, 35.0, 1.0),  # the new trim is not eased from the present sheet
        (10.0, math.nan, 0.05),  # no heading update this frame
    ],
)
def test_no_turn_trim_outside_a_tack(awa_deg, error_deg, sail_ref_rad):
    assert turn(awa_deg, error_deg, sail_ref_rad) is None


def test_update_sheet_keeps_the_sail_law_cadence_and_a_good_trim():
    common = dict(apparent_wind_speed_m_s=5.0, heading_error_rad=0.0, sail_stretching=S_S, params=PARAMS)
    due = update_sheet(0.3, 10.0, t_s=10.0, apparent_wind_angle_rad=math.radians(60.0), **common)
    assert due.sail_ref_rad == pytest.approx(trim(60.0))
    assert due.next_update_s == pytest.approx(10.0 + PARAMS.sail_period_s)
    held = update_sheet(0.3, 10.0, t_s=9.0, apparent_wind_angle_rad=math.radians(60.0), **common)
    assert (held.sail_ref_rad, held.next_update_s) == (0.3, 10.0)
    bad = update_sheet(0.3, 10.0, t_s=10.0, apparent_wind_angle_rad=math.nan, **common)
    assert bad.sail_ref_rad == 0.3  # a non-finite trim keeps the last good one
    tack = update_sheet(
        0.05, 10.0, t_s=9.0, apparent_wind_angle_rad=math.radians(10.0), **{**common, "heading_error_rad": 0.6}
    )
    assert tack.sail_ref_rad > 0.05 and tack.next_update_s == pytest.approx(9.0 + PARAMS.sail_period_s)


# Targets of the helm (issue 22), on the closed loop, 5 m/s: calm water and the paper's 0.5 m x 100 m sea.
@pytest.mark.parametrize(
    "sea, from_twa, to_twa",
    [(0, 45.0, 150.0), (0, 80.0, 170.0), (0, 140.0, 170.0), (1, 45.0, 150.0), (1, 80.0, 150.0)],
    ids=["calm-45-150", "calm-80-170", "calm-140-170", "paper-sea-45-150", "paper-sea-80-150"],
)
def test_bear_away_settles_within_15_s_with_the_rudder_rarely_on_its_limit(model, sea, from_twa, to_twa):
    result = manoeuvre(model, sea=SEAS[sea], from_twa_deg=from_twa, to_twa_deg=to_twa)
    assert result.settle_s <= 15.0
    assert result.rudder_at_limit <= 0.15
    assert result.boom_crossings == 0


@pytest.mark.parametrize("twa", [45.0, 60.0])
def test_a_calm_tack_settles_with_one_boom_crossing(model, twa):
    result = manoeuvre(model, sea=SEAS[0], from_twa_deg=twa, to_twa_deg=twa, other_side=True)
    assert result.settle_s <= 20.0
    assert result.boom_crossings == 1
    assert result.final_speed_m_s > 0.65


@pytest.mark.parametrize("twa", [150.0, 160.0])
def test_a_calm_gybe_is_one_boom_crossing_and_settles(model, twa):
    result = manoeuvre(model, sea=SEAS[0], from_twa_deg=twa, to_twa_deg=twa, other_side=True)
    assert result.settle_s <= 25.0
    assert result.boom_crossings == 1
