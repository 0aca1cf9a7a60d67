"""The autopilot process: the vehicle core wired to the simulator link and to ground stations.

The thin shell: sockets, wall-clock timers (telemetry rates, protocol
timeouts, link-loss detection), persistence. Control runs on sensor time,
inside `autopilot.core.step`, once per sensor frame; every frame is answered
with one HIL_ACTUATOR_CONTROLS, so the same process works with `sitl` in real
time and in lockstep.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import importlib.metadata
import logging
import math
import select
import socket
import struct
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from autopilot import core, telemetry
from autopilot.control.heading import design_heading_gains
from autopilot.core import Mode, SensorFrame, StepOutput, VehicleState
from autopilot.mission import ItemError, StoredPlans, fence_from_items
from autopilot.mission_protocol import MissionProtocol, Outgoing
from autopilot.params import ParameterTable, Planner
from autopilot.planner.paper import PaperPlanner
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.polar import Polar
from autopilot.recording import RECORDING_APPLICATION_ID, VehicleRecording
from autopilot.sim_io import FrameAssembler, actuator_command
from sailcommon.boat import BoatParams
from sailcommon.gcslink import FORCE_ARM_MAGIC, MissionItem, item_from_message, param_id_text
from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.params import ParamsError
from sailcommon.simlink import (
    AUTOPILOT_COMPONENT_ID,
    encode_actuators,
)

__all__ = ["AutopilotConfig", "Autopilot"]

M = mavlink
log = logging.getLogger("autopilot")
_SIM_LINK_TIMEOUT_S = 2.0
try:
    _VERSION = importlib.metadata.version("sailsitl")
except importlib.metadata.PackageNotFoundError:  # run from a checkout that was never installed
    _VERSION = "0.0.0"
# MAVLink FTP (we answer every request with a NAK): opcodes and ArduPilot's error codes.
_FTP_ACK, _FTP_NAK = 128, 129
_FTP_OPEN_OPCODES = (4, 6, 11)  # OpenFileRO, CreateFile, OpenFileWO
_FTP_FAIL, _FTP_FILE_NOT_FOUND = 1, 10
_REAL_TIME_PLAN_BUDGET_S = 0.2  # guesses after this are skipped; the previous plan flies meanwhile
_MAX_GCS_PEERS = 8


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class AutopilotConfig:
    sim_address: tuple[str, int] = ("127.0.0.1", 4560)
    gcs_bind: tuple[str, int] = ("127.0.0.1", 0)
    gcs_targets: tuple[tuple[str, int], ...] = (("127.0.0.1", 14550),)
    system_id: int = 1
    state_file: Path = Path("autopilot-state.json")
    synchronous_planning: bool = False
    rerun: str | None = None
    """a Rerun sink (save:FILE, spawn, connect:URL) for the vehicle's recording, or None"""
    rerun_id: str | None = None
    """the recording id (another process's recording of the same run, the simulator's truth, merges with it)"""
    """plan inside the frame (deterministic; for a lockstep simulator, which waits) instead of beside it"""


class Autopilot:
    def __init__(
        self,
        config: AutopilotConfig,
        *,
        boat: BoatParams,
        polar: Polar,
        params: ParameterTable | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self.boat = boat
        self.clock = clock
        self.link = new_link(system_id=config.system_id, component_id=AUTOPILOT_COMPONENT_ID)
        # The simulator link is a channel of its own: MAVLink counts sequence numbers per channel, and a
        # ground station reads every gap in its channel as a lost packet.
        self.sim_link = new_link(system_id=config.system_id, component_id=AUTOPILOT_COMPONENT_ID)
        stored = StoredPlans.load(config.state_file)
        table = params or ParameterTable()
        if stored.parameters:
            table = ParameterTable.from_dict(stored.parameters, source=str(config.state_file))
        self.params = table
        self.gains = design_heading_gains(boat, table.control)
        self.state = VehicleState()
        self.mission_items: tuple[MissionItem, ...] = ()
        self.fence_items: tuple[MissionItem, ...] = ()
        self._apply_stored(stored)
        self.protocol = MissionProtocol(self.link, commit=self._commit_plan, stored=self._stored_items)
        self.last_output: StepOutput | None = None
        self._stop = False
        self._statustext_id = 0
        self._frames = FrameAssembler()
        self._last_frame_wall: float | None = None
        self._sim_link_lost_reported = False
        self._gcs_peers: dict[tuple[str, int], float] = {}
        self._gcs_heartbeat_wall: float | None = None
        self._intervals = dict(telemetry.DEFAULT_INTERVALS_S)
        self._next_send = {name: 0.0 for name in self._intervals}
        self._next_sim_hello = 0.0
        self.counters = {"frames": 0, "gcs_messages": 0, "malformed": 0, "plans": 0}
        self._polar = polar
        self._planners: dict[int, object] = {}
        self._planning = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="planner")
        self._plan_in_flight: tuple[concurrent.futures.Future, float, tuple[float, float], bool] | None = None

        self.sim_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim_sock.bind(("127.0.0.1" if config.sim_address[0] in ("127.0.0.1", "localhost") else "", 0))
        self.sim_sock.setblocking(False)
        self.gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs_sock.bind(config.gcs_bind)
        self.gcs_sock.setblocking(False)
        self.gcs_address = self.gcs_sock.getsockname()
        self.recording: VehicleRecording | None = None
        if config.rerun:
            from sailcommon.recording import Recorder  # rerun starts a thread or two: only when asked

            planner = {Planner.BASELINE: "baseline", Planner.PAPER: "paper", Planner.POLAR: "polar"}
            properties = {
                "system_id": config.system_id,
                "lockstep": config.synchronous_planning,
                "planner": planner.get(int(table.vehicle.nav_planner), "?"),
            }
            self.recording = VehicleRecording(
                Recorder(
                    config.rerun,
                    application_id=RECORDING_APPLICATION_ID,
                    recording_id=config.rerun_id,
                    properties=properties,
                )
            )

    # -- plans and persistence ----------------------------------------------------------------

    def _apply_stored(self, stored: StoredPlans) -> None:
        try:
            fence = fence_from_items(stored.fence_items)
        except ItemError as err:
            log.warning("stored fence ignored: %s", err)
            fence, stored = fence_from_items(()), dataclasses.replace(stored, fence_items=())
        self.fence_items, self.mission_items = stored.fence_items, stored.mission
        self.state = core.set_fence(core.set_mission(self.state, stored.mission), fence)

    def _stored_items(self, mission_type: int) -> tuple[MissionItem, ...]:
        return self.fence_items if mission_type == M.MAV_MISSION_TYPE_FENCE else self.mission_items

    def _save(self) -> None:
        try:
            StoredPlans(
                mission=self.mission_items, fence_items=self.fence_items, parameters=self.params.as_dict()
            ).save(self.config.state_file)
        except OSError as err:  # a full disk: fly what was accepted, and say it will not survive a restart
            self._statustext(
                M.MAV_SEVERITY_CRITICAL, f"Cannot store the plans in {self.config.state_file}: {err.strerror or err}"
            )

    def _commit_plan(self, mission_type: int, items: tuple[MissionItem, ...]) -> tuple[int, str]:
        """Validate a complete plan against the other one; store it only when it is good."""
        self.state, result, text = core.commit_plan(self.state, mission_type, items, self.params)
        if result != M.MAV_MISSION_ACCEPTED:
            return result, text
        if mission_type == M.MAV_MISSION_TYPE_FENCE:
            self.fence_items = items
        else:
            self.mission_items = items
        self._save()
        self._statustext(M.MAV_SEVERITY_INFO, text)
        return M.MAV_MISSION_ACCEPTED, "accepted"

    # -- the loop -------------------------------------------------------------------------------

    def stop(self) -> None:
        self._stop = True

    def close(self) -> None:
        if self.recording is not None:
            self.recording.close()
        self._planning.shutdown(wait=False, cancel_futures=True)
        self.sim_sock.close()
        self.gcs_sock.close()

    # -- planning -----------------------------------------------------------------------------------

    def _planner(self):
        kind = int(self.params.vehicle.nav_planner)
        if kind == Planner.BASELINE:
            return None
        if kind not in self._planners:  # built on first use: a second or two of CasADi set-up
            self._planners[kind] = PaperPlanner() if kind == Planner.PAPER else PolarPlanner(self._polar)
        return self._planners[kind]

    def _plan(self, request, t_s: float) -> None:
        """Plan inside the frame (synchronous) or hand the request to the planner thread; the control loop
        never waits for it in real time, and flies the previous plan (or the baseline) meanwhile."""
        planner = self._planner()
        if planner is None:
            return
        previous = core.previous_plan(self.state, request.goal_xy_m)
        if self.config.synchronous_planning:
            plan = planner.plan(request, t_s=t_s, previous=previous)
            self._take_plan(plan, t_s, request.goal_xy_m, first=previous is None)
            return
        if self._plan_in_flight is None:
            future = self._planning.submit(
                planner.plan, request, t_s=t_s, previous=previous, budget_s=_REAL_TIME_PLAN_BUDGET_S
            )
            self._plan_in_flight = (future, t_s, request.goal_xy_m, previous is None)

    def _collect_plan(self) -> None:
        if self._plan_in_flight is None or not self._plan_in_flight[0].done():
            return
        future, t_s, goal, first = self._plan_in_flight
        self._plan_in_flight = None
        try:
            plan = future.result()
        except Exception as err:  # a solver crash must not take the vehicle down
            log.warning("planner failed: %s", err)
            return
        self._take_plan(plan, t_s, goal, first=first)

    def _take_plan(self, plan, t_s: float, goal, *, first: bool) -> None:
        self.counters["plans"] += 1
        self._send_gcs(telemetry.plan_report(self.link, plan, t_s=t_s, first_of_leg=first))
        self.state, events = core.set_plan(self.state, plan, t_s=t_s, target_xy=goal)
        if self.recording is not None:
            self.recording.plan(t_s, plan)
        self._send_gcs_all("TRAJECTORY_REPRESENTATION_WAYPOINTS")  # a new plan at once, not at the next second
        for event in events:
            self._statustext(event.severity, event.text)

    def run(self) -> None:
        while not self._stop:
            timeout = 0.02
            readable, _, _ = select.select([self.sim_sock, self.gcs_sock], [], [], timeout)
            for ready in readable:
                self._drain(ready)
            self._periodic()

    def _drain(self, sock: socket.socket) -> None:
        for _ in range(64):
            try:
                data, address = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return  # ICMP port unreachable from a peer that went away
            parser = new_link(system_id=self.config.system_id, component_id=AUTOPILOT_COMPONENT_ID)
            try:
                messages = parser.parse_buffer(data) or []
            except Exception:
                messages = []
            if not messages or any(m.get_type() == "BAD_DATA" for m in messages):
                self.counters["malformed"] += 1
            if sock is self.sim_sock and address != self.config.sim_address:
                self.counters["foreign"] = self.counters.get("foreign", 0) + 1
                continue  # sensor frames come from the simulator we were told, no one else
            for message in messages:
                if message.get_type() == "BAD_DATA":
                    continue
                try:
                    if sock is self.sim_sock:
                        self._sim_message(message)
                    else:
                        self._gcs_message(message, address)
                except Exception as err:  # the last line of defence: one datagram never ends the vehicle
                    self.counters["handler_errors"] = self.counters.get("handler_errors", 0) + 1
                    log.exception("%s from %s:%d not handled", message.get_type(), *address)
                    self._statustext(
                        M.MAV_SEVERITY_ERROR, f"{message.get_type()} not handled: {type(err).__name__}: {err}"
                    )

    # -- simulator link --------------------------------------------------------------------

    def _sim_message(self, message) -> None:
        frame = self._frames.add(message)
        if frame is not None:
            self._complete_frame(frame)

    def _complete_frame(self, frame: SensorFrame) -> None:
        time_usec = frame.attitude.time_usec
        now = self.clock()
        if self.state.last_frame_s is not None and frame.time_s <= self.state.last_frame_s:
            # A re-sent frame (lockstep after a lost answer, or a simulator holding for the arm): answer
            # again with the same command; the link is alive.
            self._last_frame_wall = now
            self._answer(time_usec, self.last_output)
            return
        if self._sim_link_lost_reported:
            self._sim_link_lost_reported = False
            self._statustext(M.MAV_SEVERITY_INFO, "Sensor link back")
        self._last_frame_wall = now
        self.counters["frames"] += 1
        gcs_lost = (
            self._gcs_heartbeat_wall is not None
            and now - self._gcs_heartbeat_wall > self.params.vehicle.fs_gcs_timeout_s
        )
        self.state, output = core.step(
            self.state, frame, params=self.params, gains=self.gains, boat=self.boat, gcs_lost=gcs_lost
        )
        self.last_output = output
        if self.recording is not None:
            self.recording.frame(self.state, output, self.params)
        if output.plan_request is not None:
            self._plan(output.plan_request, frame.time_s)
        self._answer(time_usec, output)
        for event in output.events:
            self._statustext(event.severity, event.text)
        for seq in output.reached_seq:
            # The position and progress go with the event, so a ground station knows where and when.
            self._send_gcs_all("GLOBAL_POSITION_INT")
            self._send_gcs(self.link.mission_item_reached_encode(seq))
            self._send_gcs_all("MISSION_CURRENT")

    def _answer(self, time_usec: int, output: StepOutput | None) -> None:
        command = actuator_command(
            output,
            time_usec=time_usec,
            boat=self.boat,
            idle_sail_rad=self.params.control.sail_max_rad,
            lockstep=self.config.synchronous_planning,
            armed=self.state.armed,
        )
        self._send_sim(encode_actuators(self.link, command))

    def _send_sim(self, message) -> None:
        with contextlib.suppress(OSError):  # the simulator is not there (yet): the hello repeats
            self.sim_sock.sendto(pack(self.sim_link, message), self.config.sim_address)

    # -- ground-station link ------------------------------------------------------------------

    def _gcs_message(self, message, address) -> None:
        if message.get_srcSystem() == self.config.system_id and message.get_srcComponent() == AUTOPILOT_COMPONENT_ID:
            return  # our own echo
        self.counters["gcs_messages"] += 1
        now = self.clock()
        if address not in self._gcs_peers and len(self._gcs_peers) >= _MAX_GCS_PEERS:
            self._gcs_peers.pop(min(self._gcs_peers, key=self._gcs_peers.__getitem__))
        self._gcs_peers[address] = now
        kind = message.get_type()
        target = getattr(message, "target_system", None)
        if target not in (None, 0, self.config.system_id):
            return
        if kind == "HEARTBEAT":
            if message.type == M.MAV_TYPE_GCS:
                if self._gcs_heartbeat_wall is None:
                    log.info("ground station %d at %s:%d", message.get_srcSystem(), *address)
                self._gcs_heartbeat_wall = now
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._command(message)
        elif kind == "SET_MODE":
            self._set_mode(int(message.custom_mode), message.base_mode, None, message)
        elif kind == "MISSION_SET_CURRENT":
            self._set_current(int(message.seq))
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM") and int(message.current) == 2:
            self._guided_item(message)
        elif kind.startswith("MISSION_"):
            self._send_outgoing(self.protocol.handle(message, now))
        elif kind == "PARAM_REQUEST_LIST":
            names = ParameterTable.names()
            for index, name in enumerate(names):
                self._send_gcs(self._param_value(name, index, len(names)))
        elif kind == "PARAM_REQUEST_READ":
            names = ParameterTable.names()
            name = param_id_text(message.param_id)
            index = int(message.param_index)
            if 0 <= index < len(names):
                name = names[index]
            if name in names:
                self._send_gcs(self._param_value(name, names.index(name), len(names)))
            else:
                self._statustext(M.MAV_SEVERITY_WARNING, f"Unknown parameter {name!r}")
        elif kind == "PARAM_SET":
            self._param_set(param_id_text(message.param_id), float(message.param_value))
        elif kind == "FILE_TRANSFER_PROTOCOL":
            self._ftp_nak(message)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self._guided(message.lat_int * 1e-7, message.lon_int * 1e-7, None)

    def _param_value(self, name: str, index: int, count: int):
        return self.link.param_value_encode(name.encode(), self.params.get(name), M.MAV_PARAM_TYPE_REAL32, count, index)

    def _param_set(self, name: str, value: float) -> None:
        names = ParameterTable.names()
        if name not in names:
            self._statustext(M.MAV_SEVERITY_WARNING, f"Unknown parameter {name!r}")
            return
        try:
            table = self.params.with_value(name, value)
            gains = design_heading_gains(self.boat, table.control)
        except ParamsError as err:
            self._statustext(M.MAV_SEVERITY_WARNING, f"Parameter refused: {err}")
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as err:  # the heading controller's design
            self._statustext(
                M.MAV_SEVERITY_WARNING, f"Parameter refused: {name} = {value:g} gives no controller: {err}"
            )
        else:
            self.params, self.gains = table, gains
            self._save()
        self._send_gcs(self._param_value(name, names.index(name), len(names)))

    def _ack(self, message, result: int, text: str | None = None) -> None:
        if text:  # the reason first, so it is there when the ground station reads the ack
            self._statustext(M.MAV_SEVERITY_INFO if result == M.MAV_RESULT_ACCEPTED else M.MAV_SEVERITY_WARNING, text)
        self._send_gcs(
            self.link.command_ack_encode(
                message.command, result, 0, 0, message.get_srcSystem(), message.get_srcComponent()
            )
        )

    def _command(self, message) -> None:
        command = int(message.command)
        p = [message.param1, message.param2, message.param3, message.param4]
        if command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] not in (0.0, 1.0):
                self._ack(message, M.MAV_RESULT_DENIED, f"Arm: param1 must be 0 or 1, got {p[0]!r}")
                return
            self.state, result, text = core.request_arm(
                self.state, arm=p[0] == 1.0, force=p[1] == FORCE_ARM_MAGIC, params=self.params
            )
            self._ack(message, result, text)
        elif command == M.MAV_CMD_DO_SET_MODE:
            self._set_mode(
                int(p[1]) if math.isfinite(p[1]) else -1, int(p[0]) if math.isfinite(p[0]) else 0, message, message
            )
        elif command == M.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            self._set_mode(Mode.RTL, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, message, message)
        elif command == M.MAV_CMD_DO_SET_MISSION_CURRENT:
            ok = self._set_current(int(p[0]) if math.isfinite(p[0]) else -1)
            self._ack(message, M.MAV_RESULT_ACCEPTED if ok else M.MAV_RESULT_DENIED)
        elif command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            self._set_interval(message, p[0], p[1])
        elif (command == M.MAV_CMD_REQUEST_MESSAGE and p[0] == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) or (
            command == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES and p[0] == 1
        ):
            self._ack(message, M.MAV_RESULT_ACCEPTED)
            self._send_gcs(telemetry.autopilot_version(self.link, version=_VERSION))
        elif command == M.MAV_CMD_REQUEST_MESSAGE:
            names = [n for n, i in telemetry.MESSAGE_IDS.items() if i == int(p[0])] if math.isfinite(p[0]) else []
            if names:
                self._send_requested(message, names[0])
            else:
                self._ack(message, M.MAV_RESULT_UNSUPPORTED)
        elif command == M.MAV_CMD_GET_HOME_POSITION:  # deprecated, but MAVProxy and older GCSs send it
            self._send_requested(message, "HOME_POSITION")
        elif command == M.MAV_CMD_DO_REPOSITION and message.get_type() == "COMMAND_INT":
            self._guided(message.x * 1e-7, message.y * 1e-7, message)
        else:
            self._ack(message, M.MAV_RESULT_UNSUPPORTED)

    def _send_requested(self, message, name: str) -> None:
        """ACCEPTED and the message; FAILED when there is nothing to say yet (no position, no home)."""
        built = telemetry.build(name, self.link, self.state, self.last_output)
        self._ack(
            message,
            M.MAV_RESULT_ACCEPTED if built else M.MAV_RESULT_FAILED,
            None if built else f"{name}: not available yet (no GPS fix)",
        )
        for reply in built:
            self._send_gcs(reply)

    def _ftp_nak(self, message) -> None:
        """MAVLink FTP is not offered: NAK every request (FileNotFound for an open, as ArduPilot answers a
        missing file), so MAVProxy and QGroundControl fall back to the parameter protocol at once instead
        of waiting for their FTP timeouts."""
        payload = bytes(message.payload)
        if len(payload) < 12:
            return
        seq, session, opcode = struct.unpack_from("<HBB", payload, 0)
        if opcode in (_FTP_NAK, _FTP_ACK):
            return
        error = _FTP_FILE_NOT_FOUND if opcode in _FTP_OPEN_OPCODES else _FTP_FAIL
        header = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, _FTP_NAK, 1, opcode, 0, 0, 0)
        reply = header + bytes([error])
        self._send_gcs(
            self.link.file_transfer_protocol_encode(
                0, message.get_srcSystem(), message.get_srcComponent(), list(reply + bytes(251 - len(reply)))
            )
        )

    def _set_mode(self, custom_mode: int, base_mode: int, ack_to, message) -> None:
        if not base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            if ack_to is not None:
                self._ack(ack_to, M.MAV_RESULT_DENIED, "Set mode: only custom modes (base mode flag 1)")
            return
        self.state, result, text = core.request_mode(self.state, custom_mode, self.params)
        if ack_to is not None:
            self._ack(ack_to, result, text)
        else:
            self._statustext(M.MAV_SEVERITY_INFO if result == M.MAV_RESULT_ACCEPTED else M.MAV_SEVERITY_WARNING, text)
        self._send_gcs(telemetry.heartbeat(self.link, self.state))

    def _set_current(self, seq: int) -> bool:
        self.state, ok = core.set_current(self.state, seq)
        if ok:
            self._send_gcs_all("MISSION_CURRENT")
        else:
            self._statustext(M.MAV_SEVERITY_WARNING, f"No mission item {seq}")
        return ok

    def _guided_item(self, message) -> None:
        item = item_from_message(message)
        self.state, result, text = core.set_guided_target(self.state, item.lat_deg, item.lon_deg)
        mission_result = M.MAV_MISSION_ACCEPTED if result == M.MAV_RESULT_ACCEPTED else M.MAV_MISSION_DENIED
        self._send_gcs(
            self.link.mission_ack_encode(
                message.get_srcSystem(), message.get_srcComponent(), mission_result, M.MAV_MISSION_TYPE_MISSION
            )
        )
        self._statustext(M.MAV_SEVERITY_INFO, text)

    def _guided(self, lat: float, lon: float, ack_to) -> None:
        self.state, result, text = core.set_guided_target(self.state, lat, lon)
        if ack_to is not None:
            self._ack(ack_to, result, text)
        else:
            self._statustext(M.MAV_SEVERITY_INFO, text)

    def _set_interval(self, message, message_id: float, interval_us: float) -> None:
        names = [n for n, i in telemetry.MESSAGE_IDS.items() if math.isfinite(message_id) and i == int(message_id)]
        if not names or not math.isfinite(interval_us):
            self._ack(message, M.MAV_RESULT_UNSUPPORTED if not names else M.MAV_RESULT_DENIED)
            return
        name = names[0]
        if interval_us == 0:
            self._intervals[name] = telemetry.DEFAULT_INTERVALS_S[name]
        elif interval_us < 0:
            self._intervals[name] = math.inf
        else:
            self._intervals[name] = max(interval_us * 1e-6, 0.01)
        self._next_send[name] = self.clock()
        self._ack(message, M.MAV_RESULT_ACCEPTED)

    def _send_outgoing(self, outgoing: list[Outgoing]) -> None:
        for item in outgoing:
            if item.text:  # the reason first, so it is there when the ground station reads the ack
                self._statustext(M.MAV_SEVERITY_WARNING, item.text)
            self._send_gcs(item.message)

    def _send_gcs(self, message) -> None:
        data = pack(self.link, message)
        targets = set(self.config.gcs_targets) | set(self._gcs_peers)
        for target in targets:
            with contextlib.suppress(OSError):
                self.gcs_sock.sendto(data, target)

    def _send_gcs_all(self, name: str) -> None:
        for built in telemetry.build(name, self.link, self.state, self.last_output):
            self._send_gcs(built)

    def _statustext(self, severity: int, text: str) -> None:
        log.info("%s", text)
        if self.recording is not None:
            self.recording.text(self.state.last_frame_s, text, warning=severity <= M.MAV_SEVERITY_WARNING)
        data = text.encode("utf-8", errors="replace")
        if len(data) <= 50:
            self._send_gcs(self.link.statustext_encode(severity, data))
            return
        # Longer texts go in 50-byte chunks under one id (MAVLink 2), which ground stations join again.
        self._statustext_id = self._statustext_id % 65535 + 1
        starts = list(range(0, len(data), 50)) + ([len(data)] if len(data) % 50 == 0 else [])  # an empty chunk ends it
        for chunk, start in enumerate(starts):
            self._send_gcs(self.link.statustext_encode(severity, data[start : start + 50], self._statustext_id, chunk))

    # -- timers ---------------------------------------------------------------------------------

    def _periodic(self) -> None:
        self._collect_plan()
        now = self.clock()
        for name, interval in self._intervals.items():
            if now >= self._next_send[name]:
                self._next_send[name] = now + interval
                self._send_gcs_all(name)
        self._send_outgoing(self.protocol.poll(now))
        silent = self._last_frame_wall is None or now - self._last_frame_wall > _SIM_LINK_TIMEOUT_S
        if silent and now >= self._next_sim_hello:
            # Speak first (and again while nothing comes back): the simulator answers whoever talks.
            self._next_sim_hello = now + 1.0
            self._send_sim(telemetry.heartbeat(self.link, self.state))
        if self._last_frame_wall is not None and silent and not self._sim_link_lost_reported:
            self._sim_link_lost_reported = True
            self._statustext(M.MAV_SEVERITY_CRITICAL, f"Sensor link lost: no frame for {_SIM_LINK_TIMEOUT_S:g} s")
        for address, heard in list(self._gcs_peers.items()):
            if now - heard > 30.0:
                del self._gcs_peers[address]
