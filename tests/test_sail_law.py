"""The sail law of docs/boat-model.md: values by hand, limits, symmetry."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad

PARAMS = ControlParams()
S_S = 0.961


def law(awa_deg, aws=5.0, params=PARAMS):
    return sail_reference_rad(
        apparent_wind_angle_rad=math.radians(awa_deg), apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=params
    )


def test_head_to_wind_sheets_in():
    assert law(0.0) == 0.0


def test_close_hauled_by_hand():
    # AWA 30 deg: a_opt = sin / (cos + 0.4 cos^2) * s_s / 4 = 0.5 / (0.8660 + 0.3) * 0.24025 = 0.10302 rad (5.90 deg)
    awa = math.radians(30.0)
    a_opt = math.sin(awa) / (math.cos(awa) + 0.4 * math.cos(awa) ** 2) * S_S / 4
    assert math.isclose(a_opt, 0.103022, rel_tol=1e-4)
    assert math.isclose(law(30.0), awa - a_opt, rel_tol=1e-12)


def test_angle_of_attack_is_limited_to_14_degrees():
    # AWA 80 deg: the unlimited law asks 0.24025 * 0.9848 / (0.1736 + 0.01206) = 1.27 rad; the limit is 14 deg.
    assert math.isclose(law(80.0), math.radians(80.0 - 14.0), rel_tol=1e-12)


def test_beam_wind_where_the_law_diverges():
    assert math.isclose(law(90.0), math.radians(76.0), rel_tol=1e-12)


def test_running_sail_is_eased_fully():
    assert math.isclose(law(150.0), math.pi / 2)
    assert math.isclose(law(180.0), math.pi / 2)


def test_depowers_above_6_m_s():
    awa = math.radians(30.0)
    a_opt = math.sin(awa) / (math.cos(awa) + 0.4 * math.cos(awa) ** 2) * S_S / 4
    assert math.isclose(law(30.0, aws=12.0), awa - a_opt * 0.25, rel_tol=1e-12)
    assert law(30.0, aws=12.0) > law(30.0, aws=5.0)  # less angle of attack: sheet eased


@given(awa=st.floats(-math.pi, math.pi), aws=st.floats(0.0, 40.0))
def test_symmetric_and_bounded(awa, aws):
    a = sail_reference_rad(apparent_wind_angle_rad=awa, apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS)
    b = sail_reference_rad(
        apparent_wind_angle_rad=-awa, apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS
    )
    assert 0.0 <= a <= math.pi / 2
    assert a == pytest.approx(b, abs=1e-12)


@pytest.mark.parametrize("awa, aws", [(math.nan, 5.0), (0.3, math.inf), (0.3, math.nan)])
def test_non_finite_input_gives_nan_not_a_made_up_trim(awa, aws):
    assert math.isnan(
        sail_reference_rad(apparent_wind_angle_rad=awa, apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS)
    )


def test_sail_limit_parameter():
    params = ControlParams(sail_max_rad=1.2)
    assert law(150.0, params=params) == 1.2


def test_helm_relief_holds_an_eased_sail_in_but_not_below_its_floor():
    aws = 4.0
    eased = sail_reference_rad(
        apparent_wind_angle_rad=math.radians(-160.0), apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS
    )
    relieved = sail_reference_rad(
        apparent_wind_angle_rad=math.radians(-160.0),
        apparent_wind_speed_m_s=aws,
        sail_stretching=S_S,
        params=PARAMS,
        relief_rad=0.2,
    )
    assert relieved == pytest.approx(eased - 0.2)
    floor = sail_reference_rad(
        apparent_wind_angle_rad=math.radians(-160.0),
        apparent_wind_speed_m_s=aws,
        sail_stretching=S_S,
        params=PARAMS,
        relief_rad=1.5,
    )
    assert floor == pytest.approx(PARAMS.sail_helm_relief_min_rad)
    close = sail_reference_rad(
        apparent_wind_angle_rad=math.radians(40.0), apparent_wind_speed_m_s=aws, sail_stretching=S_S, params=PARAMS
    )
    assert (
        sail_reference_rad(
            apparent_wind_angle_rad=math.radians(40.0),
            apparent_wind_speed_m_s=aws,
            sail_stretching=S_S,
            params=PARAMS,
            relief_rad=0.2,
        )
        == close
    )  # already in: untouched
