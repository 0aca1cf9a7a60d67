"""The processes backend: `sitl` and `autopilot` as child processes on free loopback
ports, in lockstep, and this runner as their ground station over MAVLink.

The world is held at its start and its clock stopped at HOLD_S (sitl --hold-at)
until the vehicle is armed: the runner sets the parameters, uploads the fence and
the mission, sets AUTO and arms at that one simulated instant, so nothing depends
on how long that took on the wall clock. Then it follows the truth stream (for
progress) and the vehicle's reports (waypoints reached with their sensor time,
re-plans) until the last waypoint is reached, the time runs out (sitl stops
itself at the limit) or a child dies. The children are always stopped.
The metrics come from sitl's truth log, every frame, after the run."""

from __future__ import annotations

import contextlib
import math
import shutil
import socket
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import tomli_w

from groundstation.client import (
    GroundStation,
    GroundStationError,
    describe_command_result,
    describe_mission_result,
)
from runner.children import Child, ChildFailed, start_child
from runner.record import RunRecord, planned_path, read_traffic_truth, read_truth_log
from runner.scenario import Scenario
from runner.setup import HOLD_S, sitl_arguments, vehicle_parameters
from sailcommon.frames import LocalFrame
from sailcommon.gcslink import GCS_SYSTEM_ID, decode_plan_report
from sailcommon.mavlink_setup import float32, mavlink, new_link
from sailcommon.simlink import TRUTH_FIELDS, decode_truth

__all__ = ["run_processes", "RunFailed"]

M = mavlink
Progress = Callable[[float, float, float], None]
STALL_S = 60.0
"""wall seconds without a new frame before the run is declared stuck"""
_X, _Y = TRUTH_FIELDS.index("pos_x"), TRUTH_FIELDS.index("pos_y")


class RunFailed(RuntimeError):
    """The run could not go on: a refusal by the vehicle, a stuck or dead child. The message says which."""


def run_processes(
    scenario: Scenario,
    *,
    progress: Progress | None = None,
    rerun_sink: str | None = None,
    rerun_id: str | None = None,
    sim_port: int = 0,
    aivdm: bool = False,
) -> RunRecord:
    """rerun_sink: the vehicle records the run (autopilot --rerun), under rerun_id. aivdm: the simulator also
    sends its vessels' reports as AIVDM sentences (sitl --aivdm-out), and the vehicle takes them (autopilot
    --aivdm-in) beside AIS_VESSEL (the datagrams come beside the lockstep frames: a run is no longer the same
    to the bit every time)."""
    work = Path(tempfile.mkdtemp(prefix="sailsitl-run-"))
    try:
        return _run(
            scenario, work, progress=progress, rerun_sink=rerun_sink, rerun_id=rerun_id, sim_port=sim_port, aivdm=aivdm
        )
    finally:
        shutil.rmtree(work, ignore_errors=True)  # the truth log, the state file, the children's stderr


def _run(
    scenario: Scenario,
    work: Path,
    *,
    progress: Progress | None,
    rerun_sink: str | None,
    rerun_id: str | None,
    sim_port: int,
    aivdm: bool = False,
) -> RunRecord:
    wall_start = time.perf_counter()
    truth_log = work / "truth.csv"
    traffic_truth = work / "traffic_truth.csv"
    traffic: list[str] = []
    aivdm_in: list[str] = []
    if scenario.vessels:
        (work / "traffic.toml").write_text(tomli_w.dumps({"vessels": list(scenario.vessel_tables)}), encoding="utf-8")
        traffic = ["--traffic", str(work / "traffic.toml"), "--traffic-truth", str(traffic_truth)]
        if aivdm:
            address = f"127.0.0.1:{_free_udp_port()}"
            traffic += ["--aivdm-out", address]
            aivdm_in = ["--aivdm-in", address]
    record = RunRecord(backend="processes", release_s=HOLD_S)
    children: list[Child] = []
    gcs = GroundStation.listen()
    truth_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    truth_sock.bind(("127.0.0.1", 0))
    truth_sock.setblocking(False)
    session = None
    try:
        sitl, ports = start_child(
            "sitl",
            [
                sys.executable,
                "-m",
                "sitl",
                "--port",
                str(sim_port),
                "--truth-port",
                "0",
                "--truth-log",
                str(truth_log),
                "--status-interval",
                "3600",
                *sitl_arguments(scenario),
                *traffic,
            ],
            {"port": r"listening on udp:127\.0\.0\.1:(\d+)", "truth": r"truth on udp:127\.0\.0\.1:(\d+)"},
            directory=work,
        )
        children.append(sitl)
        truth_sock.sendto(b"subscribe", ("127.0.0.1", ports["truth"]))  # any datagram subscribes
        autopilot, _ = start_child(
            "autopilot",
            [
                sys.executable,
                "-m",
                "autopilot",
                "--udp",
                f"127.0.0.1:{ports['port']}",
                "--lockstep",
                "--gcs",
                f"127.0.0.1:{gcs.address[1]}",
                "--state-file",
                str(work / "state.json"),
                *(["--rerun", rerun_sink] if rerun_sink else []),
                *(["--rerun-id", rerun_id] if rerun_sink and rerun_id else []),
                *aivdm_in,
            ],
            {"gcs": r"gcs link on udp:127\.0\.0\.1:(\d+)"},
            directory=work,
        )
        children.append(autopilot)
        session = _Session(scenario, gcs, truth_sock, sitl=sitl, autopilot=autopilot, record=record)
        session.connect()
        session.wait_until(HOLD_S, what="the world to reach the arming instant")
        session.set_up()
        session.follow(progress)
    except (RunFailed, ChildFailed, GroundStationError, OverflowError) as err:
        record.error = str(err)
    finally:
        for child in reversed(children):  # the vehicle first: it would report the simulator's loss
            child.stop()
        if session is not None:
            record.texts = list(gcs.statustexts)
        gcs.close()
        truth_sock.close()
    if truth_log.exists():
        with contextlib.suppress(ValueError):
            record.truth = read_truth_log(truth_log)
    if traffic_truth.exists():
        with contextlib.suppress(ValueError, KeyError, IndexError):
            record.vessel_truth = read_traffic_truth(traffic_truth, tuple(v.mmsi for v in scenario.vessels))
    target_times = [t for t, seq in record.reached if seq == scenario.target_seq]
    record.end_s = target_times[0] if target_times else (float(record.truth[-1, 0]) if len(record.truth) else 0.0)
    record.wall_time_s = time.perf_counter() - wall_start
    return record


def _free_udp_port() -> int:
    """A UDP port on 127.0.0.1 free now (the vehicle binds it a moment later: a race only another program's
    bind in between loses)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


class _Session:
    def __init__(
        self,
        scenario: Scenario,
        gcs: GroundStation,
        truth_sock: socket.socket,
        *,
        sitl: Child,
        autopilot: Child,
        record: RunRecord,
    ) -> None:
        self.scenario = scenario
        self.gcs = gcs
        self.truth_sock = truth_sock
        self.sitl = sitl
        self.autopilot = autopilot
        self.record = record
        self.truth_t_s = -math.inf
        self.truth_xy_m = (math.nan, math.nan)
        self._truth_parser = new_link(system_id=GCS_SYSTEM_ID, component_id=0)
        self._last_truth_wall = time.monotonic()
        self._frame_time_s = 0.0
        self._last_plan_usec: int | None = None
        """the newest plan's time: its re-sends (every second while it flies) are not new plans"""
        self._offset_xy_m: tuple[float, float] | None = None
        self.sim_finished = False
        gcs.listeners.append(self._message)

    # -- what comes in ------------------------------------------------------------------------

    def _message(self, message) -> None:
        kind = message.get_type()
        if kind == "GLOBAL_POSITION_INT":
            self._frame_time_s = message.time_boot_ms * 1e-3
        elif kind == "MISSION_ITEM_REACHED":
            # The vehicle sends the position of the frame first (autopilot.process): its time is the event's.
            self.record.reached.append((self._frame_time_s, int(message.seq)))
        elif kind == "DEBUG_VECT":
            report = decode_plan_report(message)
            if report is not None:
                self.record.plan_reports.append(report)
        elif kind == "TRAJECTORY_REPRESENTATION_WAYPOINTS" and self._offset_xy_m is not None:
            self._plan(message, self._offset_xy_m)

    def _plan(self, message, offset_xy_m: tuple[float, float]) -> None:
        # The plan is re-sent every second while it flies: keep its first message, sent when it was made.
        # (Only the newest plan is re-sent, so remembering its time is enough: a day's run keeps no set of them.)
        if message.time_usec != self._last_plan_usec and message.valid_points > 0:
            self._last_plan_usec = message.time_usec
            self.record.add_plan(planned_path(message, offset_xy_m=offset_xy_m))

    def _drain_truth(self) -> None:
        while True:
            try:
                data, _ = self.truth_sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            for message in self._truth_parser.parse_buffer(data) or []:
                truth = decode_truth(message)
                if truth is not None:
                    time_usec, values = truth
                    self.truth_t_s = time_usec * 1e-6
                    self.truth_xy_m = (values[_X], values[_Y])
                    self._last_truth_wall = time.monotonic()

    def _check_children(self) -> None:
        code = self.autopilot.exited()
        if code is not None:
            raise self.autopilot.failure(f"exited with code {code} at t={self.truth_t_s:.1f} s")
        code = self.sitl.exited()
        if code is not None:
            if code == 0:
                self.sim_finished = True  # it stops itself at the time limit
                return
            raise self.sitl.failure(f"exited with code {code} at t={self.truth_t_s:.1f} s")
        if time.monotonic() - self._last_truth_wall > STALL_S:
            raise RunFailed(
                f"the simulation is stuck: no frame for {STALL_S:g} s of wall time at t={self.truth_t_s:.1f} s"
            )

    def _pump(self, timeout_s: float = 0.02) -> None:
        self.gcs.poll(timeout_s)
        self._drain_truth()
        self._check_children()

    # -- the steps -----------------------------------------------------------------------------

    def connect(self) -> None:
        deadline = time.monotonic() + 60.0
        while not self.gcs.identified:
            if time.monotonic() > deadline:
                raise RunFailed("no heartbeat from the autopilot within 60 s")
            self._pump(0.1)

    def wait_until(self, t_s: float, *, what: str) -> None:
        while self.truth_t_s < t_s - 1e-9:
            self._pump()
            if self.sim_finished:
                raise RunFailed(f"sitl stopped before {what}")

    def set_up(self) -> None:
        gcs = self.gcs
        for name, value in vehicle_parameters(self.scenario):
            since = len(gcs.statustexts)
            got = gcs.set_parameter(name, value)
            if float32(got) != float32(value):
                raise RunFailed(f"the vehicle refused {name} = {value:g}: {self._reasons(since)}")
        plan = self.scenario.plan
        for mission_type, items, what in (
            (M.MAV_MISSION_TYPE_FENCE, plan.fence, "fence"),
            (M.MAV_MISSION_TYPE_MISSION, plan.mission, "mission"),
        ):
            if not items and mission_type != M.MAV_MISSION_TYPE_MISSION:
                continue
            since = len(gcs.statustexts)
            result = gcs.upload(items, mission_type=mission_type)
            if result != M.MAV_MISSION_ACCEPTED:
                raise RunFailed(
                    f"the vehicle refused the {what}: {describe_mission_result(result)}: {self._reasons(since)}"
                )
        for step, send in (("AUTO", lambda: gcs.set_mode("AUTO")), ("the arm", gcs.arm)):
            since = len(gcs.statustexts)
            answer = send()
            if answer != M.MAV_RESULT_ACCEPTED:
                raise RunFailed(
                    f"the vehicle refused {step}: {describe_command_result(answer)}: {self._reasons(since)}"
                )
        home = gcs.home_position(timeout_s=10)
        # HOME_POSITION: home's lat/lon, and its x, y (NED) in the vehicle's local frame: that frame's origin.
        origin_lat, origin_lon, _ = LocalFrame(home.latitude * 1e-7, home.longitude * 1e-7).to_geodetic(
            -home.y, -home.x
        )
        east, north, _ = self.scenario.home.to_local(origin_lat, origin_lon, 0.0)
        self._offset_xy_m = (east, north)
        self.record.vehicle_origin_xy_m = (east, north)

    def follow(self, progress: Progress | None) -> None:
        target = self.scenario.target_seq
        while not any(seq == target for _, seq in self.record.reached):
            self._pump()
            if progress is not None and self.truth_t_s >= HOLD_S:
                progress(self.truth_t_s - HOLD_S, *self.truth_xy_m)
            if self.sim_finished:
                self._pump(0.2)  # the last reports on their way
                return

    def _reasons(self, since: int) -> str:
        texts = self.gcs.statustexts[since:]
        return " | ".join(texts) if texts else "no reason given"
