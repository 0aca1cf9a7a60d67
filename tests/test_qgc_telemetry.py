"""What ground stations read of the vehicle (issue 24): GPS_RAW_INT, the receiver's fix as QGroundControl's GPS
status and MAVSDK's gps_info read it (NO_FIX with MAVLink's unknowns before a fix and in the GPS failsafe,
streamed at 1 Hz and answered on request), and SYS_STATUS's pre-arm bit (MAVSDK's health.is_armable)."""

import dataclasses

from hypothesis import given, settings
from hypothesis import strategies as st
from test_command_param_protocols import CONTEXT, _sailing_state

from autopilot.command_protocol import handle_command
from autopilot.core import VehicleState, prearm_failures
from autopilot.params import ParameterTable
from autopilot.telemetry import DEFAULT_INTERVALS_S, build, gps_raw_int
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack

LINK = new_link(system_id=1, component_id=1)


def _through_the_wire(message):
    (parsed,) = new_link(system_id=255, component_id=190).parse_buffer(pack(LINK, message))
    return parsed


def test_before_a_fix_it_says_no_fix_with_the_unknowns_as_mavlink_spells_them():
    raw = _through_the_wire(gps_raw_int(LINK, VehicleState()))
    assert raw.get_type() == "GPS_RAW_INT" and raw.fix_type == M.GPS_FIX_TYPE_NO_FIX
    assert (raw.lat, raw.lon) == (0, 0)
    assert (raw.eph, raw.epv, raw.vel, raw.cog, raw.satellites_visible) == (65535, 65535, 65535, 65535, 255)


def test_a_fix_is_reported_in_the_receivers_units():
    state = _sailing_state()
    fix = state.estimate.last_fix
    assert fix is not None
    raw = _through_the_wire(gps_raw_int(LINK, state))
    assert raw.fix_type == M.GPS_FIX_TYPE_3D_FIX and raw.time_usec == fix.time_usec
    assert (raw.lat, raw.lon) == (round(fix.lat_deg * 1e7), round(fix.lon_deg * 1e7))
    assert raw.eph == round(fix.hdop * 100) and raw.epv == round(fix.vdop * 100)
    assert raw.satellites_visible == fix.satellites and raw.vel == round(fix.ground_speed_m_s * 100)
    # A course over ground due East is 90 deg (compass, centidegrees).
    east = dataclasses.replace(fix, north_m_s=0.0, east_m_s=1.5)
    moving = dataclasses.replace(state, estimate=dataclasses.replace(state.estimate, last_fix=east))
    assert _through_the_wire(gps_raw_int(LINK, moving)).cog == 9000


def test_in_the_gps_failsafe_the_last_fix_is_not_reported_as_a_fix():
    state = dataclasses.replace(_sailing_state(), failsafe="GPS lost")
    assert _through_the_wire(gps_raw_int(LINK, state)).fix_type == M.GPS_FIX_TYPE_NO_FIX


def test_it_streams_at_1_hz_and_is_answered_on_request():
    assert DEFAULT_INTERVALS_S["GPS_RAW_INT"] == 1.0
    request = LINK.command_long_encode(
        1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_GPS_RAW_INT, 0, 0, 0, 0, 0, 0
    )
    outcome = handle_command(request, _sailing_state(), context=CONTEXT)
    kinds = [o.message.get_type() for o in outcome.replies if o.message is not None]
    assert "GPS_RAW_INT" in kinds
    ack = next(o.message for o in outcome.replies if o.message is not None and o.message.get_type() == "COMMAND_ACK")
    assert ack.result == M.MAV_RESULT_ACCEPTED


@settings(max_examples=200, deadline=None)
@given(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(0, 255),
    st.integers(0, 255),
)
def test_any_fix_gives_a_message_the_wire_carries(lat, speed, hdop, alt, fix_type, satellites):
    """Whatever the fix holds (NaN, inf, huge, negative), the message packs: this runs on the process's timer,
    where a raise would end the vehicle."""
    state = _sailing_state()
    fix = dataclasses.replace(
        state.estimate.last_fix,
        lat_deg=lat,
        alt_m=alt,
        north_m_s=speed,
        hdop=hdop,
        vdop=-hdop,
        fix_type=fix_type,
        satellites=satellites,
    )
    moving = dataclasses.replace(state, estimate=dataclasses.replace(state.estimate, last_fix=fix))
    raw = _through_the_wire(gps_raw_int(LINK, moving))
    assert 0 <= raw.cog <= 35999 or raw.cog == 65535


def _prearm_bits(state, params):
    (status,) = build("SYS_STATUS", LINK, state, None, params)
    status = _through_the_wire(status)
    bit = M.MAV_SYS_STATUS_PREARM_CHECK
    return bool(status.onboard_control_sensors_present & bit), bool(status.onboard_control_sensors_health & bit)


def test_the_prearm_bit_is_healthy_exactly_when_the_prearm_checks_pass():
    params = ParameterTable()
    fresh, sailing = VehicleState(), _sailing_state()
    assert prearm_failures(fresh, params) and not prearm_failures(sailing, params)
    assert _prearm_bits(fresh, params) == (True, False)  # no fix, no wind: present, not healthy
    assert _prearm_bits(sailing, params) == (True, True)
    # The checks the operator turned off do not count (ARMING_CHECK 0: none).
    assert _prearm_bits(fresh, params.with_value("ARMING_CHECK", 0.0)) == (True, True)
    assert _prearm_bits(dataclasses.replace(fresh, armed=True), params) == (True, True)  # armed: they passed
