"""QGroundControl's connection sequence for an ArduPilot Rover boat, replayed against the vehicle message by
message as QGroundControl's source sends it (master, 2026), and the messages its vehicle and map views read.

From QGroundControl's source:
- MultiVehicleManager: a vehicle is the HEARTBEAT of component 1; QGC heartbeats as MAV_TYPE_GCS.
- APMFirmwarePlugin::initializeStreamRates: REQUEST_DATA_STREAM RAW_SENSORS 2, EXTENDED_STATUS 2, RC_CHANNELS 2,
  POSITION 3, EXTRA1 10, EXTRA2 10, EXTRA3 3 Hz; SET_MESSAGE_INTERVAL HOME_POSITION and EXTENDED_SYS_STATE 1 Hz.
  It sends them again whenever 10 s pass without a BATTERY_STATUS or a HOME_POSITION.
- InitialConnectStateMachine: REQUEST_MESSAGE AUTOPILOT_VERSION, then AVAILABLE_MODES one index at a time
  (StandardModes), COMPONENT_METADATA (an ArduPilot vehicle's UNSUPPORTED is expected), the parameters (MAVLink
  FTP @PARAM/param.pck first, PARAM_REQUEST_LIST when it is not found), then the mission, and the fence only when
  AUTOPILOT_VERSION has MISSION_FENCE (and MAVLink 2); rally points only with MISSION_RALLY.
- PlanManager: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT each -> MISSION_ITEM_INT (plain
  MISSION_ITEM is ignored) -> MISSION_ACK.
- Vehicle::setFlightMode for ArduPilot: COMMAND_LONG DO_SET_MODE (param1 1, param2 the custom mode);
  startMission when disarmed: GUIDED, arm, MAV_CMD_MISSION_START.
"""

from __future__ import annotations

import socket
import struct
import time
from collections.abc import Callable

import pytest

from sailcommon.gcslink import GCS_SYSTEM_ID, param_id_text
from sailcommon.mavlink_setup import AvailableModesMessage, mavlink, new_link, pack
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e

M = mavlink
QGC_COMPONENT = M.MAV_COMP_ID_MISSIONPLANNER  # 190, QGroundControl's component id
QGC_STREAM_RATES_HZ = (
    (M.MAV_DATA_STREAM_RAW_SENSORS, 2),
    (M.MAV_DATA_STREAM_EXTENDED_STATUS, 2),
    (M.MAV_DATA_STREAM_RC_CHANNELS, 2),
    (M.MAV_DATA_STREAM_POSITION, 3),
    (M.MAV_DATA_STREAM_EXTRA1, 10),
    (M.MAV_DATA_STREAM_EXTRA2, 10),
    (M.MAV_DATA_STREAM_EXTRA3, 3),
)
# The messages QGroundControl's vehicle, GPS, battery, wind and map fact groups read for an ArduPilot boat.
VIEW_MESSAGES = (
    "HEARTBEAT",
    "SYS_STATUS",
    "GPS_RAW_INT",
    "GLOBAL_POSITION_INT",
    "ATTITUDE",
    "VFR_HUD",
    "EXTENDED_SYS_STATE",
    "BATTERY_STATUS",
    "WIND",
    "HOME_POSITION",
    "MISSION_CURRENT",
)


class QgcLike:
    """QGroundControl's side of the link, as its source sends it: one UDP socket where the vehicle sends."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.link = new_link(system_id=GCS_SYSTEM_ID, component_id=QGC_COMPONENT)
        self.reader = new_link(system_id=GCS_SYSTEM_ID, component_id=QGC_COMPONENT)
        self.vehicle: tuple[str, int] | None = None
        self.heard: dict[str, int] = {}
        self._last_heartbeat = 0.0
        self._pending: list = []

    def send(self, message) -> None:
        assert self.vehicle is not None
        self.sock.sendto(pack(self.link, message), self.vehicle)

    def poll(self, timeout_s: float = 0.05) -> list:
        self.sock.settimeout(timeout_s)
        messages = []
        try:
            while True:
                data, address = self.sock.recvfrom(65535)
                self.vehicle = self.vehicle or address
                for message in self.reader.parse_buffer(data) or []:
                    if message.get_type() != "BAD_DATA":
                        self.heard[message.get_type()] = self.heard.get(message.get_type(), 0) + 1
                        messages.append(message)
                self.sock.settimeout(0.0)
        except (BlockingIOError, TimeoutError):
            pass
        if self.vehicle is not None and time.monotonic() - self._last_heartbeat > 1.0:
            self._last_heartbeat = time.monotonic()
            self.send(self.link.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        return messages

    def wait(self, condition: Callable, *, what: str, timeout_s: float = 20.0) -> list:
        """Every message until one meets the condition (that one last)."""
        seen = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            batch, self._pending = self._pending or self.poll(), []
            for index, message in enumerate(batch):
                seen.append(message)
                if condition(message):
                    self._pending = batch[index + 1 :]  # the rest is the next wait's
                    return seen
        raise AssertionError(f"QGroundControl would still be waiting for {what}")

    def command(self, command: int, *params: float) -> tuple[int, list]:
        """COMMAND_LONG as Vehicle::sendMavCommand sends it; -> (the ACK's result, what came with it)."""
        values = [*params, *([0.0] * (7 - len(params)))]
        self.send(self.link.command_long_encode(1, 1, command, 0, *values))
        seen = self.wait(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, what=f"ACK {command}")
        seen += self._drain(0.3)  # what the answer sends after its ACK
        return seen[[m.get_type() for m in seen].index("COMMAND_ACK")].result, seen

    def _drain(self, seconds: float) -> list:
        end, seen = time.monotonic() + seconds, self._pending
        self._pending = []
        while time.monotonic() < end:
            seen += self.poll()
        return seen

    def download(self, mission_type: int) -> list:
        """PlanManager's read: MISSION_REQUEST_LIST, then MISSION_REQUEST_INT for each, then MISSION_ACK."""
        self.send(self.link.mission_request_list_encode(1, 1, mission_type))
        count = self.wait(
            lambda m: m.get_type() == "MISSION_COUNT" and m.mission_type == mission_type, what="MISSION_COUNT"
        )[-1].count
        items = []
        for seq in range(count):
            self.send(self.link.mission_request_int_encode(1, 1, seq, mission_type))
            items.append(
                self.wait(lambda m, seq=seq: m.get_type() == "MISSION_ITEM_INT" and m.seq == seq, what=f"item {seq}")[
                    -1
                ]
            )
        self.send(self.link.mission_ack_encode(1, 1, M.MAV_MISSION_ACCEPTED, mission_type))
        return items


def _ftp_open_params(link) -> object:
    """MAVLink FTP OpenFileRO of @PARAM/param.pck, as ParameterManager asks an ArduPilot vehicle first."""
    path = b"@PARAM/param.pck"
    header = struct.pack("<HBBBBBBI", 0, 0, 4, len(path), 0, 0, 0, 0)
    payload = header + path
    return link.file_transfer_protocol_encode(0, 1, 1, list(payload + bytes(251 - len(payload))))


def test_qgroundcontrol_connects_downloads_and_starts_a_mission(tmp_path):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
        with (
            running_sitl("--wind", "5@-135", "--seed", "5", "--heading", "135", truth=False) as sitl,
            running_autopilot(sim_port=sitl.port, gcs_port=port, state_file=""),
        ):
            qgc = QgcLike(sock)
            heartbeat = qgc.wait(
                lambda m: m.get_type() == "HEARTBEAT" and m.get_srcComponent() == 1, what="the vehicle"
            )[-1]
            assert (heartbeat.type, heartbeat.autopilot) == (M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA)

            # initializeStreamRates
            for stream, rate_hz in QGC_STREAM_RATES_HZ:
                qgc.send(qgc.link.request_data_stream_encode(1, 1, stream, rate_hz, 1))
            for message_id in (M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE):
                assert qgc.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, message_id, 1e6)[0] == M.MAV_RESULT_ACCEPTED

            # AUTOPILOT_VERSION: the capabilities that choose QGroundControl's protocols
            result, seen = qgc.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
            assert result == M.MAV_RESULT_ACCEPTED
            version = next((m for m in seen if m.get_type() == "AUTOPILOT_VERSION"), None)
            assert version is not None
            for bit in ("MISSION_INT", "MISSION_FENCE", "MAVLINK2", "COMMAND_INT", "PARAM_ENCODE_C_CAST"):
                assert version.capabilities & getattr(M, f"MAV_PROTOCOL_CAPABILITY_{bit}"), bit
            assert not version.capabilities & M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY  # so QGC asks for no rally

            # StandardModes: one index at a time, until the count the first answer gives
            modes, index, count = [], 1, 1
            while index <= count:
                result, seen = qgc.command(M.MAV_CMD_REQUEST_MESSAGE, AvailableModesMessage.id, index)
                assert result == M.MAV_RESULT_ACCEPTED
                mode = next(m for m in seen if m.get_type() == "AVAILABLE_MODES" and m.mode_index == index)
                modes.append((mode.mode_name, mode.custom_mode))
                count, index = mode.number_modes, index + 1
            assert modes == [("HOLD", 4), ("LOITER", 5), ("AUTO", 10), ("RTL", 11), ("GUIDED", 15)]

            # CompInfo: an ArduPilot vehicle has no component metadata; an answer, at once
            assert qgc.command(M.MAV_CMD_REQUEST_MESSAGE, 397)[0] == M.MAV_RESULT_UNSUPPORTED

            # Parameters: FTP first, not found, then the list; every index once, the count consistent
            qgc.send(_ftp_open_params(qgc.link))
            nak = qgc.wait(lambda m: m.get_type() == "FILE_TRANSFER_PROTOCOL", what="the FTP answer")[-1]
            assert bytes(nak.payload)[3] == 129  # NAK: QGC goes to PARAM_REQUEST_LIST at once
            qgc.send(qgc.link.param_request_list_encode(1, 1))
            values = {}
            first = qgc.wait(lambda m: m.get_type() == "PARAM_VALUE", what="PARAM_VALUE")[-1]
            values[first.param_index] = first
            while len(values) < first.param_count:
                for m in qgc.wait(lambda m: m.get_type() == "PARAM_VALUE", what="the next PARAM_VALUE"):
                    if m.get_type() == "PARAM_VALUE":
                        assert m.param_count == first.param_count
                        values[m.param_index] = m
            assert sorted(values) == list(range(first.param_count))
            types = {param_id_text(m.param_id): m.param_type for m in values.values()}
            assert types["ARMING_CHECK"] == M.MAV_PARAM_TYPE_INT32 and types["CTL_R"] == M.MAV_PARAM_TYPE_REAL32

            # Plan: the mission, then the fence (MISSION_FENCE); each downloads, even empty
            assert qgc.download(M.MAV_MISSION_TYPE_MISSION) == []
            assert qgc.download(M.MAV_MISSION_TYPE_FENCE) == []

            # What the views read, at the rates asked (wait for the GPS fix, the battery, the wind and home)
            qgc.heard.clear()
            qgc.wait(lambda m: all(qgc.heard.get(n) for n in VIEW_MESSAGES), what="every view message", timeout_s=30)
            qgc.heard.clear()
            qgc._drain(2.0)
            assert qgc.heard.get("ATTITUDE", 0) >= 10  # EXTRA1 at 10 Hz: not the 1 Hz of an unasked stream
            status = qgc.wait(lambda m: m.get_type() == "SYS_STATUS", what="SYS_STATUS")[-1]
            assert status.onboard_control_sensors_present & M.MAV_SYS_STATUS_SENSOR_BATTERY
            assert status.voltage_battery != 65535  # the simulated battery (sitl.power)

            # A mission uploaded as PlanManager writes it (home at 0, MAV_FRAME_GLOBAL), then startMission
            home = qgc.wait(lambda m: m.get_type() == "HOME_POSITION", what="HOME_POSITION")[-1]
            items = [(home.latitude, home.longitude, M.MAV_FRAME_GLOBAL)]
            items.append((home.latitude - 3000, home.longitude + 4000, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT))
            qgc.send(qgc.link.mission_count_encode(1, 1, len(items), M.MAV_MISSION_TYPE_MISSION))
            for seq, (lat, lon, frame) in enumerate(items):
                qgc.wait(
                    lambda m, seq=seq: m.get_type() == "MISSION_REQUEST_INT" and m.seq == seq, what=f"request {seq}"
                )
                qgc.send(
                    qgc.link.mission_item_int_encode(
                        1, 1, seq, frame, M.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1, 0, 0, 0, 0, lat, lon, 0, 0
                    )
                )
            ack = qgc.wait(lambda m: m.get_type() == "MISSION_ACK", what="MISSION_ACK")[-1]
            assert ack.type == M.MAV_MISSION_ACCEPTED
            custom = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
            assert qgc.command(M.MAV_CMD_DO_SET_MODE, custom, 15)[0] == M.MAV_RESULT_ACCEPTED  # GUIDED
            deadline = time.monotonic() + 30
            while qgc.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)[0] != M.MAV_RESULT_ACCEPTED:
                assert time.monotonic() < deadline, "never armable"
            assert qgc.command(M.MAV_CMD_MISSION_START, 0, 0)[0] == M.MAV_RESULT_ACCEPTED
            auto = qgc.wait(lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == 10, what="AUTO")[-1]
            assert auto.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
            current = qgc.wait(lambda m: m.get_type() == "MISSION_CURRENT", what="MISSION_CURRENT")[-1]
            assert current.seq == 1 and current.mission_state == M.MISSION_STATE_ACTIVE
