"""The vehicle's ground-station handlers added for other ground stations (FTP NAK, HOME_POSITION),
driven in process with hostile fields: every datagram gets its answer, none ends the process."""

import socket
import struct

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
