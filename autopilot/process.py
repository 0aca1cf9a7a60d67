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
import os
import select
import socket
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from autopilot import core, telemetry
from autopilot.control.heading import design_heading_gains
from autopilot.core import SensorFrame, StepOutput, VehicleState
from autopilot.gcs_link import GcsLinkWatch
from autopilot.loop_watch import LoopWatch
from autopilot.mission import StoredPlans
from autopilot.outgoing import Outgoing
from autopilot.params import ParameterTable
from autopilot.planner import PLANNER_NAMES, PathPlanner, build_planner
from autopilot.polar import Polar
from autopilot.recording import RECORDING_APPLICATION_ID, VehicleRecording
from autopilot.signing import TRUSTED_BY_DEFAULT, KeyingContext, SigningStore, handle_setup_signing, store_path
from autopilot.sim_io import FrameAssembler, actuator_command
from autopilot.vehicle import InFramePlanning, PlanTaken, Reply, ThreadedPlanning, Vehicle
from sailcommon.aivdm import AivdmReader
from sailcommon.boat import BoatParams
from sailcommon.gcslink import GCS_PORT
from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.signing import (
    advance_timestamp,
    check_frame,
    is_signed,
    start_signing,
    stop_signing,
    timestamp_from_unix,
)
from sailcommon.simlink import (
    AUTOPILOT_COMPONENT_ID,
    SIM_PORT,
    encode_actuators,
)
from sailcommon.vehicle_links import VehicleLink, publish, unpublish

__all__ = ["AutopilotConfig", "Autopilot"]

M = mavlink
log = logging.getLogger("autopilot")
_SIM_LINK_TIMEOUT_S = 2.0
try:
    _VERSION = importlib.metadata.version("sailsitl")
except importlib.metadata.PackageNotFoundError:  # run from a checkout that was never installed
    _VERSION = "0.0.0"
_REAL_TIME_PLAN_BUDGET_S = 0.2  # guesses after this are skipped; the previous plan flies meanwhile
_MAX_GCS_PEERS = 8
_REFUSAL_REPORT_INTERVAL_S = 5.0
_SIGNING_SAVE_INTERVAL_S = 10.0  # how far back a restart may set our timestamp: a replay window of 10 s + 1 min


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class AutopilotConfig:
    sim_address: tuple[str, int] = ("127.0.0.1", SIM_PORT)
    gcs_bind: tuple[str, int] = ("127.0.0.1", 0)
    gcs_targets: tuple[tuple[str, int], ...] = (("127.0.0.1", GCS_PORT),)
    system_id: int = 1
    state_file: Path | None = Path("autopilot-state.json")
    """where missions, fences, parameters (and the signing state beside it) persist; None: nowhere"""
    synchronous_planning: bool = False
    """plan inside the frame (deterministic; for a lockstep simulator, which waits) instead of beside it"""
    rerun: str | None = None
    """a Rerun sink (save:FILE, spawn, connect:URL) for the vehicle's recording, or None"""
    rerun_id: str | None = None
    """the recording id (another process's recording of the same run, the simulator's truth, merges with it)"""
    signing_key: bytes | None = None
    """a fixed MAVLink 2 signing key (--signing-key FILE); None: a ground station's SETUP_SIGNING sets one"""
    trusted_keying_hosts: tuple[str, ...] = TRUSTED_BY_DEFAULT
    """the hosts whose SETUP_SIGNING may key the vehicle (--trust-keying-from; autopilot.signing)"""
    aivdm_bind: tuple[str, int] | None = None
    """where to take NMEA AIVDM sentences (an AIS receiver's UDP output; --aivdm-in), or None"""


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
        stored = StoredPlans.load(config.state_file) if config.state_file is not None else StoredPlans()
        table = params or ParameterTable()
        if stored.parameters:
            table = ParameterTable.from_dict(stored.parameters, source=str(config.state_file))
        self._polar = polar
        self._planners: dict[int, PathPlanner | None] = {}
        self._building: dict[int, concurrent.futures.Future] = {}
        planning = (
            InFramePlanning() if config.synchronous_planning else ThreadedPlanning(budget_s=_REAL_TIME_PLAN_BUDGET_S)
        )
        # The vehicle's tick (autopilot.vehicle), as the in-process backend drives it; this class is its shell.
        self.vehicle = Vehicle(
            params=table,
            gains=design_heading_gains(boat, table.control),
            boat=boat,
            planner_for=self._planner,
            planning=planning,
            link=self.link,
            version=_VERSION,
        )
        warning = self.vehicle.restore(stored)
        if warning is not None:
            log.warning("%s", warning)
        self._stop = False
        self._statustext_id = 0
        self._frames = FrameAssembler()
        self._last_frame_wall: float | None = None
        self._sim_link_lost_reported = False
        self._gcs_peers: dict[tuple[str, int], float] = {}
        self._gcs_watch = GcsLinkWatch()
        self.loop_watch = LoopWatch()
        self._intervals = dict(telemetry.DEFAULT_INTERVALS_S)
        self._next_send = {name: 0.0 for name in self._intervals}
        self._next_sim_hello = 0.0
        self.counters = {"frames": 0, "gcs_messages": 0, "malformed": 0, "plans": 0}

        self.sim_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sim_sock.bind(("127.0.0.1" if config.sim_address[0] in ("127.0.0.1", "localhost") else "", 0))
        self.sim_sock.setblocking(False)
        self.gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.gcs_sock.bind(config.gcs_bind)
        self.gcs_sock.setblocking(False)
        self.gcs_address = self.gcs_sock.getsockname()
        self.aivdm_sock: socket.socket | None = None
        self._aivdm: AivdmReader | None = None
        if config.aivdm_bind is not None:
            self.aivdm_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.aivdm_sock.bind(config.aivdm_bind)
            self.aivdm_sock.setblocking(False)
            self._aivdm = AivdmReader()
        # So a second ground station finds the vehicle when another one holds udpin:127.0.0.1:14550.
        host, port = self.gcs_address[0], self.gcs_address[1]
        self._link_file = publish(VehicleLink(config.system_id, str(host), int(port), os.getpid()))
        self._refused: dict[tuple[str, int], tuple[int, str]] = {}
        self._next_refusal_report = 0.0
        self._next_signing_save = 0.0
        self._signing_path = store_path(config.state_file) if config.state_file is not None else None
        self._start_signing(SigningStore.load(self._signing_path) if self._signing_path else SigningStore())
        if config.rerun:
            from sailcommon.recording import Recorder  # rerun starts a thread or two: only when asked

            properties = {
                "system_id": config.system_id,
                "lockstep": config.synchronous_planning,
                "planner": PLANNER_NAMES.get(int(table.vehicle.nav_planner), "?"),
            }
            self.vehicle.recording = VehicleRecording(
                Recorder(
                    config.rerun,
                    application_id=RECORDING_APPLICATION_ID,
                    recording_id=config.rerun_id,
                    properties=properties,
                )
            )
        if not config.synchronous_planning:  # the configured planner builds on the worker from the start
            self._planner(int(table.vehicle.nav_planner))

    # The vehicle's state, parameters, gains and recording live in the Vehicle; the handlers here read and
    # replace them as they did.
    @property
    def state(self) -> VehicleState:
        return self.vehicle.state

    @state.setter
    def state(self, value: VehicleState) -> None:
        self.vehicle.state = value

    @property
    def params(self) -> ParameterTable:
        return self.vehicle.params

    @params.setter
    def params(self, value: ParameterTable) -> None:
        self.vehicle.params = value

    @property
    def gains(self):
        return self.vehicle.gains

    @gains.setter
    def gains(self, value) -> None:
        self.vehicle.gains = value

    @property
    def recording(self) -> VehicleRecording | None:
        return self.vehicle.recording

    @property
    def last_output(self) -> StepOutput | None:
        return self.vehicle.last_output

    # -- persistence -------------------------------------------------------------------------

    def _save(self, stored: StoredPlans) -> None:
        if self.config.state_file is None:
            return  # --state-file '': nothing persists
        try:
            stored.save(self.config.state_file)
        except OSError as err:  # a full disk: fly what was accepted, and say it will not survive a restart
            self._statustext(
                M.MAV_SEVERITY_CRITICAL, f"Cannot store the plans in {self.config.state_file}: {err.strerror or err}"
            )

    # -- signing ------------------------------------------------------------------------------------

    def _start_signing(self, stored: SigningStore) -> None:
        key = self.config.signing_key or stored.key
        if key is not None:
            start_signing(
                self.link,
                key,
                timestamp=max(stored.timestamp, timestamp_from_unix(time.time())),
                streams=stored.streams if key == stored.key else (),
            )

    def signing_status(self) -> str:
        """How the link is protected, in words for the start-up line."""
        if self.link.signing.secret_key is None:
            return "signing off (anyone on the link may command the vehicle)"
        origin = "--signing-key" if self.config.signing_key is not None else str(self._signing_path or "memory only")
        return f"signing on (key from {origin})"

    def _save_signing(self) -> None:
        signing = self.link.signing
        if self._signing_path is None:
            return
        try:
            streams = tuple(signing.stream_timestamps.items()) if signing.secret_key is not None else ()
            SigningStore(signing.secret_key, signing.timestamp, streams).save(self._signing_path)
        except OSError as err:
            self._statustext(
                M.MAV_SEVERITY_CRITICAL,
                f"Cannot store the signing state in {self._signing_path}: {err.strerror or err}",
            )

    def _setup_signing(self, message, address: tuple[str, int], *, authenticated: bool) -> None:
        keyed = self.link.signing.secret_key is not None
        context = KeyingContext(
            key_fixed=self.config.signing_key is not None,
            timestamp=max(self.link.signing.timestamp, timestamp_from_unix(time.time())),
            sender_host=address[0],
            trusted_hosts=self.config.trusted_keying_hosts,
            armed=self.state.armed,
            keyed=keyed,
            signed_with_key=keyed and authenticated,
        )
        change, answer = handle_setup_signing(message, context=context)
        # The answer goes under the old arrangement, the one the asking ground station still uses.
        self._send_outgoing((answer,))
        if change is None:
            self.counters["keying_refused"] = self.counters.get("keying_refused", 0) + 1
        else:
            if change.key is None:
                stop_signing(self.link)
            else:
                start_signing(self.link, change.key, timestamp=change.timestamp)
            self._save_signing()

    def _refuse(self, address: tuple[str, int], reason: str) -> None:
        """Count a frame refused by signing; say so now and then (never once per frame: a flood stays quiet)."""
        self.counters["refused_frames"] = self.counters.get("refused_frames", 0) + 1
        count, _ = self._refused.get(address, (0, reason))
        if address in self._refused or len(self._refused) < _MAX_GCS_PEERS:
            self._refused[address] = (count + 1, reason)
        now = self.clock()
        if now < self._next_refusal_report:
            return
        self._next_refusal_report = now + _REFUSAL_REPORT_INTERVAL_S
        for (host, port), (frames, why) in self._refused.items():
            self._statustext(M.MAV_SEVERITY_WARNING, f"Refused {frames} frame(s) from {host}:{port}: {why}")
        self._refused.clear()

    def stop(self) -> None:
        self._stop = True

    def close(self) -> None:
        if self.link.signing.secret_key is not None:
            self._save_signing()
        if self.recording is not None:
            self.recording.close()
        self.vehicle.close()
        self.sim_sock.close()
        self.gcs_sock.close()
        if self.aivdm_sock is not None:
            self.aivdm_sock.close()
        unpublish(self._link_file)

    # -- planning -----------------------------------------------------------------------------------

    def _planner(self, kind: int) -> PathPlanner | None:
        """The planner of a kind, built on first use (up to a few seconds of CasADi set-up). In real time it is
        built on the planner's worker, never in the loop: until it is there this returns None, no plan is asked
        for, and the last plan (then the baseline guidance) flies. In lockstep it is built in the frame (the
        simulator waits), so runs stay deterministic."""
        if kind in self._planners:
            return self._planners[kind]
        planning = self.vehicle.planning
        if not isinstance(planning, ThreadedPlanning):
            self._planners[kind] = build_planner(kind, self._polar)
            return self._planners[kind]
        building = self._building.get(kind)
        if building is None:
            self._building[kind] = planning.beside(build_planner, kind, self._polar)
            self._statustext(M.MAV_SEVERITY_INFO, f"Planner: building {PLANNER_NAMES.get(kind, kind)}")
            return None
        if not building.done():
            return None
        del self._building[kind]
        try:
            self._planners[kind] = building.result()
        except Exception as err:  # a planner that cannot be built: the baseline flies, as for a failed plan
            log.warning("planner %s could not be built: %s", kind, err)
            self._planners[kind] = None
        return self._planners[kind]

    def _plans_taken(self, plans: Iterable[PlanTaken], events: Iterable[core.Event]) -> None:
        """Tell the ground stations of each plan taken (the plan, then its path at once, not at the next
        second), then what taking them raised."""
        for taken in plans:
            self.counters["plans"] += 1
            self._send_gcs(telemetry.plan_report(self.link, taken.plan, t_s=taken.t_s, first_of_leg=taken.first_of_leg))
            self._send_gcs_all("TRAJECTORY_REPRESENTATION_WAYPOINTS")
        for event in events:
            self._statustext(event.severity, event.text)

    def run(self) -> None:
        while not self._stop:
            timeout = 0.02
            sockets = [self.sim_sock, self.gcs_sock]
            if self.aivdm_sock is not None:
                sockets.append(self.aivdm_sock)
            readable, _, _ = select.select(sockets, [], [], timeout)
            for ready in readable:
                if ready is self.aivdm_sock:
                    self._drain_aivdm()
                else:
                    self._drain(ready)
            self._periodic()

    def _drain_aivdm(self) -> None:
        """AIVDM datagrams (sailcommon.aivdm): each report, or each sentence that could not be read with its
        reason, goes to the next frame, whose traffic stage takes or counts it."""
        assert self.aivdm_sock is not None and self._aivdm is not None
        for _ in range(64):
            try:
                data, _address = self.aivdm_sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError, OSError):
                return
            self.counters["aivdm_datagrams"] = self.counters.get("aivdm_datagrams", 0) + 1
            before = self._aivdm.rejected.copy()
            for report in self._aivdm.read(data):
                self._frames.add_ais(report)
            for reason, count in (self._aivdm.rejected - before).items():
                for _ in range(min(count, 8)):
                    self._frames.add_ais(f"AIVDM: {reason}")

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
                authenticated = True
                if sock is self.gcs_sock:
                    refusal = check_frame(self.link, message)
                    if refusal is not None:
                        self._refuse(address, refusal)
                        continue
                    keyed = self.link.signing.secret_key is not None
                    authenticated = not keyed or is_signed(bytes(message.get_msgbuf()))
                try:
                    if sock is self.sim_sock:
                        self._sim_message(message)
                    else:
                        self._gcs_message(message, address, authenticated=authenticated)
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
        if not self.config.synchronous_planning:  # in lockstep the simulator waits for us: never late
            self.loop_watch.frame(now, frame.time_s)
            if (behind := self.loop_watch.report(now)) is not None:
                self._statustext(M.MAV_SEVERITY_WARNING, behind)
        gcs_lost = self._gcs_watch.lost(now, timeout_s=self.params.vehicle.fs_gcs_timeout_s)
        tick = self.vehicle.frame(frame, gcs_lost=gcs_lost)
        output = tick.output
        self._answer(time_usec, output)  # first: in lockstep the simulator waits for it
        self._plans_taken(tick.plans, tick.events)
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

    def _gcs_message(self, message, address, *, authenticated: bool = True) -> None:
        """authenticated: signed with our key, or we have none. Only then is the sender answered: a radio's
        unsigned RADIO_STATUS (let through) must not make a stranger a peer, or push a ground station out."""
        if message.get_srcSystem() == self.config.system_id and message.get_srcComponent() == AUTOPILOT_COMPONENT_ID:
            return  # our own echo
        self.counters["gcs_messages"] += 1
        now = self.clock()
        if authenticated:
            if address not in self._gcs_peers and len(self._gcs_peers) >= _MAX_GCS_PEERS:
                self._gcs_peers.pop(min(self._gcs_peers, key=self._gcs_peers.__getitem__))
            self._gcs_peers[address] = now
        if not self.vehicle.addressed(message):
            return
        kind = message.get_type()
        if kind == "HEARTBEAT":
            if message.type == M.MAV_TYPE_GCS:
                if self._gcs_watch.last_s is None:
                    log.info("ground station %d at %s:%d", message.get_srcSystem(), *address)
                self._gcs_watch.heartbeat(now, timeout_s=self.params.vehicle.fs_gcs_timeout_s)
        elif kind == "SETUP_SIGNING":
            self._setup_signing(message, address, authenticated=authenticated)
        else:
            self._apply(self.vehicle.message(message, now_s=now), now)

    def _apply(self, reply: Reply, now: float) -> None:
        """Store what the vehicle asks to, start a telemetry interval it changed, send its answers."""
        if reply.store is not None:
            self._save(reply.store)
        for name, interval_s in reply.intervals_s:
            self._intervals[name] = interval_s
            self._next_send[name] = now
        self._send_outgoing(reply.outgoing)

    def _send_outgoing(self, outgoing: Iterable[Outgoing]) -> None:
        for item in outgoing:
            if item.text:  # the reason first, so it is there when the ground station reads the ack
                self._statustext(item.severity, item.text)
            if item.message is not None:
                self._send_gcs(item.message)

    def _send_gcs(self, message) -> None:
        data = pack(self.link, message)
        targets = set(self.config.gcs_targets) | set(self._gcs_peers)
        for target in targets:
            with contextlib.suppress(OSError):
                self.gcs_sock.sendto(data, target)

    def _send_gcs_all(self, name: str) -> None:
        for built in telemetry.build(name, self.link, self.state, self.last_output, self.params):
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
        self._plans_taken(*self.vehicle.collect())
        now = self.clock()
        if self.link.signing.secret_key is not None:
            advance_timestamp(self.link, timestamp_from_unix(time.time()))
            if now >= self._next_signing_save:
                self._next_signing_save = now + _SIGNING_SAVE_INTERVAL_S
                self._save_signing()
        for name, interval in self._intervals.items():
            if now >= self._next_send[name]:
                self._next_send[name] = now + interval
                self._send_gcs_all(name)
        self._apply(self.vehicle.poll(now), now)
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
