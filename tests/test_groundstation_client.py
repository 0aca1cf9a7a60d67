"""The ground station's engine without a vehicle process: a raw socket plays the vehicle."""

import socket

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from groundstation import modes
from groundstation.client import GroundStation, GroundStationError, describe_mission_result
from groundstation.transport import TransportError, open_transport, parse_connection
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack


@pytest.fixture
def pair():
    """(ground station listening, a fake vehicle socket and its MAVLink link, already heard)."""
    gcs = GroundStation.listen()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    link = new_link(system_id=1, component_id=1)

    def send(message):
        sock.sendto(pack(link, message), gcs.address)

    send(link.heartbeat_encode(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 4, 3))
    gcs.connect(timeout_s=5)
    yield gcs, sock, link, send
    gcs.close()
    sock.close()


def _drain(gcs, seconds=0.3):
    for _ in range(int(seconds / 0.05)):
        gcs.poll()


def test_long_statustexts_are_joined_from_their_chunks(pair):
    gcs, _, link, send = pair
    text = "Plan rejected: item 1 lies inside exclusion circle 1 of the fence, and then some more words"
    data = text.encode()
    send(link.statustext_encode(M.MAV_SEVERITY_WARNING, b"short one"))
    for chunk, start in enumerate(range(0, len(data), 50)):
        send(link.statustext_encode(M.MAV_SEVERITY_WARNING, data[start : start + 50], 7, chunk))
    exact = b"x" * 100  # a multiple of 50: an empty chunk ends it
    for chunk, part in enumerate((exact[:50], exact[50:], b"")):
        send(link.statustext_encode(M.MAV_SEVERITY_INFO, part, 8, chunk))
    _drain(gcs)
    assert gcs.statustexts == ["short one", text, "x" * 100]


def test_packet_loss_comes_from_sequence_numbers(pair):
    gcs, _, link, send = pair
    for i in range(20):
        message = link.attitude_encode(i, 0, 0, 0, 0, 0, 0)
        if i % 4 == 3:
            pack(link, message)  # "sent" but lost: its sequence number is used up
            continue
        send(message)
    send(link.attitude_encode(20, 0, 0, 0, 0, 0, 0))  # the last loss shows only when the next one comes
    _drain(gcs)
    assert gcs.stats.lost == 5
    assert gcs.stats.loss_percent == pytest.approx(100 * 5 / (gcs.stats.received + 5))


def test_messages_from_other_systems_and_ground_stations_are_not_the_vehicles(pair):
    gcs, sock, _, _ = pair
    other = new_link(system_id=2, component_id=1)
    sock.sendto(other.attitude_encode(1, 0.5, 0, 0, 0, 0, 0).pack(other), gcs.address)
    _drain(gcs)
    assert "ATTITUDE" not in gcs.last


@settings(max_examples=150, deadline=None)
@given(st.binary(min_size=0, max_size=280))
def test_no_datagram_breaks_the_ground_station(data):
    gcs = GroundStation.listen()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        link = new_link(system_id=1, component_id=1)
        heartbeat = link.heartbeat_encode(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 4, 3).pack(link)
        sock.sendto(data, gcs.address)
        sock.sendto(heartbeat + data, gcs.address)
        sock.sendto(heartbeat, gcs.address)
        for _ in range(4):
            gcs.poll(0.01)
    finally:
        sock.close()
        gcs.close()


def test_mode_tables_follow_the_vehicle():
    rover = modes.request("auto", vehicle_type=M.MAV_TYPE_SURFACE_BOAT, autopilot=M.MAV_AUTOPILOT_ARDUPILOTMEGA)
    assert rover == (float(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), 10.0, 0.0)
    assert "MANUAL" in modes.names(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA)  # ArduPilot Rover's
    assert modes.name_of(15, vehicle_type=M.MAV_TYPE_GROUND_ROVER, autopilot=M.MAV_AUTOPILOT_ARDUPILOTMEGA) == "GUIDED"
    px4 = modes.request("Mission", vehicle_type=M.MAV_TYPE_GROUND_ROVER, autopilot=M.MAV_AUTOPILOT_PX4)
    assert px4 is not None and px4[1:] == (4.0, 4.0)  # main mode AUTO, sub mode MISSION
    assert modes.name_of((4 << 16) | (4 << 24), vehicle_type=None, autopilot=M.MAV_AUTOPILOT_PX4) == "MISSION"
    assert modes.request("warp", vehicle_type=None, autopilot=None) is None
    assert set(modes.names(None, None)) == {"HOLD", "LOITER", "AUTO", "RTL", "GUIDED"}  # ours, before a heartbeat


def test_px4_integer_parameters_are_packed_bytewise(pair):
    gcs, *_ = pair
    gcs.autopilot = M.MAV_AUTOPILOT_PX4
    encoded = gcs._encode_value(7, M.MAV_PARAM_TYPE_INT32)
    assert encoded != 7.0 and encoded == pytest.approx(9.8e-45, rel=0.1)  # the bits of int 7 read as a float
    message = new_link(system_id=1, component_id=1).param_value_encode(b"X", encoded, M.MAV_PARAM_TYPE_INT32, 1, 0)
    assert gcs._decode_value(message) == 7.0
    gcs.autopilot = M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert gcs._encode_value(7, M.MAV_PARAM_TYPE_INT32) == 7.0  # ArduPilot casts


def test_an_unanswered_upload_says_what_it_waited_for(pair):
    gcs, *_ = pair
    item = MissionItem(seq=0, frame=0, command=16, x=472667000, y=86667000)
    with pytest.raises(GroundStationError, match="no answer to MISSION_COUNT after 6 tries"):
        gcs.upload([item], timeout_s=30)


def test_results_are_described_in_words():
    assert describe_mission_result(M.MAV_MISSION_INVALID_PARAM5_X).startswith("MAV_MISSION_INVALID_PARAM5_X (")
    assert describe_mission_result(999) == "unknown result 999"


def test_connection_strings():
    assert str(parse_connection("udp:127.0.0.1:14550")) == "udpin:127.0.0.1:14550"
    for bad in ("ftp:/dev/ttyUSB0", "udpin:127.0.0.1", "tcp:host:99999", ""):
        with pytest.raises(TransportError, match="is not a connection"):
            parse_connection(bad)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        port = server.getsockname()[1]
    with pytest.raises(TransportError, match=f"cannot open tcp:127.0.0.1:{port}"):
        open_transport(f"tcp:127.0.0.1:{port}", timeout_s=2)


def test_a_serial_link_carries_mavlink_both_ways():
    """A telemetry radio, played by a pseudo-terminal."""
    import os
    import select

    pytest.importorskip("serial")
    master, slave = os.openpty()
    try:
        assert str(parse_connection(f"{os.ttyname(slave)},115200")) == f"serial:{os.ttyname(slave)}:115200"
        gcs = GroundStation.open(f"serial:{os.ttyname(slave)}:57600")
        try:
            link = new_link(system_id=1, component_id=1)
            beat = link.heartbeat_encode(M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 10, 4)
            data = pack(link, beat)
            os.write(master, data[:7])  # a stream: a packet may come in pieces
            gcs.poll(0.05)
            os.write(master, data[7:])
            gcs.connect(timeout_s=5)
            assert gcs.mode() == "AUTO"
            gcs.poll(0.05)
            readable, _, _ = select.select([master], [], [], 2.0)
            assert readable
            replies = new_link(system_id=0, component_id=0).parse_buffer(os.read(master, 4096)) or []
            assert any(m.get_type() == "HEARTBEAT" and m.type == M.MAV_TYPE_GCS for m in replies)
        finally:
            gcs.close()
    finally:
        os.close(master)
        os.close(slave)
    with pytest.raises(TransportError, match="cannot open serial:/dev/no-such-radio:57600"):
        open_transport("serial:/dev/no-such-radio")


def test_only_the_vehicles_own_answers_to_us_count(pair):
    gcs, sock, link, send = pair
    camera = new_link(system_id=1, component_id=99)
    sock.sendto(pack(camera, camera.command_ack_encode(400, M.MAV_RESULT_ACCEPTED, 0, 0, 255, 190)), gcs.address)
    send(link.command_ack_encode(400, M.MAV_RESULT_ACCEPTED, 0, 0, 77, 190))  # to another ground station
    with pytest.raises(GroundStationError, match="COMMAND_ACK"):
        gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=1.5)
    send(link.command_ack_encode(400, M.MAV_RESULT_DENIED, 0, 0, 255, 190))
    assert gcs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout_s=3) == M.MAV_RESULT_DENIED
