"""DO_CHANGE_SPEED: a speed cap the sail keeps by depowering, as a mission item and as a command; checked on
the sail geometry, on the vehicle's answers and on the boat model, where the speed sailed is the judge."""

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from test_command_param_protocols import CONTEXT, STATES, _command_long

import sailcommon.state as S
from autopilot import telemetry
from autopilot.command_protocol import handle_command
from autopilot.control.sail_law import depowered_sail_rad, sail_power_fraction
from autopilot.core import Mode, request_arm, request_mode
from autopilot.mission import ItemError, validate_item
from groundstation.formats.local_toml import format_local_toml, parse_local_toml
from groundstation.plan import Plan
from runner.in_process import run_in_process
from runner.scenario import parse_scenario
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M

sys.path.insert(0, str(Path(__file__).parent))
from inprocess import scenario_text

SAIL_MAX = math.pi / 2


@given(st.floats(-math.pi, math.pi), st.floats(0.0, SAIL_MAX))
def test_full_power_is_the_trim_to_the_bit_and_none_lies_along_the_wind(awa, trim):
    assert depowered_sail_rad(trim, apparent_wind_angle_rad=awa, power=1.0, sail_max_rad=SAIL_MAX) == trim
    eased = depowered_sail_rad(trim, apparent_wind_angle_rad=awa, power=0.0, sail_max_rad=SAIL_MAX)
    assert 0.0 <= eased <= SAIL_MAX
    # No drive: the angle of attack (awa - sail, as a line) is as small as the sheet's range allows.
    best = min(abs(math.sin(abs(awa) - d)) for d in np.linspace(0.0, SAIL_MAX, 2001))
    assert abs(math.sin(abs(awa) - eased)) <= best + 1e-3


def test_depowering_eases_on_a_reach_and_sheets_in_on_a_run():
    reach, run = math.radians(60.0), math.radians(175.0)
    trim_reach, trim_run = reach - math.radians(14.0), SAIL_MAX
    half = depowered_sail_rad(trim_reach, apparent_wind_angle_rad=reach, power=0.5, sail_max_rad=SAIL_MAX)
    assert half == pytest.approx(trim_reach + 0.5 * math.radians(14.0))  # out toward the wind's line
    assert depowered_sail_rad(trim_run, apparent_wind_angle_rad=run, power=0.0, sail_max_rad=SAIL_MAX) == 0.0


def test_the_power_fraction_integrates_the_speed_error_and_never_winds_up():
    assert sail_power_fraction(0.3, speed_m_s=2.0, cap_m_s=None, dt_s=0.1, gain=0.2) == 1.0
    assert sail_power_fraction(1.0, speed_m_s=1.5, cap_m_s=1.0, dt_s=0.1, gain=0.2) == pytest.approx(0.99)
    assert sail_power_fraction(0.0, speed_m_s=1.5, cap_m_s=1.0, dt_s=1.0, gain=0.2) == 0.0
    assert sail_power_fraction(1.0, speed_m_s=0.2, cap_m_s=1.0, dt_s=1.0, gain=0.2) == 1.0
    assert sail_power_fraction(0.4, speed_m_s=math.nan, cap_m_s=1.0, dt_s=0.1, gain=0.2) == 0.4


def _speed_item(param1: float, param2: float, frame: int = M.MAV_FRAME_MISSION) -> MissionItem:
    return MissionItem(seq=1, frame=frame, command=M.MAV_CMD_DO_CHANGE_SPEED, param1=param1, param2=param2)


def test_mission_items_are_checked_with_the_parameter_that_is_wrong():
    for ok in ((1.0, 0.8), (0.0, 1.2), (1.0, -1.0), (1.0, -2.0)):
        validate_item(_speed_item(*ok), mission_type=M.MAV_MISSION_TYPE_MISSION)
    for bad, result in (
        ((2.0, 0.8), M.MAV_MISSION_INVALID_PARAM1),
        ((math.nan, 0.8), M.MAV_MISSION_INVALID_PARAM1),
        ((1.0, 0.0), M.MAV_MISSION_INVALID_PARAM2),
        ((1.0, -3.0), M.MAV_MISSION_INVALID_PARAM2),
        ((1.0, math.inf), M.MAV_MISSION_INVALID_PARAM2),
        ((1.0, 51.0), M.MAV_MISSION_INVALID_PARAM2),
    ):
        with pytest.raises(ItemError) as refused:
            validate_item(_speed_item(*bad), mission_type=M.MAV_MISSION_TYPE_MISSION)
        assert refused.value.result == result and "change speed" in str(refused.value)


def test_the_command_caps_reports_and_a_mode_change_or_disarm_clears_it():
    sailing = request_arm(STATES[1], arm=True, force=False, params=CONTEXT.params)[0]
    capped = handle_command(_command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, 0.6, -1), sailing, context=CONTEXT)
    assert capped.replies[0].message.result == M.MAV_RESULT_ACCEPTED and capped.state.speed_cap_m_s == pytest.approx(
        0.6
    )
    assert "0.60 m/s" in capped.replies[0].text
    values = {
        m.name: m.value for m in telemetry.build("NAMED_VALUE_FLOAT", CONTEXT.link, capped.state, None, CONTEXT.params)
    }
    assert values[telemetry.SPEED_CAP_NAME] == pytest.approx(0.6)
    kept = handle_command(_command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, -1, -1), capped.state, context=CONTEXT)
    assert kept.state.speed_cap_m_s == capped.state.speed_cap_m_s
    refused = handle_command(_command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, math.nan, -1), capped.state, context=CONTEXT)
    assert refused.replies[0].message.result == M.MAV_RESULT_DENIED and refused.state is capped.state
    assert request_mode(capped.state, Mode.RTL, CONTEXT.params)[0].speed_cap_m_s is None
    assert request_arm(capped.state, arm=False, force=False, params=CONTEXT.params)[0].speed_cap_m_s is None
    off = handle_command(_command_long(M.MAV_CMD_DO_CHANGE_SPEED, 1, -2, -1), capped.state, context=CONTEXT)
    assert off.state.speed_cap_m_s is None
    values = {m.name: m.value for m in telemetry.build("NAMED_VALUE_FLOAT", CONTEXT.link, off.state, None, None)}
    assert values[telemetry.SPEED_CAP_NAME] == telemetry.NO_SPEED_CAP


def test_a_speed_item_round_trips_through_the_local_plan_file():
    text = '[home]\nlat_deg = 47.0\nlon_deg = 8.0\n[[waypoints]]\nkind = "speed"\nspeed_m_s = 0.7\n'
    text += "[[waypoints]]\nx_m = 50.0\ny_m = 0.0\n"
    plan = parse_local_toml(text, source="t.toml")
    speed = plan.mission[1]
    assert (speed.command, speed.param1, speed.param2) == (M.MAV_CMD_DO_CHANGE_SPEED, 1.0, pytest.approx(0.7))
    again = parse_local_toml(format_local_toml(Plan(mission=plan.mission)), source="again.toml")
    assert again.mission == plan.mission


def _speed_sailed(cap_m_s: float | None) -> float:
    """Mean speed over ground after the first 100 s, on a beam reach for a far mark, in the model."""
    text = scenario_text(points=[(600.0, 0.0)], wind="5@90", time_s=250)
    if cap_m_s is not None:
        text = text.replace(
            "[[waypoints]]", f'[[waypoints]]\nkind = "speed"\nspeed_m_s = {cap_m_s}\n\n[[waypoints]]', 1
        )
    truth = run_in_process(parse_scenario(text, source="cap.toml")).truth
    t = truth[:, 0]
    speed = np.hypot(np.gradient(truth[:, 1 + S.POS_X], t), np.gradient(truth[:, 1 + S.POS_Y], t))
    return float(speed[t > 100.0].mean())


def test_the_boat_sails_at_its_cap_and_free_without_one():
    free = _speed_sailed(None)
    assert free > 0.75  # the reference boat's beam reach in 5 m/s
    for cap in (0.6, 0.4):
        assert _speed_sailed(cap) == pytest.approx(cap, abs=0.05)
