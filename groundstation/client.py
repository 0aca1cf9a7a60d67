"""A MAVLink ground station: the engine of the `groundstation` command and the tester
of the end-to-end tests. Standard MAVLink only (the mission, command and
parameter protocols as ArduPilot and PX4 implement them), so it drives any
ArduPilot Rover or PX4 vehicle as well as ours.

    gcs = GroundStation.open("udpin:127.0.0.1:14550")   # or GroundStation.listen() on a free port
    gcs.connect(timeout_s=10)               # wait for the vehicle's heartbeat
    gcs.upload_mission(items)               # -> MAV_MISSION_RESULT
    gcs.set_mode("AUTO"); gcs.arm()         # -> MAV_RESULT
    gcs.wait_until_reached(3, timeout_s=60)

Every request is retried as real ground stations do (a lost packet costs a
second, not the operation); the vehicle's STATUSTEXTs are kept so a refusal
can be explained (`texts_since`).
"""

from __future__ import annotations

import contextlib
import secrets
import struct
import time
from collections.abc import Callable, Iterable
from typing import Any

from groundstation import modes
from groundstation.transport import DEFAULT_CONNECTION, Connection, Transport, TransportError, open_transport
from sailcommon.gcslink import (
    FORCE_ARM_MAGIC,
    GCS_SYSTEM_ID,
    MissionItem,
    item_from_message,
    item_to_message,
    param_id_text,
    unknown_parameter_text,
)
from sailcommon.mavlink_setup import AvailableModesMessage, float32, mavlink, new_link, pack
from sailcommon.signing import (
    advance_timestamp,
    check_frame,
    is_signed,
    start_signing,
    stop_signing,
    timestamp_from_unix,
)

__all__ = ["GroundStation", "GroundStationError", "LinkStats"]

M = mavlink
GCS_COMPONENT_ID = M.MAV_COMP_ID_MISSIONPLANNER
_RETRY_S = 1.0  # re-send a request that got no answer after this long
_RETRIES = 5
_QUICK_RETRY_S = 0.5  # mission items and parameters: small exchanges, where a lossy link costs a retry each


class GroundStationError(RuntimeError):
    pass


class LinkStats:
    """Packet loss from the MAVLink sequence numbers of each sender, and the message rate."""

    def __init__(self) -> None:
        self.received = 0
        self.lost = 0
        self.refused = 0
        """frames refused by signing: unsigned, wrongly signed or replayed"""
        self.first_s: float | None = None
        self.last_s: float | None = None
        self._last_seq: dict[tuple[int, int], int] = {}

    def count(self, message: Any, now_s: float) -> None:
        self.received += 1
        self.first_s = now_s if self.first_s is None else self.first_s
        self.last_s = now_s
        sender = (message.get_srcSystem(), message.get_srcComponent())
        seq = message.get_seq()
        if sender in self._last_seq:
            gap = (seq - self._last_seq[sender] - 1) % 256
            if gap < 128:  # a larger "gap" is a restart or reordering, not 128+ lost packets
                self.lost += gap
        self._last_seq[sender] = seq

    @property
    def loss_percent(self) -> float:
        total = self.received + self.lost
        return 100.0 * self.lost / total if total else 0.0

    def rate_hz(self) -> float:
        if self.first_s is None or self.last_s is None or self.last_s <= self.first_s:
            return 0.0
        return (self.received - 1) / (self.last_s - self.first_s)


class GroundStation:
    def __init__(
        self,
        transport: Transport,
        *,
        system_id: int = GCS_SYSTEM_ID,
        target_system: int | None = None,
        signing_key: bytes | None = None,
    ) -> None:
        self.transport = transport
        self.link = new_link(system_id=system_id, component_id=GCS_COMPONENT_ID)
        if signing_key is not None:
            self.sign_with(signing_key)
        self._stream_parser = new_link(system_id=0, component_id=0)
        self.wanted_system = target_system
        self.target_system = target_system or 1
        self.target_component = M.MAV_COMP_ID_AUTOPILOT1
        self.identified = False
        self.vehicle_type: int | None = None
        self.autopilot: int | None = None
        self.statustexts: list[str] = []
        self.reached: list[int] = []
        self.last: dict[str, Any] = {}
        self._offered: dict[int, tuple[str, int]] = {}
        """AVAILABLE_MODES heard: mode index -> (name, custom mode)"""
        self._offered_count: int | None = None
        self.last_heard_s: dict[str, float] = {}
        self.stats = LinkStats()
        self.param_types: dict[str, int] = {}
        self.listeners: list[Callable[[Any], None]] = []
        self._chunks: dict[int, dict[int, str]] = {}
        self.vehicle_signs: bool | None = None
        """whether the vehicle's last frame was signed (MAVLink 2 signing); None before it is heard"""
        self._next_heartbeat = 0.0

    @staticmethod
    def open(
        connection: str | Connection = DEFAULT_CONNECTION,
        *,
        system_id: int = GCS_SYSTEM_ID,
        target_system: int | None = None,
        signing_key: bytes | None = None,
    ) -> GroundStation:
        return GroundStation(
            open_transport(connection), system_id=system_id, target_system=target_system, signing_key=signing_key
        )

    @staticmethod
    def listen(host: str = "127.0.0.1", port: int = 0, *, system_id: int = GCS_SYSTEM_ID) -> GroundStation:
        return GroundStation.open(f"udpin:{host}:{port}", system_id=system_id)

    @property
    def address(self) -> tuple[str, int]:
        return self.transport.local_address

    @property
    def vehicle(self) -> tuple[str, int] | None:
        """Where the vehicle is (None until it is heard)."""
        return self.transport.peer if self.identified else None

    @vehicle.setter
    def vehicle(self, address: tuple[str, int] | None) -> None:
        self.identified = address is not None
        if self.transport.connection.kind == "udpin":
            self.transport.peer = address

    def close(self) -> None:
        self.transport.close()

    def sign_with(self, key: bytes | None) -> None:
        """Sign what we send with `key` and accept only the vehicle's frames signed with it (None: neither)."""
        if key is None:
            stop_signing(self.link)
        else:
            # A link id of its own: two ground-station processes with the same system id are two streams,
            # not one that each sees going backwards.
            start_signing(self.link, key, timestamp=timestamp_from_unix(time.time()), link_id=secrets.randbelow(256))

    # -- plumbing ---------------------------------------------------------------------------------

    def send(self, message: Any) -> None:
        if not self.identified and self.transport.peer is None:
            raise GroundStationError("no vehicle yet: call connect() first")
        self.transport.send(self._pack(message))

    def _pack(self, message: Any) -> bytes:
        if self.link.signing.secret_key is not None:  # the signing timestamp follows the clock, never back
            advance_timestamp(self.link, timestamp_from_unix(time.time()))
        return pack(self.link, message)

    def _heartbeat(self, now: float) -> None:
        if now >= self._next_heartbeat and self.transport.peer is not None:
            self._next_heartbeat = now + 1.0
            beat = self.link.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE)
            self.transport.send(self._pack(beat))

    def poll(self, timeout_s: float = 0.05) -> list[Any]:
        """Receive what comes within timeout_s; remember the vehicle, the latest of each message, texts."""
        now = time.monotonic()
        self._heartbeat(now)
        messages: list[Any] = []
        for data, address in self.transport.receive(timeout_s):
            parser = self._stream_parser if self.transport.stream else new_link(system_id=0, component_id=0)
            try:
                parsed = parser.parse_buffer(data) or []
            except Exception:
                parsed = []
            for message in parsed:
                if message.get_type() == "BAD_DATA":
                    continue
                if check_frame(self.link, message) is not None:
                    self.stats.refused += 1
                    continue
                if self._accept(message, address):
                    self.vehicle_signs = is_signed(bytes(message.get_msgbuf()))
                    messages.append(message)
        now = time.monotonic()
        for message in messages:
            self.stats.count(message, now)
            kind = message.get_type()
            self.last[kind] = message
            self.last_heard_s[kind] = now
            if kind == "NAMED_VALUE_FLOAT":
                self.last[f"NAMED_VALUE_FLOAT:{param_id_text(message.name)}"] = message
            elif kind == "STATUSTEXT":
                text = self._join_statustext(message)
                if text is None:
                    continue  # a chunk of a longer text: its listeners hear the whole text
                self.statustexts.append(text)
            elif kind == "MISSION_ITEM_REACHED":
                self.reached.append(int(message.seq))
            elif kind == "PARAM_VALUE":
                self.param_types[param_id_text(message.param_id)] = int(message.param_type)
            elif kind == "AVAILABLE_MODES":
                self._offered_count = int(message.number_modes)
                self._offered[int(message.mode_index)] = (param_id_text(message.mode_name), int(message.custom_mode))
            for listener in self.listeners:
                listener(message)
        return messages

    def _join_statustext(self, message: Any) -> str | None:
        """The text, or None while a chunked one (MAVLink 2: id, chunk_seq) is incomplete."""
        text = param_id_text(message.text)
        text_id = int(getattr(message, "id", 0))
        if text_id == 0:
            return text
        parts = self._chunks.setdefault(text_id, {})
        parts[int(getattr(message, "chunk_seq", 0))] = text
        raw = message.text if isinstance(message.text, (bytes, bytearray)) else message.text.encode()
        if len(raw.rstrip(b"\0")) >= 50:
            return None  # a full chunk: more follow (a text of exactly 50k bytes ends with an empty chunk)
        del self._chunks[text_id]
        return "".join(parts[i] for i in sorted(parts))

    def _accept(self, message: Any, address: tuple[str, int] | None) -> bool:
        """Only the vehicle's messages count; the first vehicle heartbeat (of the wanted system) picks it."""
        source = message.get_srcSystem()
        if message.get_type() == "HEARTBEAT" and message.type == M.MAV_TYPE_GCS:
            return False
        if not self.identified:
            if message.get_type() != "HEARTBEAT" or (self.wanted_system not in (None, source)):
                return False
            if message.autopilot == M.MAV_AUTOPILOT_INVALID:
                return False  # a peripheral (a simulator, a camera), not a vehicle
            self.identified = True
            self.target_system = source
            self.target_component = message.get_srcComponent()
            self.vehicle_type, self.autopilot = int(message.type), int(message.autopilot)
            if address is not None and self.transport.connection.kind == "udpin":
                self.transport.peer = address
            self._next_heartbeat = 0.0
        if source != self.target_system or message.get_srcComponent() != self.target_component:
            return False  # another system, or another component of it (a camera, a companion computer)
        # An answer addressed to another ground station is not ours (0: broadcast).
        own_system, own_component = self.link.srcSystem, self.link.srcComponent
        if getattr(message, "target_system", 0) not in (0, own_system):
            return False
        return getattr(message, "target_component", 0) in (0, own_component)

    def wait_for(
        self,
        predicate: Callable[[Any], bool],
        *,
        timeout_s: float,
        what: str,
        resend: Callable[[], None] | None = None,
        retry_s: float = _RETRY_S,
    ) -> Any:
        """The first message that satisfies predicate; resend() is called every retry_s without one."""
        deadline = time.monotonic() + timeout_s
        next_resend = time.monotonic() + retry_s
        while time.monotonic() < deadline:
            for message in self.poll():
                if predicate(message):
                    return message
            if resend is not None and time.monotonic() >= next_resend:
                next_resend = time.monotonic() + retry_s
                resend()
        raise GroundStationError(f"timed out after {timeout_s:.1f} s waiting for {what}")

    def connect(self, *, timeout_s: float = 10.0) -> None:
        if self.identified:
            return
        self.wait_for(
            lambda m: m.get_type() == "HEARTBEAT",
            timeout_s=timeout_s,
            what="the vehicle's heartbeat",
            resend=lambda: self._heartbeat(time.monotonic()),
        )

    def texts_since(self, index: int) -> list[str]:
        return self.statustexts[index:]

    # -- commands ---------------------------------------------------------------------------------

    def command(self, command: int, *params: float, timeout_s: float = 5.0) -> int:
        """COMMAND_LONG, re-sent (confirmation + 1) until its COMMAND_ACK; -> MAV_RESULT."""
        values = list(params) + [0.0] * (7 - len(params))
        attempts = [0]

        def send() -> None:
            confirmation = min(attempts[0], 255)
            attempts[0] += 1
            self.send(
                self.link.command_long_encode(self.target_system, self.target_component, command, confirmation, *values)
            )

        send()
        return self._ack(command, send, timeout_s)

    def command_int(
        self,
        command: int,
        *,
        frame: int,
        params: tuple[float, float, float, float] = (0, 0, 0, 0),
        x: int = 0,
        y: int = 0,
        z: float = 0.0,
        timeout_s: float = 5.0,
    ) -> int:
        def send() -> None:
            self.send(
                self.link.command_int_encode(
                    self.target_system, self.target_component, frame, command, 0, 0, *params, x, y, z
                )
            )

        send()
        return self._ack(command, send, timeout_s)

    def _ack(self, command: int, resend: Callable[[], None], timeout_s: float) -> int:
        deadline = time.monotonic() + timeout_s
        while True:
            ack = self.wait_for(
                lambda m: m.get_type() == "COMMAND_ACK" and m.command == command,
                timeout_s=max(0.1, deadline - time.monotonic()),
                what=f"COMMAND_ACK for {command_name(command)}",
                resend=resend,
            )
            if ack.result != M.MAV_RESULT_IN_PROGRESS:
                return int(ack.result)
            resend = _nothing  # in progress: the vehicle has it, wait for the final answer

    def arm(self, *, force: bool = False) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, FORCE_ARM_MAGIC if force else 0)

    def disarm(self, *, force: bool = False) -> int:
        return self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_MAGIC if force else 0)

    def vehicle_modes(self, *, timeout_s: float = 2.0) -> dict[str, int] | None:
        """The modes the vehicle says it takes (AVAILABLE_MODES, asked for once: name -> custom mode), or None
        when it does not say (ArduPilot, PX4 before 1.15): then only the firmware's mode table is known."""
        if self._offered_count is None:
            result = self.command(M.MAV_CMD_REQUEST_MESSAGE, AVAILABLE_MODES_ID, 0, timeout_s=timeout_s)
            if result != M.MAV_RESULT_ACCEPTED:
                self._offered_count = 0
            elif len(self._offered) < (self._offered_count or 1):
                with contextlib.suppress(GroundStationError):  # some lost: the ones heard still count
                    self.wait_for(
                        lambda m: self._offered_count is not None and len(self._offered) >= self._offered_count,
                        timeout_s=timeout_s,
                        what="AVAILABLE_MODES",
                    )
                if self._offered_count is None:
                    self._offered_count = 0
        if not self._offered:
            return None
        return {name.upper(): custom for _, (name, custom) in sorted(self._offered.items())}

    def mode_names(self) -> tuple[str, ...]:
        offered = self.vehicle_modes()
        return tuple(offered) if offered else modes.names(self.vehicle_type, self.autopilot)

    def set_mode(self, name: str) -> int:
        offered = self.vehicle_modes()
        key = name.strip().upper()
        if offered is not None:
            request = (float(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(offered[key]), 0.0) if key in offered else None
        else:
            request = modes.request(name, vehicle_type=self.vehicle_type, autopilot=self.autopilot)
        if request is None:
            raise GroundStationError(f"unknown mode {name!r}; this vehicle's modes: {', '.join(self.mode_names())}")
        return self.command(M.MAV_CMD_DO_SET_MODE, *request)

    def mode(self) -> str | None:
        heartbeat = self.last.get("HEARTBEAT")
        if heartbeat is None:
            return None
        return modes.name_of(int(heartbeat.custom_mode), vehicle_type=self.vehicle_type, autopilot=self.autopilot)

    def armed(self) -> bool | None:
        heartbeat = self.last.get("HEARTBEAT")
        return None if heartbeat is None else bool(heartbeat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)

    def wait_until_reached(self, seq: int, *, timeout_s: float) -> None:
        if seq in self.reached:
            return
        self.wait_for(
            lambda m: m.get_type() == "MISSION_ITEM_REACHED" and m.seq == seq,
            timeout_s=timeout_s,
            what=f"MISSION_ITEM_REACHED {seq}",
        )

    def home_position(self, *, timeout_s: float = 5.0) -> Any:
        """The vehicle's HOME_POSITION: the latest heard, else asked for (MAV_CMD_REQUEST_MESSAGE, and the
        older MAV_CMD_GET_HOME_POSITION that MAVProxy sends) until it comes; GroundStationError if not."""
        if "HOME_POSITION" in self.last:
            return self.last["HOME_POSITION"]

        def ask() -> None:
            for command, param1 in (
                (M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_HOME_POSITION),
                (M.MAV_CMD_GET_HOME_POSITION, 0),
            ):
                self.send(
                    self.link.command_long_encode(
                        self.target_system, self.target_component, command, 0, param1, 0, 0, 0, 0, 0, 0
                    )
                )

        ask()
        return self.wait_for(
            lambda m: m.get_type() == "HOME_POSITION", timeout_s=timeout_s, what="HOME_POSITION", resend=ask
        )

    # -- missions --------------------------------------------------------------------------------

    def upload(
        self,
        items: Iterable[MissionItem],
        *,
        mission_type: int = M.MAV_MISSION_TYPE_MISSION,
        drop_every: int | None = None,
        timeout_s: float = 30.0,
    ) -> int:
        """Upload a plan; -> the MISSION_ACK result. MISSION_COUNT is re-sent until the first request
        comes; every request is answered; when the vehicle goes quiet (our item or its next request lost,
        or its final ACK), the last item is sent again, which the vehicle answers with its request or the
        ACK again. An ACCEPTED ACK counts only once the last item has gone (an earlier one is a late copy
        of the previous upload's). drop_every=N leaves every Nth item request unanswered once (a lost
        packet) to exercise the vehicle's re-requests."""
        items = list(items)
        count = self.link.mission_count_encode(self.target_system, self.target_component, len(items), mission_type)
        self.send(count)
        requests = 0
        dropped: set[int] = set()
        requested = False
        last_sent: Any = None
        sent_last_item = not items
        deadline = time.monotonic() + timeout_s
        quiet_until = time.monotonic() + _RETRY_S
        count_sends = 1
        while time.monotonic() < deadline:
            for message in self.poll():
                kind = message.get_type()
                if getattr(message, "mission_type", mission_type) != mission_type:
                    continue
                if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                    requested = True
                    requests += 1
                    quiet_until = time.monotonic() + _RETRY_S
                    seq = int(message.seq)
                    if not 0 <= seq < len(items):
                        continue
                    if drop_every and requests % drop_every == 0 and seq not in dropped:
                        dropped.add(seq)
                        continue
                    last_sent = item_to_message(
                        self.link,
                        items[seq],
                        target_system=self.target_system,
                        target_component=self.target_component,
                        mission_type=mission_type,
                    )
                    sent_last_item = sent_last_item or seq == len(items) - 1
                    self.send(last_sent)
                elif kind == "MISSION_ACK" and (message.type != M.MAV_MISSION_ACCEPTED or sent_last_item):
                    return int(message.type)
            if time.monotonic() < quiet_until:
                continue
            quiet_until = time.monotonic() + _RETRY_S
            if requested and last_sent is not None:
                self.send(last_sent)
            elif not requested and items:
                if count_sends > _RETRIES:
                    break
                count_sends += 1
                self.send(count)
        raise GroundStationError(
            f"{mission_type_name(mission_type)} upload timed out: "
            + (
                "the vehicle stopped asking for items"
                if requested
                else f"no answer to MISSION_COUNT after {count_sends} tries"
            )
        )

    def upload_mission(self, items: Iterable[MissionItem], **kwargs: Any) -> int:
        return self.upload(items, mission_type=M.MAV_MISSION_TYPE_MISSION, **kwargs)

    def upload_fence(self, items: Iterable[MissionItem], **kwargs: Any) -> int:
        return self.upload(items, mission_type=M.MAV_MISSION_TYPE_FENCE, **kwargs)

    def download(self, *, mission_type: int = M.MAV_MISSION_TYPE_MISSION, timeout_s: float = 10.0) -> list[MissionItem]:
        """The vehicle's plan of one type; GroundStationError when it refuses (MISSION_ACK instead of a count)."""

        def request_list() -> None:
            self.send(self.link.mission_request_list_encode(self.target_system, self.target_component, mission_type))

        request_list()
        answer = self.wait_for(
            lambda m: (
                getattr(m, "mission_type", 0) == mission_type
                and (
                    m.get_type() == "MISSION_COUNT"
                    # a refusal; an ACCEPTED one is a late copy of an upload's, not an answer to the list
                    or (m.get_type() == "MISSION_ACK" and m.type != M.MAV_MISSION_ACCEPTED)
                )
            ),
            timeout_s=timeout_s,
            what="MISSION_COUNT",
            resend=request_list,
        )
        if answer.get_type() == "MISSION_ACK":
            raise GroundStationError(
                f"the vehicle refused the {mission_type_name(mission_type)} download: "
                f"{describe_mission_result(int(answer.type))}"
            )
        items = []
        for seq in range(int(answer.count)):

            def request_item(seq: int = seq) -> None:
                self.send(
                    self.link.mission_request_int_encode(self.target_system, self.target_component, seq, mission_type)
                )

            request_item()

            def is_item(m: Any, seq: int = seq) -> bool:
                return bool(
                    m.get_type() in ("MISSION_ITEM_INT", "MISSION_ITEM")
                    and m.seq == seq
                    and getattr(m, "mission_type", 0) == mission_type
                )

            message = self.wait_for(
                is_item,
                timeout_s=timeout_s,
                what=f"MISSION_ITEM_INT {seq}",
                resend=request_item,
                retry_s=_QUICK_RETRY_S,
            )
            items.append(item_from_message(message))
        self.send(
            self.link.mission_ack_encode(
                self.target_system, self.target_component, M.MAV_MISSION_ACCEPTED, mission_type
            )
        )
        return items

    def clear(self, *, mission_type: int = M.MAV_MISSION_TYPE_MISSION, timeout_s: float = 5.0) -> int:
        def send() -> None:
            self.send(self.link.mission_clear_all_encode(self.target_system, self.target_component, mission_type))

        send()
        return int(
            self.wait_for(
                lambda m: m.get_type() == "MISSION_ACK" and getattr(m, "mission_type", 0) == mission_type,
                timeout_s=timeout_s,
                what="MISSION_ACK",
                resend=send,
            ).type
        )

    # -- parameters --------------------------------------------------------------------------------

    def parameters(self, *, timeout_s: float = 30.0) -> dict[str, float]:
        """Every parameter: the list, then each missing index asked for by PARAM_REQUEST_READ."""
        values: dict[str, float] = {}
        by_index: dict[int, str] = {}
        count: int | None = None
        self.send(self.link.param_request_list_encode(self.target_system, self.target_component))
        deadline = time.monotonic() + timeout_s
        quiet_since = time.monotonic()
        while time.monotonic() < deadline and (count is None or len(by_index) < count):
            fresh = [m for m in self.poll() if m.get_type() == "PARAM_VALUE"]
            for message in fresh:
                name = param_id_text(message.param_id)
                values[name] = self._decode_value(message)
                count = int(message.param_count)
                if 0 <= message.param_index < 65535:
                    by_index[int(message.param_index)] = name
            if fresh:
                quiet_since = time.monotonic()
            elif time.monotonic() - quiet_since > _RETRY_S:
                quiet_since = time.monotonic()
                if count is None:
                    self.send(self.link.param_request_list_encode(self.target_system, self.target_component))
                else:
                    for index in [i for i in range(count) if i not in by_index][:20]:
                        self.send(
                            self.link.param_request_read_encode(self.target_system, self.target_component, b"", index)
                        )
        if count is None or len(by_index) < count:
            got = len(by_index)
            raise GroundStationError(f"parameter list incomplete: {got} of {count if count is not None else '?'}")
        return values

    def get_parameter(self, name: str, *, timeout_s: float = 5.0) -> float:
        def send() -> None:
            self.send(self.link.param_request_read_encode(self.target_system, self.target_component, name.encode(), -1))

        return self._param_reply(name, send, timeout_s)

    def set_parameter(self, name: str, value: float, *, timeout_s: float = 5.0) -> float:
        """-> the value the vehicle reports back (the old one when it refused)."""
        param_type = self.param_types.get(name, M.MAV_PARAM_TYPE_REAL32)
        encoded = self._encode_value(value, param_type)

        def send() -> None:
            self.send(
                self.link.param_set_encode(
                    self.target_system, self.target_component, name.encode(), encoded, param_type
                )
            )

        return self._param_reply(name, send, timeout_s)

    def _param_reply(self, name: str, send: Callable[[], None], timeout_s: float) -> float:
        """Send, and re-send, until the PARAM_VALUE of `name` comes; -> its value. GroundStationError at once
        when the vehicle says it has no such parameter (ours does), else after timeout_s."""
        unknown = unknown_parameter_text(name)
        send()
        reply = self.wait_for(
            lambda m: (
                (m.get_type() == "PARAM_VALUE" and param_id_text(m.param_id) == name)
                or (m.get_type() == "STATUSTEXT" and m.text == unknown)
            ),
            timeout_s=timeout_s,
            what=f"PARAM_VALUE {name}",
            resend=send,
            retry_s=_QUICK_RETRY_S,
        )
        if reply.get_type() == "STATUSTEXT":
            raise GroundStationError(unknown)
        return self._decode_value(reply)

    def _bytewise(self) -> bool:
        # PX4 packs integer parameters' bytes into the float; ArduPilot casts (MAVLink's two encodings).
        return self.autopilot == M.MAV_AUTOPILOT_PX4

    def _decode_value(self, message: Any) -> float:
        value = float(message.param_value)
        if self._bytewise() and message.param_type in _INT_FORMATS:
            raw = struct.pack("<f", value)
            return float(
                struct.unpack(
                    _INT_FORMATS[message.param_type], raw[: struct.calcsize(_INT_FORMATS[message.param_type])]
                )[0]
            )
        return value

    def _encode_value(self, value: float, param_type: int) -> float:
        if self._bytewise() and param_type in _INT_FORMATS:
            raw = struct.pack(_INT_FORMATS[param_type], int(value)).ljust(4, b"\0")
            return float(struct.unpack("<f", raw)[0])
        return value


_INT_FORMATS = {
    M.MAV_PARAM_TYPE_UINT8: "<B",
    M.MAV_PARAM_TYPE_INT8: "<b",
    M.MAV_PARAM_TYPE_UINT16: "<H",
    M.MAV_PARAM_TYPE_INT16: "<h",
    M.MAV_PARAM_TYPE_UINT32: "<I",
    M.MAV_PARAM_TYPE_INT32: "<i",
}
INTEGER_PARAM_TYPES = frozenset(_INT_FORMATS)
"""MAV_PARAM_TYPEs of whole numbers"""


def _nothing() -> None:
    return None


AVAILABLE_MODES_ID = AvailableModesMessage.id


def _enum_entry(enum: str, value: int) -> Any:
    return M.enums.get(enum, {}).get(value)


def command_name(command: int) -> str:
    entry = _enum_entry("MAV_CMD", command)
    return entry.name if entry is not None else f"command {command}"


def mission_type_name(mission_type: int) -> str:
    return {
        M.MAV_MISSION_TYPE_MISSION: "mission",
        M.MAV_MISSION_TYPE_FENCE: "fence",
        M.MAV_MISSION_TYPE_RALLY: "rally",
    }.get(mission_type, f"mission type {mission_type}")


def describe_mission_result(result: int) -> str:
    """MAV_MISSION_RESULT in words: 'MAV_MISSION_DENIED (not accepting any mission commands ...)'."""
    entry = _enum_entry("MAV_MISSION_RESULT", result)
    if entry is None:
        return f"unknown result {result}"
    return f"{entry.name} ({_sentence(entry.description)})"


def describe_command_result(result: int) -> str:
    entry = _enum_entry("MAV_RESULT", result)
    if entry is None:
        return f"unknown result {result}"
    return f"{entry.name} ({_sentence(entry.description)})"


def result_name(result: int) -> str:
    """MAV_RESULT's name: 'MAV_RESULT_DENIED'."""
    entry = _enum_entry("MAV_RESULT", result)
    return entry.name if entry is not None else f"unknown result {result}"


def mission_result_name(result: int) -> str:
    """MAV_MISSION_RESULT's name: 'MAV_MISSION_DENIED'."""
    entry = _enum_entry("MAV_MISSION_RESULT", result)
    return entry.name if entry is not None else f"unknown result {result}"


def _sentence(text: str) -> str:
    text = " ".join(text.split()).rstrip(".")
    return text[:1].lower() + text[1:] if text else text


__all__ += [
    "command_name",
    "mission_type_name",
    "describe_mission_result",
    "describe_command_result",
    "result_name",
    "INTEGER_PARAM_TYPES",
    "mission_result_name",
    "float32",
    "TransportError",
]
