"""The vehicle's ground-station handlers added for other ground stations (FTP NAK, HOME_POSITION),
driven in process with hostile fields: every datagram gets its answer, none ends the process."""

import socket
import struct

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.params import ParameterTable
from autopilot.polar import polar_from
from autopilot.process import Autopilot, AutopilotConfig
from sailcommon.boat import reference_boat_params
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(0.5)
    config = AutopilotConfig(
        sim_address=("127.0.0.1", 9),
        gcs_targets=(listener.getsockname(),),
        state_file=tmp_path_factory.mktemp("ap") / "state.json",
    )
    autopilot = Autopilot(config, boat=reference_boat_params(), polar=polar_from(None), params=ParameterTable())
    yield autopilot, listener
    autopilot.close()
    listener.close()


def _replies(listener):
    replies = []
    parser = new_link(system_id=255, component_id=0)
    while True:
        try:
            data, _ = listener.recvfrom(65535)
        except (TimeoutError, BlockingIOError):
            return replies
        replies += [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        listener.settimeout(0.05)


def _deliver(autopilot, message):
    gcs = new_link(system_id=255, component_id=190)
    for parsed in new_link(system_id=1, component_id=1).parse_buffer(pack(gcs, message)) or []:
        autopilot._gcs_message(parsed, ("127.0.0.1", 9))


def test_an_ftp_open_is_refused_with_file_not_found(vehicle):
    autopilot, listener = vehicle
    request = struct.pack("<HBBBBBBI", 41, 7, 4, 12, 0, 0, 0, 0) + b"@PARAM/param.pck"
    _deliver(
        autopilot,
        new_link(system_id=255, component_id=190).file_transfer_protocol_encode(
            0, 1, 1, list(request.ljust(251, b"\0"))
        ),
    )
    replies = [m for m in _replies(listener) if m.get_type() == "FILE_TRANSFER_PROTOCOL"]
    assert len(replies) == 1
    reply = replies[0]
    payload = bytes(reply.payload)
    seq, session, opcode, size, req_opcode = struct.unpack_from("<HBBBB", payload)
    assert (seq, session, opcode, size, req_opcode, payload[12]) == (42, 7, 129, 1, 4, 10)
    assert (reply.target_system, reply.target_component) == (255, 190)


def test_home_position_before_a_fix_is_refused_with_a_reason(vehicle):
    autopilot, listener = vehicle
    _replies(listener)
    _deliver(
        autopilot,
        new_link(system_id=255, component_id=190).command_long_encode(
            1, 1, M.MAV_CMD_GET_HOME_POSITION, 0, 0, 0, 0, 0, 0, 0, 0
        ),
    )
    replies = _replies(listener)
    acks = [m for m in replies if m.get_type() == "COMMAND_ACK"]
    assert [a.result for a in acks] == [M.MAV_RESULT_FAILED]
    assert any(m.get_type() == "STATUSTEXT" and "HOME_POSITION" in m.text for m in replies)


@settings(max_examples=150, deadline=None)
@given(
    payload=st.binary(max_size=251),
    command=st.sampled_from([M.MAV_CMD_GET_HOME_POSITION, M.MAV_CMD_REQUEST_MESSAGE]),
    params=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=7, max_size=7),
)
def test_hostile_ftp_payloads_and_requests_never_raise(vehicle, payload, command, params):
    autopilot, _ = vehicle
    link = new_link(system_id=255, component_id=190)
    _deliver(autopilot, link.file_transfer_protocol_encode(0, 1, 1, list(payload.ljust(251, b"\0"))))
    _deliver(autopilot, link.command_long_encode(1, 1, command, 0, *params))


def test_autopilot_version_says_what_the_vehicle_offers(vehicle):
    autopilot, listener = vehicle
    _replies(listener)
    _deliver(
        autopilot,
        new_link(system_id=255, component_id=190).command_long_encode(
            1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0
        ),
    )
    replies = _replies(listener)
    assert [m.result for m in replies if m.get_type() == "COMMAND_ACK"] == [M.MAV_RESULT_ACCEPTED]
    version = next(m for m in replies if m.get_type() == "AUTOPILOT_VERSION")
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    assert version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    assert not version.capabilities & M.MAV_PROTOCOL_CAPABILITY_FTP  # we NAK FTP
    assert not version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY


_FLOATS = st.one_of(
    st.floats(width=32, allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, 1.0, -1.0, -2.0, 21196.0, 2989.0, 148.0, 264.0, 300.0, 435.0, 3.4e38, -3.4e38]),
)
_HANDLED_COMMANDS = (
    M.MAV_CMD_COMPONENT_ARM_DISARM,
    M.MAV_CMD_DO_SET_MODE,
    M.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    M.MAV_CMD_DO_SET_MISSION_CURRENT,
    M.MAV_CMD_SET_MESSAGE_INTERVAL,
    M.MAV_CMD_REQUEST_MESSAGE,
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    M.MAV_CMD_GET_HOME_POSITION,
    M.MAV_CMD_DO_REPOSITION,
    M.MAV_CMD_DO_CHANGE_SPEED,
    M.MAV_CMD_MISSION_START,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION,
    M.MAV_CMD_REQUEST_FLIGHT_INFORMATION,
    31000,
)


@settings(max_examples=100, deadline=None)
@given(command=st.sampled_from(_HANDLED_COMMANDS), params=st.lists(_FLOATS, min_size=7, max_size=7))
def test_every_command_with_any_field_values_is_answered_and_never_raises(vehicle, command, params):
    autopilot, listener = vehicle
    gcs = new_link(system_id=255, component_id=190)
    _deliver(autopilot, gcs.command_long_encode(1, 1, command, 0, *params))
    x, y = (int(v) if abs(v) < 2**31 else 0 for v in params[4:6])
    _deliver(autopilot, gcs.command_int_encode(1, 1, 0, command, 0, 0, *params[:4], x, y, params[6]))
    acks = [m for m in _replies(listener) if m.get_type() == "COMMAND_ACK" and m.command == command]
    assert len(acks) == 2
    if command == M.MAV_CMD_COMPONENT_ARM_DISARM and params[0] == 1.0 and params[1] != 21196.0:
        assert acks[0].result == M.MAV_RESULT_DENIED  # no GPS, no wind: the pre-arm checks refuse
    _deliver(autopilot, gcs.command_long_encode(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0))
    _replies(listener)


@settings(max_examples=80, deadline=None)
@given(name=st.sampled_from(ParameterTable.names()), value=_FLOATS)
def test_any_parameter_value_is_taken_only_when_it_gives_a_working_vehicle(vehicle, name, value):
    from autopilot.control.heading import design_heading_gains

    autopilot, listener = vehicle
    before = autopilot.params
    _deliver(autopilot, new_link(system_id=255, component_id=190).param_set_encode(1, 1, name.encode(), value, 9))
    replies = [m for m in _replies(listener) if m.get_type() == "PARAM_VALUE"]
    assert replies and replies[-1].param_id == name
    if autopilot.params is not before:  # taken: the controller designs, and the value reads back
        design_heading_gains(autopilot.boat, autopilot.params.control)
        assert replies[-1].param_value == pytest.approx(value, rel=1e-6)
        # and what was read back can be written back (a parameter file restore)
        _deliver(
            autopilot,
            new_link(system_id=255, component_id=190).param_set_encode(1, 1, name.encode(), replies[-1].param_value, 9),
        )
        again = [m for m in _replies(listener) if m.get_type() == "PARAM_VALUE"]
        assert again[-1].param_value == replies[-1].param_value
    autopilot.params, autopilot.gains = ParameterTable(), design_heading_gains(autopilot.boat, ParameterTable().control)


def test_a_handler_that_raises_is_reported_and_the_vehicle_goes_on(vehicle, monkeypatch):
    autopilot, listener = vehicle

    def broken(_message, _state, *, context):
        raise RuntimeError("a bug")

    monkeypatch.setattr("autopilot.vehicle.handle_command", broken)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    link = new_link(system_id=255, component_id=190)
    gcs.sendto(pack(link, link.command_long_encode(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)), autopilot.gcs_address)
    gcs.close()
    import time

    deadline = time.monotonic() + 5
    while autopilot.counters.get("handler_errors", 0) == 0 and time.monotonic() < deadline:
        autopilot._drain(autopilot.gcs_sock)
    assert autopilot.counters["handler_errors"] == 1
    texts = [m for m in _replies(listener) if m.get_type() == "STATUSTEXT"]
    assert any("COMMAND_LONG not handled: RuntimeError: a bug" in m.text for m in texts)


def test_an_unusable_state_file_is_refused_at_start_up_with_its_path(tmp_path):
    from autopilot.cli import main

    corrupt = tmp_path / "state.json"
    corrupt.write_text("{garbage")
    assert main(["--udp", "127.0.0.1:9", "--state-file", str(corrupt)]) == 2
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    assert main(["--udp", "127.0.0.1:9", "--state-file", str(blocked / "state.json")]) == 2
    assert corrupt.read_text() == "{garbage"  # never overwritten


def test_every_default_read_as_float32_writes_back(vehicle):
    """A parameter-file restore from any ground station: each value as the wire carries it is taken."""
    autopilot, listener = vehicle
    link = new_link(system_id=255, component_id=190)
    for name in ParameterTable.names():
        wire = float(np.float32(ParameterTable().get(name)))
        _deliver(autopilot, link.param_set_encode(1, 1, name.encode(), wire, 9))
        texts = [m.text for m in _replies(listener) if m.get_type() == "STATUSTEXT"]
        assert not any("refused" in text for text in texts), (name, texts)


def test_a_lost_final_ack_is_sent_again_when_the_last_item_is_repeated():
    protocol, stored, gcs, item, plan_a, _ = _protocol_and_items()
    protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 0.0)
    for seq in range(3):
        protocol.handle(item(plan_a, seq), 0.1 * seq)
    first = protocol.handle(item(plan_a, 3), 0.4)
    again = protocol.handle(item(plan_a, 3), 1.5)  # the ACK was lost: the ground station repeats its last item
    assert [o.message.get_type() for o in first + again] == ["MISSION_ACK", "MISSION_ACK"]
    assert again[0].message.type == M.MAV_MISSION_ACCEPTED and len(stored) == 1  # acknowledged, not stored twice
    assert protocol.handle(item(plan_a, 3), 20.0) == []  # long after: a stray item, not a repeat


def test_a_home_item_that_cannot_be_a_home_is_refused():
    from autopilot.mission import ItemError, validate_home_item
    from inprocess import home_item

    validate_home_item(home_item())
    for change, result in (
        (dict(x=95 * 10**7), M.MAV_MISSION_INVALID_PARAM5_X),
        (dict(z=float("nan")), M.MAV_MISSION_INVALID_PARAM7),
    ):
        import dataclasses

        with pytest.raises(ItemError) as error:
            validate_home_item(dataclasses.replace(home_item(), **change))
        assert error.value.result == result


def test_a_nan_latitude_is_named_as_such_not_as_200_degrees():
    from autopilot.mission import ItemError, validate_item
    from sailcommon.gcslink import item_from_message

    link = new_link(system_id=255, component_id=190)
    message = link.mission_item_encode(1, 1, 1, 6, 16, 0, 1, 0, 0, 0, 0, float("nan"), 8.6, 0.0, 0)
    with pytest.raises(ItemError, match="latitude \\(not a finite number of degrees\\)"):
        validate_item(item_from_message(message), mission_type=0)


def test_the_heartbeat_says_critical_in_the_ground_station_failsafe():
    import dataclasses

    from autopilot import telemetry
    from autopilot.core import VehicleState

    link = new_link(system_id=1, component_id=1)
    assert telemetry.heartbeat(link, VehicleState()).system_status == M.MAV_STATE_STANDBY
    lost = dataclasses.replace(VehicleState(), gcs_lost=True)
    assert telemetry.heartbeat(link, lost).system_status == M.MAV_STATE_CRITICAL


def _protocol_and_items():
    from autopilot.mission_protocol import MissionProtocol
    from inprocess import home_item, waypoint
    from sailcommon.gcslink import item_to_message

    stored = []
    protocol = MissionProtocol(
        new_link(system_id=1, component_id=1),
        commit=lambda kind, items: (stored.append(items), (M.MAV_MISSION_ACCEPTED, "ok"))[1],
        stored=lambda kind: (),
    )
    gcs = new_link(system_id=255, component_id=190)

    def item(plan, seq):
        return item_to_message(gcs, plan[seq], target_system=1, target_component=1, mission_type=0)

    plan_a = [home_item(), *(waypoint(i, 10.0 * i, 0.0) for i in range(1, 4))]
    plan_b = [home_item(), *(waypoint(i, 0.0, 10.0 * i) for i in range(1, 4))]
    return protocol, stored, gcs, item, plan_a, plan_b


def test_a_new_upload_of_the_same_length_never_mixes_with_an_abandoned_one():
    protocol, stored, gcs, item, plan_a, plan_b = _protocol_and_items()
    protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 0.0)
    protocol.handle(item(plan_a, 0), 0.1)
    protocol.handle(item(plan_a, 1), 0.2)  # then the ground station gives up (Ctrl-C) and uploads B
    restart = protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 1.0)
    assert restart[0].message.seq == 0  # from the start, not item 2
    for seq in range(4):
        answer = protocol.handle(item(plan_b, seq), 1.1 + 0.1 * seq)
    assert answer[0].message.type == M.MAV_MISSION_ACCEPTED and stored == [tuple(plan_b)]


def test_a_repeated_item_of_a_refused_upload_gets_the_refusal_not_an_older_acceptance():
    import dataclasses

    protocol, stored, gcs, item, plan_a, plan_b = _protocol_and_items()
    protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 0.0)
    for seq in range(4):
        protocol.handle(item(plan_a, seq), 0.1 + 0.1 * seq)
    bad_b = [*plan_b[:3], dataclasses.replace(plan_b[3], x=95 * 10**7)]
    protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 1.0)
    for seq in range(3):
        protocol.handle(item(bad_b, seq), 1.1 + 0.1 * seq)
    refused = protocol.handle(item(bad_b, 3), 1.5)
    again = protocol.handle(item(bad_b, 3), 2.5)  # its refusal was lost: the ground station repeats
    assert refused[0].message.type == again[0].message.type == M.MAV_MISSION_INVALID_PARAM5_X
    assert stored == [tuple(plan_a)]


def test_a_ground_station_cancels_its_upload_with_an_ack():
    protocol, stored, gcs, item, plan_a, _ = _protocol_and_items()
    protocol.handle(gcs.mission_count_encode(1, 1, 4, 0), 0.0)
    protocol.handle(item(plan_a, 0), 0.1)
    protocol.handle(gcs.mission_ack_encode(1, 1, M.MAV_MISSION_ACCEPTED, 0), 0.2)  # a download's: no effect
    assert protocol.upload is not None
    protocol.handle(gcs.mission_ack_encode(1, 1, M.MAV_MISSION_OPERATION_CANCELLED, 0), 0.3)
    assert protocol.upload is None and protocol.poll(20.0) == [] and stored == []


def test_a_command_for_another_component_is_not_obeyed(vehicle):
    autopilot, listener = vehicle
    _replies(listener)
    camera_arm = new_link(system_id=255, component_id=190).command_long_encode(1, 100, 400, 0, 1, 21196, 0, 0, 0, 0, 0)
    _deliver(autopilot, camera_arm)
    assert not autopilot.state.armed
    assert not [m for m in _replies(listener) if m.get_type() == "COMMAND_ACK"]
