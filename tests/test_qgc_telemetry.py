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


# -- EXTENDED_SYS_STATE, WIND_COV, the battery, and the one-shot messages (issue 24's QGroundControl list) ------


def _one(name, state, params=None):
    (message,) = build(name, LINK, state, None, params)
    return _through_the_wire(message)


def test_landed_state_is_on_ground_disarmed_and_in_air_under_way():
    state = _sailing_state()
    assert _one("EXTENDED_SYS_STATE", state).landed_state == M.MAV_LANDED_STATE_ON_GROUND
    armed = dataclasses.replace(state, armed=True)
    assert _one("EXTENDED_SYS_STATE", armed).landed_state == M.MAV_LANDED_STATE_IN_AIR


def test_wind_cov_is_the_air_s_velocity_ned_beside_wind_from():
    import math

    state = _sailing_state()
    estimate = dataclasses.replace(state.estimate, true_wind_xy_m_s=(-3.0, -4.0))  # toward the south-west
    state = dataclasses.replace(state, estimate=estimate)
    cov = _one("WIND_COV", state)
    assert (cov.wind_x, cov.wind_y) == (-4.0, -3.0)  # north, east: where it blows
    wind = _one("WIND", state)
    assert wind.speed == 5.0 and math.isclose(wind.direction, math.degrees(math.atan2(3.0, 4.0)), abs_tol=1e-4)


def test_the_battery_is_unknown_until_a_monitor_reports_then_forwarded():
    from sailcommon.simlink import BatteryReading

    state = _sailing_state()
    status = _one("SYS_STATUS", state, ParameterTable())
    assert not status.onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_BATTERY
    assert (status.voltage_battery, status.current_battery, status.battery_remaining) == (65535, -1, -1)
    assert build("BATTERY_STATUS", LINK, state, None) == []
    battery = BatteryReading(voltage_v=13.2, current_a=0.5, consumed_ah=1.5, remaining=0.925)
    state = dataclasses.replace(state, estimate=dataclasses.replace(state.estimate, battery=battery))
    status = _one("SYS_STATUS", state, ParameterTable())
    assert status.onboard_control_sensors_health & M.MAV_SYS_STATUS_SENSOR_BATTERY
    assert (status.voltage_battery, status.current_battery, status.battery_remaining) == (13200, 50, 92)
    report = _one("BATTERY_STATUS", state)
    assert (report.voltages[0], report.current_consumed, report.battery_remaining) == (13200, 1500, 92)
    flat = dataclasses.replace(battery, remaining=0.05)
    state = dataclasses.replace(state, estimate=dataclasses.replace(state.estimate, battery=flat))
    assert not _one("SYS_STATUS", state, ParameterTable()).onboard_control_sensors_health & (
        M.MAV_SYS_STATUS_SENSOR_BATTERY
    )
    assert _one("BATTERY_STATUS", state).charge_state == M.MAV_BATTERY_CHARGE_STATE_CRITICAL


def _command(command, *params):
    values = [*params, *([0.0] * (7 - len(params)))]
    message = new_link(system_id=255, component_id=190).command_long_encode(1, 1, command, 0, *values)
    (parsed,) = new_link(system_id=1, component_id=1).parse_buffer(
        pack(new_link(system_id=255, component_id=190), message)
    )
    return parsed


def test_protocol_version_flight_information_and_the_modes_are_answered():
    state = _sailing_state()
    for command, params, kind in (
        (M.MAV_CMD_REQUEST_PROTOCOL_VERSION, (1,), "PROTOCOL_VERSION"),
        (M.MAV_CMD_REQUEST_MESSAGE, (300,), "PROTOCOL_VERSION"),
        (M.MAV_CMD_REQUEST_FLIGHT_INFORMATION, (1,), "FLIGHT_INFORMATION"),
        (M.MAV_CMD_REQUEST_MESSAGE, (264,), "FLIGHT_INFORMATION"),
    ):
        outcome = handle_command(_command(command, *params), state, context=CONTEXT)
        ack, answer = (_through_the_wire(r.message) for r in outcome.replies)
        assert ack.result == M.MAV_RESULT_ACCEPTED and answer.get_type() == kind
    version = _through_the_wire(handle_command(_command(519, 1), state, context=CONTEXT).replies[1].message)
    assert (version.version, version.min_version, version.max_version) == (200, 200, 200)
    every = handle_command(_command(M.MAV_CMD_REQUEST_MESSAGE, 435, 0), state, context=CONTEXT)
    names = [_through_the_wire(r.message).mode_name for r in every.replies[1:]]
    assert names == ["HOLD", "LOITER", "AUTO", "RTL", "GUIDED"]
    for bad in (6, -1, 1.5, float("nan")):
        refused = handle_command(_command(M.MAV_CMD_REQUEST_MESSAGE, 435, bad), state, context=CONTEXT)
        if bad != bad:  # NaN: as 0, every mode
            assert len(refused.replies) == 6
            continue
        assert refused.replies[0].message.result == M.MAV_RESULT_DENIED and "mode index" in refused.replies[0].text


def test_request_data_stream_sets_each_of_its_messages_as_ardupilot_groups_them():
    gcs = new_link(system_id=255, component_id=190)

    def stream(stream_id, rate, start=1):
        message = gcs.request_data_stream_encode(1, 1, stream_id, rate, start)
        (parsed,) = new_link(system_id=1, component_id=1).parse_buffer(pack(gcs, message))
        return handle_command(parsed, _sailing_state(), context=CONTEXT).intervals_s

    assert stream(M.MAV_DATA_STREAM_EXTRA1, 10) == (("ATTITUDE", 0.1),)
    assert dict(stream(M.MAV_DATA_STREAM_EXTENDED_STATUS, 2)) == {
        "SYS_STATUS": 0.5,
        "GPS_RAW_INT": 0.5,
        "MISSION_CURRENT": 0.5,
        "NAV_CONTROLLER_OUTPUT": 0.5,
    }
    assert stream(M.MAV_DATA_STREAM_POSITION, 400) == (("GLOBAL_POSITION_INT", 0.02),)  # capped at 50 Hz
    assert stream(M.MAV_DATA_STREAM_EXTRA2, 4, start=0) == (("VFR_HUD", float("inf")),)
    assert {name for name, _ in stream(M.MAV_DATA_STREAM_ALL, 4)} >= {"ATTITUDE", "BATTERY_STATUS", "WIND_COV"}
    assert stream(M.MAV_DATA_STREAM_RC_CHANNELS, 4) == ()  # a stream with nothing in it here


def test_mission_start_is_auto_from_the_current_or_a_named_item():
    from autopilot.core import Mode

    state = _sailing_state()
    started = handle_command(_command(M.MAV_CMD_MISSION_START, 0, 0), state, context=CONTEXT)
    assert started.replies[0].message.result == M.MAV_RESULT_ACCEPTED and started.state.mode == Mode.AUTO
    second = handle_command(_command(M.MAV_CMD_MISSION_START, 2, 0), state, context=CONTEXT)
    assert second.state.current_seq == 2
    refused = handle_command(_command(M.MAV_CMD_MISSION_START, 9, 0), state, context=CONTEXT)
    assert refused.replies[0].message.result == M.MAV_RESULT_DENIED and refused.state is state


@settings(max_examples=200, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_a_hostile_battery_report_on_the_sensor_link_is_forwarded_within_range(seed):
    """Any BATTERY_STATUS field values from the simulator link: the frame assembles, the vehicle steps, and
    SYS_STATUS and BATTERY_STATUS to the ground station still pack (values out of range clamped or unknown)."""
    import numpy as np
    from fuzz import random_message
    from test_command_param_protocols import BOAT, GAINS, PARAMS

    from autopilot.core import step
    from autopilot.sim_io import FrameAssembler
    from sailcommon.simlink import Attitude, encode_attitude

    sim = new_link(system_id=1, component_id=0)
    frames = FrameAssembler()
    data = pack(sim, random_message(np.random.default_rng(seed), "BATTERY_STATUS"))
    data += pack(sim, encode_attitude(sim, Attitude(1_000_000, *(0.0,) * 6)))
    frame = None
    for message in new_link(system_id=1, component_id=1).parse_buffer(data) or []:
        if message.get_type() != "BAD_DATA":
            frame = frames.add(message) or frame
    assert frame is not None and frame.battery is not None
    state, _ = step(_sailing_state(), frame, params=PARAMS, gains=GAINS, boat=BOAT)
    for name in ("SYS_STATUS", "BATTERY_STATUS"):
        for message in build(name, LINK, state, None, PARAMS):
            pack(LINK, message)


def test_the_messages_defined_by_hand_match_their_definitions():
    """AVAILABLE_MODES as development.xml's generated module defines it (its bytes decode there too), and
    PROTOCOL_VERSION as MAVLink's C headers do (id 300, 22 bytes, CRC extra 217)."""
    from pymavlink.dialects.v20 import development

    from sailcommon.mavlink_setup import AvailableModesMessage, ProtocolVersionMessage

    theirs = development.MAVLink_available_modes_message
    for attribute in ("id", "fieldnames", "ordered_fieldnames", "fieldtypes", "orders", "array_lengths", "crc_extra"):
        assert getattr(AvailableModesMessage, attribute) == getattr(theirs, attribute), attribute
    assert AvailableModesMessage.unpacker.format == theirs.unpacker.format
    reader = development.MAVLink(None)
    (decoded,) = reader.parse_buffer(pack(LINK, AvailableModesMessage(5, 3, 6, 10, 0, b"AUTO")))
    assert (decoded.mode_name, decoded.custom_mode, decoded.mode_index) == ("AUTO", 10, 3)
    assert (ProtocolVersionMessage.id, ProtocolVersionMessage.unpacker.size, ProtocolVersionMessage.crc_extra) == (
        300,
        22,
        217,
    )
