"""Commands from a ground station, vehicle side, as a pure handler.

COMMAND_LONG / COMMAND_INT (arm and disarm, modes, RTL, the current mission
item, a speed cap, message intervals and requests, reposition), SET_MODE,
MISSION_SET_CURRENT, a guided "fly to here" MISSION_ITEM(_INT) (current = 2),
SET_POSITION_TARGET_GLOBAL_INT and MAVLink FTP (refused, so ground stations
fall back to the parameter protocol at once). Each takes the message and the
vehicle state and returns the new state and what to answer: every command gets
its COMMAND_ACK, and every refusal a STATUSTEXT that says why. No field value
raises: NaN, inf and out-of-range values are refused in words.
"""

from __future__ import annotations

import dataclasses
import math
import struct

from autopilot import core, telemetry
from autopilot.core import Mode, StepOutput, VehicleState
from autopilot.outgoing import Outgoing, text
from autopilot.params import ParameterTable
from sailcommon.gcslink import FORCE_ARM_MAGIC, item_from_message
from sailcommon.mavlink_setup import AvailableModesMessage, ProtocolVersionMessage, mavlink

__all__ = ["CommandContext", "CommandOutcome", "is_command", "handle_command"]

M = mavlink
# MAVLink FTP (we answer every request with a NAK): opcodes and ArduPilot's error codes.
_FTP_ACK, _FTP_NAK = 128, 129
_FTP_OPEN_OPCODES = (4, 6, 11)  # OpenFileRO, CreateFile, OpenFileWO
_FTP_FAIL, _FTP_FILE_NOT_FOUND = 1, 10
_MIN_INTERVAL_S = 0.01
_COMMAND_MESSAGES = frozenset(
    {
        "COMMAND_LONG",
        "COMMAND_INT",
        "SET_MODE",
        "MISSION_SET_CURRENT",
        "SET_POSITION_TARGET_GLOBAL_INT",
        "REQUEST_DATA_STREAM",
    }
)
_MAX_STREAM_HZ = 50  # ArduPilot's cap on a REQUEST_DATA_STREAM rate


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class CommandContext:
    link: mavlink.MAVLink
    """the encoder for the answers"""
    params: ParameterTable
    last_output: StepOutput | None
    """the last control step (what telemetry reports)"""
    version: str
    """the software version AUTOPILOT_VERSION reports"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class CommandOutcome:
    state: VehicleState
    replies: tuple[Outgoing, ...] = ()
    intervals_s: tuple[tuple[str, float], ...] = ()
    """(telemetry message, its new interval in s; inf: off) for each one to start at once"""


def is_command(message: mavlink.MAVLink_message) -> bool:
    kind = message.get_type()
    if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        return int(message.current) == 2  # guided; other items belong to the mission protocol
    return kind in _COMMAND_MESSAGES or kind == "FILE_TRANSFER_PROTOCOL"


def handle_command(message: mavlink.MAVLink_message, state: VehicleState, *, context: CommandContext) -> CommandOutcome:
    kind = message.get_type()
    if kind in ("COMMAND_LONG", "COMMAND_INT"):
        return _command(message, state, context)
    if kind == "SET_MODE":
        return _set_mode(int(message.custom_mode), int(message.base_mode), state, context, ack_to=None)
    if kind == "MISSION_SET_CURRENT":
        return _set_current(int(message.seq), state, context, ack_to=None)
    if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
        return _guided_item(message, state, context)
    if kind == "SET_POSITION_TARGET_GLOBAL_INT":
        new_state, result, words = core.set_guided_target(state, message.lat_int * 1e-7, message.lon_int * 1e-7)
        return CommandOutcome(state=new_state, replies=(text(words, severity=_severity(result)),))
    if kind == "FILE_TRANSFER_PROTOCOL":
        return CommandOutcome(state=state, replies=_ftp_nak(message, context.link))
    if kind == "REQUEST_DATA_STREAM":
        return CommandOutcome(state=state, intervals_s=_stream_intervals(message))
    return CommandOutcome(state=state)


def _stream_intervals(message) -> tuple[tuple[str, float], ...]:
    """REQUEST_DATA_STREAM (MAVProxy's and QGroundControl's way to set an ArduPilot vehicle's rates): every
    message of the stream at the rate asked, capped at 50 Hz as ArduPilot caps it; a stop or 0 Hz: off. An
    unknown stream changes nothing (there is no answer to this message)."""
    names = telemetry.STREAMS.get(int(message.req_stream_id), ())
    if int(message.req_stream_id) == M.MAV_DATA_STREAM_ALL:
        names = tuple(name for members in telemetry.STREAMS.values() for name in members)
    rate_hz = min(int(message.req_message_rate), _MAX_STREAM_HZ) if int(message.start_stop) else 0
    return tuple((name, 1.0 / rate_hz if rate_hz > 0 else math.inf) for name in names)


def _severity(result: int) -> int:
    return M.MAV_SEVERITY_INFO if result == M.MAV_RESULT_ACCEPTED else M.MAV_SEVERITY_WARNING


def _ack(message, result: int, context: CommandContext, words: str | None = None) -> Outgoing:
    peer = (message.get_srcSystem(), message.get_srcComponent())
    ack = context.link.command_ack_encode(message.command, result, 0, 0, *peer)
    return Outgoing(ack, peer, words or None, _severity(result))


def _finite_int(value: float, default: int) -> int:
    return int(value) if math.isfinite(value) and abs(value) < 2**31 else default


def _command(message, state: VehicleState, context: CommandContext) -> CommandOutcome:
    command = int(message.command)
    p = [float(message.param1), float(message.param2), float(message.param3), float(message.param4)]
    if command == M.MAV_CMD_COMPONENT_ARM_DISARM:
        if p[0] not in (0.0, 1.0):
            return CommandOutcome(
                state=state,
                replies=(_ack(message, M.MAV_RESULT_DENIED, context, f"Arm: param1 must be 0 or 1, got {p[0]!r}"),),
            )
        new_state, result, words = core.request_arm(
            state, arm=p[0] == 1.0, force=p[1] == FORCE_ARM_MAGIC, params=context.params
        )
        return CommandOutcome(state=new_state, replies=(_ack(message, result, context, words),))
    if command == M.MAV_CMD_DO_SET_MODE:
        return _set_mode(_finite_int(p[1], -1), _finite_int(p[0], 0), state, context, ack_to=message)
    if command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        return _set_mode(Mode.RTL, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, state, context, ack_to=message)
    if command == M.MAV_CMD_DO_SET_MISSION_CURRENT:
        return _set_current(_finite_int(p[0], -1), state, context, ack_to=message)
    if command == M.MAV_CMD_MISSION_START:
        return _mission_start(message, p, state, context)
    if command == M.MAV_CMD_DO_CHANGE_SPEED:
        new_state, result, words = core.set_speed_cap(state, p[0], p[1])
        return CommandOutcome(state=new_state, replies=(_ack(message, result, context, words),))
    if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
        return _set_interval(message, p[0], p[1], state, context)
    once = _ONE_SHOT_REQUESTS.get(command)
    if command == M.MAV_CMD_REQUEST_MESSAGE and math.isfinite(p[0]) and int(p[0]) in _ONE_SHOT_MESSAGES:
        once = int(p[0])
    if once is not None and (command == M.MAV_CMD_REQUEST_MESSAGE or p[0] == 1):
        sent = _one_shot(once, p[1], state, context)
        if not sent:
            words = f"Request message {once}: param2 {p[1]!r} is not a mode index (1 to {len(telemetry.MODES_OFFERED)})"
            return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_DENIED, context, words),))
        ack = _ack(message, M.MAV_RESULT_ACCEPTED, context)
        return CommandOutcome(state=state, replies=(ack, *(Outgoing(m) for m in sent)))
    if command == M.MAV_CMD_REQUEST_MESSAGE:
        name = _telemetry_name(p[0])
        if name is None:
            return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_UNSUPPORTED, context),))
        return _send_requested(message, name, state, context)
    if command == M.MAV_CMD_GET_HOME_POSITION:  # deprecated, but MAVProxy and older GCSs send it
        return _send_requested(message, "HOME_POSITION", state, context)
    if command == M.MAV_CMD_DO_REPOSITION and message.get_type() == "COMMAND_INT":
        new_state, result, words = core.set_guided_target(state, message.x * 1e-7, message.y * 1e-7)
        return CommandOutcome(state=new_state, replies=(_ack(message, result, context, words),))
    return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_UNSUPPORTED, context),))


# Messages sent only when asked for, by MAV_CMD_REQUEST_MESSAGE or by their own older request commands
# (param1 = 1 asks for them).
_ONE_SHOT_MESSAGES = frozenset(
    {
        M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
        M.MAVLINK_MSG_ID_FLIGHT_INFORMATION,
        ProtocolVersionMessage.id,
        AvailableModesMessage.id,
    }
)
_ONE_SHOT_REQUESTS = {
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION: ProtocolVersionMessage.id,
    M.MAV_CMD_REQUEST_FLIGHT_INFORMATION: M.MAVLINK_MSG_ID_FLIGHT_INFORMATION,
}


def _one_shot(message_id: int, param2: float, state: VehicleState, context: CommandContext) -> list:
    """The messages a one-shot request asks for (empty: AVAILABLE_MODES asked for a mode there is not)."""
    link = context.link
    if message_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
        return [telemetry.autopilot_version(link, version=context.version)]
    if message_id == M.MAVLINK_MSG_ID_FLIGHT_INFORMATION:
        return [telemetry.flight_information(link, state)]
    if message_id == ProtocolVersionMessage.id:
        return [telemetry.protocol_version()]
    # AVAILABLE_MODES: param2 0 (or unset) every mode, else the one at that index (from 1)
    count = len(telemetry.MODES_OFFERED)
    if param2 == 0 or math.isnan(param2):
        return [telemetry.available_mode(index) for index in range(1, count + 1)]
    if math.isfinite(param2) and param2 == int(param2) and 1 <= param2 <= count:
        return [telemetry.available_mode(int(param2))]
    return []


def _mission_start(message, p: list[float], state: VehicleState, context: CommandContext) -> CommandOutcome:
    """MAV_CMD_MISSION_START (QGroundControl's "start mission"): AUTO, from param1's item when it names one
    (0: where the mission stands). param2 (the last item) is not honoured: the mission runs to its end."""
    first = _finite_int(p[0], -1)
    if first != 0 and not 1 <= first < len(state.mission):
        words = f"Mission start: no mission item {p[0]!r} (0: from the current item)"
        return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_DENIED, context, words),))
    new_state, result, words = core.request_mode(state, Mode.AUTO, context.params)
    if result == M.MAV_RESULT_ACCEPTED and first >= 1:
        new_state, _ = core.set_current(new_state, first)
        words = f"{words} from item {first}"
    replies = (_ack(message, result, context, words), Outgoing(telemetry.heartbeat(context.link, new_state)))
    return CommandOutcome(state=new_state, replies=replies)


def _telemetry_name(message_id: float) -> str | None:
    names = [n for n, i in telemetry.MESSAGE_IDS.items() if math.isfinite(message_id) and i == int(message_id)]
    return names[0] if names else None


def _send_requested(message, name: str, state: VehicleState, context: CommandContext) -> CommandOutcome:
    """ACCEPTED and the message; FAILED when there is nothing to say yet (no position, no home)."""
    built = telemetry.build(name, context.link, state, context.last_output, context.params)
    if not built:
        words = f"{name}: not available yet (no GPS fix)"
        return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_FAILED, context, words),))
    ack = _ack(message, M.MAV_RESULT_ACCEPTED, context)
    return CommandOutcome(state=state, replies=(ack, *(Outgoing(reply) for reply in built)))


def _set_mode(custom_mode: int, base_mode: int, state: VehicleState, context: CommandContext, *, ack_to):
    if not base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        words = "Set mode: only custom modes (base mode flag 1)"
        if ack_to is None:
            return CommandOutcome(state=state, replies=(text(words),))
        return CommandOutcome(state=state, replies=(_ack(ack_to, M.MAV_RESULT_DENIED, context, words),))
    new_state, result, words = core.request_mode(state, custom_mode, context.params)
    answer = text(words, severity=_severity(result)) if ack_to is None else _ack(ack_to, result, context, words)
    # The heartbeat at once, so a ground station shows the mode without waiting a second.
    return CommandOutcome(state=new_state, replies=(answer, Outgoing(telemetry.heartbeat(context.link, new_state))))


def _set_current(seq: int, state: VehicleState, context: CommandContext, *, ack_to) -> CommandOutcome:
    new_state, ok = core.set_current(state, seq)
    replies: list[Outgoing] = []
    if ack_to is not None:
        replies.append(_ack(ack_to, M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED, context))
    if ok:
        replies += [
            Outgoing(m)
            for m in telemetry.build("MISSION_CURRENT", context.link, new_state, context.last_output, context.params)
        ]
    else:
        replies.insert(0, text(f"No mission item {seq}"))
    return CommandOutcome(state=new_state, replies=tuple(replies))


def _guided_item(message, state: VehicleState, context: CommandContext) -> CommandOutcome:
    item = item_from_message(message)
    new_state, result, words = core.set_guided_target(state, item.lat_deg, item.lon_deg)
    mission_result = M.MAV_MISSION_ACCEPTED if result == M.MAV_RESULT_ACCEPTED else M.MAV_MISSION_DENIED
    peer = (message.get_srcSystem(), message.get_srcComponent())
    ack = context.link.mission_ack_encode(*peer, mission_result, M.MAV_MISSION_TYPE_MISSION)
    return CommandOutcome(state=new_state, replies=(Outgoing(ack, peer, words, _severity(result)),))


def _set_interval(message, message_id: float, interval_us: float, state, context) -> CommandOutcome:
    name = _telemetry_name(message_id)
    if name is None:
        words = f"Message interval: message {message_id!r} is not sent by this vehicle"
        return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_UNSUPPORTED, context, words),))
    if not math.isfinite(interval_us):
        words = f"Message interval: {interval_us!r} us is not an interval"
        return CommandOutcome(state=state, replies=(_ack(message, M.MAV_RESULT_DENIED, context, words),))
    if interval_us == 0:
        interval_s = telemetry.DEFAULT_INTERVALS_S[name]
    elif interval_us < 0:
        interval_s = math.inf
    else:
        interval_s = max(interval_us * 1e-6, _MIN_INTERVAL_S)
    return CommandOutcome(
        state=state, replies=(_ack(message, M.MAV_RESULT_ACCEPTED, context),), intervals_s=((name, interval_s),)
    )


def _ftp_nak(message, link: mavlink.MAVLink) -> tuple[Outgoing, ...]:
    """MAVLink FTP is not offered: NAK every request (FileNotFound for an open, as ArduPilot answers a
    missing file), so MAVProxy and QGroundControl fall back to the parameter protocol at once instead
    of waiting for their FTP timeouts."""
    payload = bytes(message.payload)
    if len(payload) < 12:
        return ()
    seq, session, opcode = struct.unpack_from("<HBB", payload, 0)
    if opcode in (_FTP_NAK, _FTP_ACK):
        return ()
    error = _FTP_FILE_NOT_FOUND if opcode in _FTP_OPEN_OPCODES else _FTP_FAIL
    header = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, _FTP_NAK, 1, opcode, 0, 0, 0)
    reply = header + bytes([error])
    peer = (message.get_srcSystem(), message.get_srcComponent())
    return (Outgoing(link.file_transfer_protocol_encode(0, *peer, list(reply + bytes(251 - len(reply)))), peer),)
