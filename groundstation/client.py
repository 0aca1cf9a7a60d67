"""A small MAVLink ground station: the reusable tester of the end-to-end tests and
the engine of the ground-station CLI. One UDP socket, pymavlink's MAVLink class.

    gcs = GroundStation.listen()            # bind 127.0.0.1:<free port>; start the autopilot with --gcs there
    gcs.connect(timeout_s=10)               # wait for the vehicle's heartbeat
    gcs.upload_mission(items)               # -> MAV_MISSION_RESULT
    gcs.set_mode("AUTO"); gcs.arm()         # -> MAV_RESULT
    gcs.wait_until_reached(3, timeout_s=60)
"""

from __future__ import annotations

import socket
import time
from typing import Callable, Iterable

from sailcommon.gcslink import (
    MODES,
    MissionItem,
    item_from_message,
    item_to_message,
    param_id_text,
)
from sailcommon.simlink import mavlink, new_link

__all__ = ["GroundStation", "GroundStationError"]

M = mavlink
GCS_SYSTEM_ID = 255
GCS_COMPONENT_ID = M.MAV_COMP_ID_MISSIONPLANNER


class GroundStationError(RuntimeError):
    pass


class GroundStation:
    def __init__(self, sock: socket.socket, *, system_id: int = GCS_SYSTEM_ID) -> None:
        self.sock = sock
        self.sock.settimeout(0.05)
        self.link = new_link(system_id=system_id, component_id=GCS_COMPONENT_ID)
        self.vehicle: tuple[str, int] | None = None
        self.target_system = 1
        self.statustexts: list[str] = []
        self.reached: list[int] = []
        self.last: dict[str, object] = {}
        self._next_heartbeat = 0.0

    @staticmethod
    def listen(host: str = "127.0.0.1", port: int = 0, *, system_id: int = GCS_SYSTEM_ID) -> "GroundStation":
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind((host, port))
        return GroundStation(sock, system_id=system_id)

    @property
    def address(self) -> tuple[str, int]:
        return self.sock.getsockname()

    def close(self) -> None:
        self.sock.close()

    # -- plumbing ---------------------------------------------------------------------------------

    def send(self, message) -> None:
        if self.vehicle is None:
            raise GroundStationError("no vehicle yet: call connect() first")
        self.sock.sendto(message.pack(self.link), self.vehicle)

    def poll(self) -> list:
        """Receive what is there (up to 50 ms); remember heartbeats, texts and reached waypoints."""
        now = time.monotonic()
        if self.vehicle is not None and now >= self._next_heartbeat:
            self._next_heartbeat = now + 1.0
            self.send(self.link.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE))
        try:
            data, address = self.sock.recvfrom(65535)
        except (socket.timeout, BlockingIOError):
            return []
        messages = [m for m in new_link(system_id=0, component_id=0).parse_buffer(data) or []
                    if m.get_type() != "BAD_DATA"]
        for message in messages:
            kind = message.get_type()
            self.last[kind] = message
            if kind == "HEARTBEAT" and message.type != M.MAV_TYPE_GCS and self.vehicle is None:
                self.vehicle = address
                self.target_system = message.get_srcSystem()
            elif kind == "STATUSTEXT":
                self.statustexts.append(param_id_text(message.text))
            elif kind == "MISSION_ITEM_REACHED":
                self.reached.append(int(message.seq))
        return messages

    def wait_for(self, predicate: Callable[[object], bool], *, timeout_s: float, what: str):
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for message in self.poll():
                if predicate(message):
                    return message
        raise GroundStationError(f"timed out after {timeout_s:g} s waiting for {what}")

    def connect(self, *, timeout_s: float = 10.0) -> None:
        self.wait_for(lambda m: m.get_type() == "HEARTBEAT" and m.type != M.MAV_TYPE_GCS, timeout_s=timeout_s,
                      what="the vehicle's heartbeat")

    # -- commands ---------------------------------------------------------------------------------

    def command(self, command: int, *params: float, timeout_s: float = 5.0) -> int:
        values = list(params) + [0.0] * (7 - len(params))
        self.send(self.link.command_long_encode(self.target_system, 1, command, 0, *values))
        ack = self.wait_for(lambda m: m.get_type() == "COMMAND_ACK" and m.command == command, timeout_s=timeout_s,
                            what=f"COMMAND_ACK for {command}")
        return int(ack.result)

    def arm(self, *, force: bool = False) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196 if force else 0)

    def disarm(self) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0)

    def set_mode(self, name: str) -> int:
        if name.upper() not in MODES:
            raise GroundStationError(f"unknown mode {name!r}; modes: {', '.join(MODES)}")
        return self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, MODES[name.upper()])

    def mode(self) -> str | None:
        heartbeat = self.last.get("HEARTBEAT")
        return {v: k for k, v in MODES.items()}.get(getattr(heartbeat, "custom_mode", None))

    def wait_until_reached(self, seq: int, *, timeout_s: float) -> None:
        if seq in self.reached:
            return
        self.wait_for(lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == seq, timeout_s=timeout_s,
                      what=f"MISSION_ITEM_REACHED {seq}")

    # -- missions --------------------------------------------------------------------------------

    def upload(self, items: Iterable[MissionItem], *, mission_type: int = M.MAV_MISSION_TYPE_MISSION,
               drop_every: int | None = None, timeout_s: float = 20.0) -> int:
        """Upload a plan; -> the MISSION_ACK result. drop_every=N leaves every Nth item request
        unanswered once (a lost packet) to exercise the vehicle's re-requests."""
        items = list(items)
        self.send(self.link.mission_count_encode(self.target_system, 1, len(items), mission_type))
        requests = 0
        dropped: set[int] = set()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for message in self.poll():
                kind = message.get_type()
                if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and message.mission_type == mission_type:
                    requests += 1
                    seq = int(message.seq)
                    if drop_every and requests % drop_every == 0 and seq not in dropped:
                        dropped.add(seq)
                        continue
                    self.send(item_to_message(self.link, items[seq], target_system=self.target_system,
                                              target_component=1, mission_type=mission_type))
                elif kind == "MISSION_ACK" and message.mission_type == mission_type:
                    return int(message.type)
        raise GroundStationError(f"mission upload timed out after {timeout_s:g} s")

    def upload_mission(self, items: Iterable[MissionItem], **kwargs) -> int:
        return self.upload(items, mission_type=M.MAV_MISSION_TYPE_MISSION, **kwargs)

    def upload_fence(self, items: Iterable[MissionItem], **kwargs) -> int:
        return self.upload(items, mission_type=M.MAV_MISSION_TYPE_FENCE, **kwargs)

    def download(self, *, mission_type: int = M.MAV_MISSION_TYPE_MISSION, timeout_s: float = 10.0) -> list[MissionItem]:
        self.send(self.link.mission_request_list_encode(self.target_system, 1, mission_type))
        count = self.wait_for(lambda m: m.get_type() == "MISSION_COUNT" and m.mission_type == mission_type,
                              timeout_s=timeout_s, what="MISSION_COUNT").count
        items = []
        for seq in range(count):
            self.send(self.link.mission_request_int_encode(self.target_system, 1, seq, mission_type))
            message = self.wait_for(lambda m: m.get_type() == "MISSION_ITEM_INT" and m.seq == seq
                                    and m.mission_type == mission_type, timeout_s=timeout_s,
                                    what=f"MISSION_ITEM_INT {seq}")
            items.append(item_from_message(message))
        self.send(self.link.mission_ack_encode(self.target_system, 1, M.MAV_MISSION_ACCEPTED, mission_type))
        return items

    def clear(self, *, mission_type: int = M.MAV_MISSION_TYPE_MISSION, timeout_s: float = 5.0) -> int:
        self.send(self.link.mission_clear_all_encode(self.target_system, 1, mission_type))
        return int(self.wait_for(lambda m: m.get_type() == "MISSION_ACK", timeout_s=timeout_s, what="MISSION_ACK").type)

    # -- parameters --------------------------------------------------------------------------------

    def parameters(self, *, timeout_s: float = 10.0) -> dict[str, float]:
        self.send(self.link.param_request_list_encode(self.target_system, 1))
        values: dict[str, float] = {}
        count = None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and (count is None or len(values) < count):
            for message in self.poll():
                if message.get_type() == "PARAM_VALUE":
                    values[param_id_text(message.param_id)] = float(message.param_value)
                    count = int(message.param_count)
        if count is None or len(values) < count:
            raise GroundStationError("parameter list incomplete")
        return values

    def set_parameter(self, name: str, value: float, *, timeout_s: float = 5.0) -> float:
        """-> the value the vehicle reports back (the old one when it refused)."""
        self.send(self.link.param_set_encode(self.target_system, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
        reply = self.wait_for(lambda m: m.get_type() == "PARAM_VALUE" and param_id_text(m.param_id) == name,
                              timeout_s=timeout_s, what=f"PARAM_VALUE {name}")
        return float(reply.param_value)
