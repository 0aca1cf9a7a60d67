"""The command and parameter protocols as pure handlers: any field values of every message they take,
straight from the wire, give an answer and never raise; the answers say what was done."""

import math

import numpy as np
import pytest
from fuzz import random_message
from hypothesis import given, settings
from hypothesis import strategies as st
from test_autopilot_core import frame

from autopilot.command_protocol import CommandContext, handle_command, is_command
from autopilot.control.heading import design_heading_gains
from autopilot.core import Mode, VehicleState, set_mission, step
from autopilot.param_protocol import handle_param
from autopilot.params import ParameterTable
from inprocess import mission_through
from sailcommon.boat import reference_boat_params
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack

BOAT = reference_boat_params()
PARAMS = ParameterTable()
GAINS = design_heading_gains(BOAT, PARAMS.control)
VEHICLE = new_link(system_id=1, component_id=1)
CONTEXT = CommandContext(link=VEHICLE, params=PARAMS, last_output=None, version="1.2.3")
COMMAND_MESSAGES = (
    "COMMAND_LONG",
    "COMMAND_INT",
    "SET_MODE",
    "MISSION_SET_CURRENT",
    "MISSION_ITEM_INT",
    "MISSION_ITEM",
    "SET_POSITION_TARGET_GLOBAL_INT",
    "FILE_TRANSFER_PROTOCOL",
    "REQUEST_DATA_STREAM",
)
PARAM_MESSAGES = ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET")


def _sailing_state() -> VehicleState:
    """A state with a fix, wind and a two-leg mission: every command has something to act on."""
    state = set_mission(VehicleState(), mission_through([(40.0, 40.0), (80.0, 0.0)]))
    for i in range(3):
        state, _ = step(state, frame(0.1 * i), params=PARAMS, gains=GAINS, boat=BOAT)
    return state


STATES = (VehicleState(), _sailing_state())


def _from_the_wire(message):
    """The message as the vehicle reads it: packed by a ground station, parsed, so every field holds what
    its wire type can carry (float32 NaN and inf included)."""
    gcs = new_link(system_id=255, component_id=190)
    try:
        data = pack(gcs, message)
    except Exception:  # a value the wire cannot carry at all: nothing arrives
        return None
    parsed = [m for m in new_link(system_id=1, component_id=1).parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
    return parsed[0] if parsed else None


def _kinds(outcome_replies):
    return [r.message.get_type() for r in outcome_replies if r.message is not None]


@settings(max_examples=400, deadline=None)
@given(name=st.sampled_from(COMMAND_MESSAGES), seed=st.integers(0, 2**32 - 1), which=st.sampled_from((0, 1)))
def test_every_command_message_with_any_field_values_is_answered_and_never_raises(name, seed, which):
    message = _from_the_wire(random_message(np.random.default_rng(seed), name))
    if message is None:
        return
    state = STATES[which]
    assert is_command(message) == (name not in ("MISSION_ITEM_INT", "MISSION_ITEM") or message.current == 2)
    if not is_command(message):
        return
    outcome = handle_command(message, state, context=CONTEXT)
    kinds = _kinds(outcome.replies)
    if name in ("COMMAND_LONG", "COMMAND_INT"):
        assert kinds.count("COMMAND_ACK") == 1  # every command gets exactly one answer
        ack = next(
            r.message for r in outcome.replies if r.message is not None and r.message.get_type() == "COMMAND_ACK"
        )
        assert ack.command == message.command and ack.target_system == 255
        if ack.result != M.MAV_RESULT_ACCEPTED and ack.result != M.MAV_RESULT_UNSUPPORTED:
            assert any(r.text for r in outcome.replies)  # a refusal says why
    for reply in outcome.replies:
        if reply.message is not None:
            pack(VEHICLE, reply.message)  # every answer can be sent
    for _, interval_s in outcome.intervals_s:
        assert interval_s >= 0.01
    if outcome.state.armed and not state.armed:
        assert name in ("COMMAND_LONG", "COMMAND_INT") and message.command == M.MAV_CMD_COMPONENT_ARM_DISARM


@settings(max_examples=300, deadline=None)
@given(name=st.sampled_from(PARAM_MESSAGES), seed=st.integers(0, 2**32 - 1), known=st.booleans())
def test_every_parameter_message_with_any_field_values_is_answered_and_never_raises(name, seed, known):
    raw = random_message(np.random.default_rng(seed), name)
    if known and hasattr(raw, "param_id"):
        # (pymavlink packs a char field from its raw bytes)
        raw.param_id = raw._param_id_raw = ParameterTable.names()[seed % len(ParameterTable.names())].encode()
    message = _from_the_wire(raw)
    if message is None:
        return
    outcome = handle_param(message, PARAMS, boat=BOAT, link=VEHICLE)
    kinds = _kinds(outcome.replies)
    if name == "PARAM_REQUEST_LIST":
        assert kinds == ["PARAM_VALUE"] * len(ParameterTable.names())
    elif known:
        assert kinds == ["PARAM_VALUE"]  # the value in force, taken or not
    if outcome.changed:
        design_heading_gains(BOAT, outcome.params.control)  # a working controller
        value = next(r.message for r in outcome.replies if r.message is not None)
        # what the vehicle reads back can be written back (a parameter file restore)
        again = handle_param(
            _from_the_wire(
                new_link(system_id=255, component_id=190).param_set_encode(
                    1, 1, value.param_id.encode(), value.param_value, 9
                )
            ),
            outcome.params,
            boat=BOAT,
            link=VEHICLE,
        )
        assert again.changed or again.params == outcome.params
        assert not any(r.text for r in again.replies)
    else:
        assert outcome.params is PARAMS


def _command_long(command, *params):
    values = [*params, *([0.0] * (7 - len(params)))]
    return _from_the_wire(new_link(system_id=255, component_id=190).command_long_encode(1, 1, command, 0, *values))


def test_set_message_interval_sets_resets_and_stops_a_stream():
    position = M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    cases = [(250000.0, 0.25), (0.0, 0.2), (-1.0, math.inf), (10.0, 0.01)]
    for interval_us, expected_s in cases:
        outcome = handle_command(
            _command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, position, interval_us), STATES[0], context=CONTEXT
        )
        assert outcome.intervals_s == (("GLOBAL_POSITION_INT", expected_s),)
    refused = handle_command(_command_long(M.MAV_CMD_SET_MESSAGE_INTERVAL, 77777, 1e5), STATES[0], context=CONTEXT)
    assert refused.intervals_s == () and "not sent by this vehicle" in refused.replies[0].text


def test_arming_and_modes_are_acknowledged_with_the_reason():
    refused = handle_command(_command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), STATES[0], context=CONTEXT)
    assert refused.replies[0].message.result == M.MAV_RESULT_DENIED and "no GPS fix" in refused.replies[0].text
    armed = handle_command(_command_long(M.MAV_CMD_COMPONENT_ARM_DISARM, 1), STATES[1], context=CONTEXT)
    assert armed.state.armed and armed.replies[0].message.result == M.MAV_RESULT_ACCEPTED
    auto = handle_command(
        _command_long(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.AUTO), STATES[1], context=CONTEXT
    )
    assert auto.state.mode == Mode.AUTO
    assert _kinds(auto.replies) == ["COMMAND_ACK", "HEARTBEAT"]  # the new mode shows at once
    nan_mode = handle_command(_command_long(M.MAV_CMD_DO_SET_MODE, math.nan, math.nan), STATES[1], context=CONTEXT)
    assert nan_mode.state is STATES[1] and nan_mode.replies[0].message.result == M.MAV_RESULT_DENIED


def test_a_refused_parameter_keeps_the_old_value_and_says_why():
    outcome = handle_param(
        _from_the_wire(new_link(system_id=255, component_id=190).param_set_encode(1, 1, b"CTL_R", math.nan, 9)),
        PARAMS,
        boat=BOAT,
        link=VEHICLE,
    )
    assert not outcome.changed and outcome.params is PARAMS
    assert "Parameter refused" in outcome.replies[0].text and "CTL_R" in outcome.replies[0].text
    assert outcome.replies[1].message.param_value == pytest.approx(PARAMS.get("CTL_R"))


def test_whole_number_parameters_are_int32_and_set_by_either_type():
    """Enums and bitmasks go out as INT32 (MAVSDK's get_param_int, QGroundControl's integer editors), C-cast
    into the float as ArduPilot sends them; a PARAM_SET naming INT32 or REAL32 is read the same way."""
    gcs = new_link(system_id=255, component_id=190)
    listed = handle_param(_from_the_wire(gcs.param_request_list_encode(1, 1)), PARAMS, boat=BOAT, link=VEHICLE)
    types = {m.message.param_id: m.message.param_type for m in listed.replies}
    assert types["ARMING_CHECK"] == types["FENCE_ACTION"] == types["NAV_PLANNER"] == M.MAV_PARAM_TYPE_INT32
    assert types["NAV_CORRIDOR_M"] == types["CTL_R"] == M.MAV_PARAM_TYPE_REAL32
    assert {ParameterTable.spec(n).integer for n, t in types.items() if t == M.MAV_PARAM_TYPE_INT32} == {True}
    for wire_type in (M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_REAL32):
        set_to = handle_param(
            _from_the_wire(gcs.param_set_encode(1, 1, b"FENCE_ACTION", 2.0, wire_type)), PARAMS, boat=BOAT, link=VEHICLE
        )
        (reply,) = set_to.replies
        assert set_to.params.get("FENCE_ACTION") == 2.0
        assert (reply.message.param_value, reply.message.param_type) == (2.0, M.MAV_PARAM_TYPE_INT32)
    half = handle_param(
        _from_the_wire(gcs.param_set_encode(1, 1, b"FENCE_ACTION", 1.5, M.MAV_PARAM_TYPE_INT32)),
        PARAMS,
        boat=BOAT,
        link=VEHICLE,
    )
    assert not half.changed and "a whole number" in half.replies[0].text
