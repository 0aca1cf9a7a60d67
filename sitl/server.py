"""The simulator process: the world (sitl.world) wired to MAVLink over UDP.

The thin shell around the pure core: sockets, the clock (real time, sped
up, or lockstep), the random generator, counters, the status line and the
truth log. The wire contract is sailcommon.simlink (docs/protocol.md).
Other vessels (sitl.traffic, --traffic) move with the world and are heard as
AIS_VESSEL in the frames, and as AIVDM sentences on --aivdm-out.
"""

from __future__ import annotations

import csv
import dataclasses
import logging
import math
import select
import socket
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TextIO

import numpy as np

from sailcommon import state as S
from sailcommon.ais import AisReport, encode_ais_vessel
from sailcommon.aivdm import encode_position, encode_static
from sailcommon.boat import BoatParams
from sailcommon.frames import (
    LocalFrame,
    attitude_frd_from_flu,
    compass_rad,
    quaternion_from_euler,
    rates_frd_from_flu,
    velocity_ned_from_enu,
    wind_from_compass,
    yaw_enu_from_ned,
    yaw_ned_from_enu,
)
from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.polar import reference_polar
from sailcommon.simlink import (
    SIM_COMPONENT_ID,
    SIM_PORT,
    SIM_SYSTEM_ID,
    TRUTH_FIELDS,
    SimLinkError,
    decode_actuators,
    encode_apparent_wind,
    encode_attitude,
    encode_battery,
    encode_gps,
    encode_heartbeat,
    encode_truth,
    encode_truth_state,
    rudder_angle_from_norm,
    sail_angle_from_norm,
)
from sailcommon.wind_text import wind_from_text
from sitl.environment import WindParams, true_wind_xy
from sitl.model import CALM_WATER, BoatModel, IntegrationError, Wave
from sitl.sensors import NORMALS_PER_FRAME, SensorParams, world_velocity_enu
from sitl.traffic import (
    TRAFFIC_SEED_SALT,
    TrafficState,
    VesselSpec,
    advance_traffic,
    due_reports,
    initial_traffic,
    traffic_wind_xy,
)
from sitl.world import Readings, WorldState, advance, initial_world, sense

__all__ = ["SimConfig", "Simulator", "Counters", "frame_bytes", "truth_values"]

log = logging.getLogger("sitl")

_RECV_BYTES = 65535
_MAX_TRUTH_SUBSCRIBERS = 8
PEER_TAKEOVER_S = 3.0
"""wall seconds of silence from the autopilot before another address may take its place"""


DEFAULT_HOME = LocalFrame(47.2667, 8.6667, 0.0)
"""sitl's home unless --home says otherwise"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class SimConfig:
    host: str = "127.0.0.1"
    port: int = SIM_PORT
    truth_port: int | None = None
    lockstep: bool = False
    speedup: float = 1.0
    duration_s: float | None = None
    seed: int | None = None
    home: LocalFrame = DEFAULT_HOME
    heading_ned_rad: float = math.pi / 2
    start_xy_m: tuple[float, float] = (0.0, 0.0)
    """where the boat starts: metres East, North of home"""
    hold_at_s: float | None = None
    """lockstep: the boat is held at its start, and at this simulated time the clock stops, until the
    autopilot reports armed; a ground station sets up and arms at that one instant, so a seeded run
    repeats exactly (nothing waits on the wall clock)"""
    wind: WindParams = WindParams(speed_m_s=5.0, toward_rad=math.radians(-135.0))
    wave: Wave = CALM_WATER
    sensors: SensorParams = SensorParams()
    autopilot_system_id: int = 1
    truth_log: Path | None = None
    status_interval_s: float = 5.0
    command_timeout_s: float = 1.0
    resend_after_s: float = 1.0
    traffic: tuple[VesselSpec, ...] = ()
    """other vessels (sitl.traffic), heard as AIS_VESSEL on the simulator link"""
    aivdm_out: tuple[str, int] | None = None
    """also send each heard report as AIVDM sentences, one UDP datagram a report, to this address"""
    traffic_truth: Path | None = None
    """the vessels' true state at every frame, CSV (docs/protocol.md, "Simulated traffic")"""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speedup) and self.speedup > 0):
            raise ValueError(f"speedup must be a finite number > 0, got {self.speedup!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration must be > 0 s, got {self.duration_s!r}")
        for name in ("port", "truth_port"):
            value = getattr(self, name)
            if value is not None and not 0 <= value <= 65535:
                raise ValueError(f"{name} must be 0-65535, got {value!r}")
        if not all(math.isfinite(v) and abs(v) <= 1e6 for v in self.start_xy_m):
            raise ValueError(f"start must be finite metres within 1000 km of home, got {self.start_xy_m!r}")
        if self.hold_at_s is not None:
            if not (math.isfinite(self.hold_at_s) and 0 <= self.hold_at_s <= 3600):
                raise ValueError(f"hold time must be 0-3600 s, got {self.hold_at_s!r}")
            if not self.lockstep:
                raise ValueError("holding for the arm needs lockstep (in real time the boat sails when it is armed)")
        if not 1 <= self.autopilot_system_id <= 255:
            raise ValueError(f"autopilot system id must be 1-255, got {self.autopilot_system_id!r}")
        if self.aivdm_out is not None and not 1 <= self.aivdm_out[1] <= 65535:
            raise ValueError(f"AIVDM port must be 1-65535, got {self.aivdm_out[1]!r}")


@dataclasses.dataclass(slots=True)
class Counters:
    frames: int = 0
    resent_frames: int = 0
    commands: int = 0
    clipped: int = 0
    rejected: int = 0
    stale: int = 0
    foreign: int = 0
    malformed: int = 0
    other: int = 0
    ais_sent: int = 0
    """AIS_VESSEL reports sent (the vessels' reports heard)"""
    ais_lost: int = 0
    """the vessels' reports lost (each with its probability ais_loss)"""
    aivdm_errors: int = 0
    """AIVDM datagrams that could not be sent"""

    def summary(self) -> str:
        text = (
            f"frames {self.frames} (resent {self.resent_frames}) | commands {self.commands} ok, "
            f"{self.clipped} clipped, {self.rejected} rejected, {self.stale} stale | packets: "
            f"{self.foreign} foreign, {self.malformed} malformed, {self.other} other"
        )
        if self.ais_sent or self.ais_lost or self.aivdm_errors:  # a run without traffic: the line as it was
            text += f" | ais {self.ais_sent} sent, {self.ais_lost} lost"
            if self.aivdm_errors:
                text += f", {self.aivdm_errors} AIVDM send errors"
        return text


class _TruthLog:
    """The true state at every frame, for evaluation: CSV, or Parquet by file suffix (needs pyarrow)."""

    COLUMNS = ("t_s", *TRUTH_FIELDS)

    def __init__(self, path: Path) -> None:
        self.path = path
        self.parquet = path.suffix.lower() == ".parquet"
        self._rows: list[tuple[float, ...]] = []
        self._file: TextIO | None = None
        if self.parquet:
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise ValueError(
                    f"{path}: a .parquet truth log needs pyarrow (pip install pyarrow), or use a .csv file"
                ) from None
        else:
            self._file = path.open("w", newline="", encoding="utf-8")
            self._writer = csv.writer(self._file)
            self._writer.writerow(self.COLUMNS)

    def write(self, t_s: float, values: tuple[float, ...]) -> None:
        if self.parquet:
            self._rows.append((t_s, *values))
        else:
            self._writer.writerow([repr(t_s), *(repr(float(v)) for v in values)])

    def close(self) -> None:
        if self.parquet:
            import pyarrow
            import pyarrow.parquet

            columns: list[Sequence[float]] = (
                list(zip(*self._rows, strict=True)) if self._rows else [[] for _ in self.COLUMNS]
            )
            table = pyarrow.table({name: list(col) for name, col in zip(self.COLUMNS, columns, strict=True)})
            pyarrow.parquet.write_table(table, self.path)
        elif self._file is not None:
            self._file.close()
            self._file = None


class _TrafficTruthLog:
    """The vessels' true state at every frame, one CSV row a vessel (docs/protocol.md, "Simulated traffic")."""

    COLUMNS = ("t_s", "mmsi", "x_m", "y_m", "course_rad", "speed_m_s", "giving_way")

    def __init__(self, path: Path) -> None:
        self._file: TextIO | None = path.open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(self.COLUMNS)

    def write(self, t_s: float, traffic: TrafficState) -> None:
        for spec, vessel in zip(traffic.specs, traffic.vessels, strict=True):
            self._writer.writerow(
                [
                    repr(t_s),
                    spec.mmsi,
                    repr(vessel.x_m),
                    repr(vessel.y_m),
                    repr(vessel.course_rad),
                    repr(vessel.speed_m_s),
                    int(vessel.giving_way),
                ]
            )

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def truth_values(world: WorldState, readings: Readings, *, rudder_rad: float, sail_rad: float) -> tuple[float, ...]:
    """The true state of one frame, in the order of sailcommon.simlink.TRUTH_FIELDS."""
    return (
        *(float(v) for v in world.boat),
        readings.wind_xy_m_s[0],
        readings.wind_xy_m_s[1],
        rudder_rad,
        sail_rad,
        float(world.boom_side or 0),
    )


def frame_bytes(
    link: mavlink.MAVLink,
    readings: Readings,
    *,
    frame_index: int,
    frame_rate_hz: float,
    ais: Sequence[mavlink.MAVLink_message] = (),
) -> bytes:
    """One frame on the wire (docs/protocol.md §1): a heartbeat once a second, GPS and wind when due,
    the vessels' AIS_VESSEL reports heard in it, and the ATTITUDE that closes the frame."""
    messages = []
    if frame_index % max(1, int(round(frame_rate_hz))) == 0:
        messages.append(encode_heartbeat(link))
    if readings.gps is not None:
        messages.append(encode_gps(link, readings.gps))
    if readings.wind is not None:
        messages.extend(encode_apparent_wind(link, readings.wind))
    if readings.battery is not None:
        messages.append(encode_battery(link, readings.battery))
    messages.extend(ais)
    messages.append(encode_attitude(link, readings.attitude))
    return b"".join(pack(link, message) for message in messages)


class Simulator:
    """One simulated boat and its MAVLink endpoints. `run()` until duration, Ctrl-C or stop()."""

    def __init__(
        self,
        config: SimConfig,
        *,
        boat: BoatParams | None = None,
        model: BoatModel | None = None,
        status_stream: TextIO = sys.stderr,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self.model = model if model is not None else BoatModel(boat)
        self.boat = self.model.params
        self.counters = Counters()
        self._status_stream = status_stream
        self._clock = clock
        self._rng = np.random.default_rng(config.seed)
        self._link = new_link(system_id=SIM_SYSTEM_ID, component_id=SIM_COMPONENT_ID)
        self._truth_link = new_link(system_id=SIM_SYSTEM_ID, component_id=SIM_COMPONENT_ID)  # its own channel
        self._stop = False
        self._peer: tuple[str, int] | None = None
        self._peer_heard_wall: float | None = None
        self._truth_subscribers: list[tuple[str, int]] = []
        self._rudder_rad = 0.0
        self._sail_rad = 0.0
        self._last_command_wall: float | None = None
        self._holding_reported = False
        self._problems_seen: set[str] = set()
        self._answered_time_us: int | None = None
        self._armed_seen = False
        self.failure: str | None = None
        """why the world stopped early (the model could not integrate), or None"""
        self._released = config.hold_at_s is None

        initial = np.zeros(14)
        initial[S.POS_X], initial[S.POS_Y] = config.start_xy_m
        initial[S.YAW] = yaw_enu_from_ned(config.heading_ned_rad)
        self.world: WorldState = initial_world(boat_state=initial)

        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((config.host, config.port))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()
        self.truth_sock: socket.socket | None = None
        self.truth_address: tuple[str, int] | None = None
        if config.truth_port is not None:
            self.truth_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.truth_sock.bind((config.host, config.truth_port))
            self.truth_sock.setblocking(False)
            self.truth_address = self.truth_sock.getsockname()
        self._truth_log = _TruthLog(config.truth_log) if config.truth_log else None

        # Traffic: its own generator, so the sensors' draws (and a run without vessels) stay as they were.
        self._traffic: TrafficState | None = None
        self.aivdm_sock: socket.socket | None = None
        self._traffic_truth: _TrafficTruthLog | None = None
        if config.traffic:
            seed = None if config.seed is None else (config.seed, TRAFFIC_SEED_SALT)
            self._traffic_rng = np.random.default_rng(seed)
            self._polar = reference_polar()  # the vessels sail by the boat's polar (issue 26)
            self._traffic = initial_traffic(
                config.traffic, wind_xy_m_s=traffic_wind_xy(config.wind, self.world.time_s), polar=self._polar
            )
        if config.aivdm_out is not None:
            self.aivdm_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.aivdm_sock.setblocking(False)
        if config.traffic_truth is not None:
            self._traffic_truth = _TrafficTruthLog(config.traffic_truth)

    # -- public ---------------------------------------------------------------------

    def stop(self) -> None:
        self._stop = True

    def close(self) -> None:
        self.sock.close()
        if self.truth_sock is not None:
            self.truth_sock.close()
        if self._truth_log is not None:
            self._truth_log.close()
            self._truth_log = None
        if self.aivdm_sock is not None:
            self.aivdm_sock.close()
        if self._traffic_truth is not None:
            self._traffic_truth.close()
            self._traffic_truth = None

    def run(self) -> None:
        try:
            if self.config.lockstep:
                self._run_lockstep()
            else:
                self._run_real_time()
        finally:
            self._status(final=True)

    # -- clocks ---------------------------------------------------------------------------

    def _run_real_time(self) -> None:
        start = self._clock()
        self._next_status = start + self.config.status_interval_s
        while not self._stop and not self._finished():
            deadline = start + self.world.time_us * 1e-6 / self.config.speedup
            self._receive_until(deadline)
            if self._stop:
                break
            self._check_command_timeout()
            self._send_frame(self._frame_bytes())
            self._send_truth()
            self._step_world()
            self._maybe_status()

    def _run_lockstep(self) -> None:
        self._next_status = self._clock() + self.config.status_interval_s
        while not self._stop and self._peer is None:
            self._receive_until(self._clock() + 0.2)  # the autopilot speaks first (see docs/protocol.md)
            self._maybe_status()
        while not self._stop and not self._finished():
            frame = self._frame_bytes()
            self._send_frame(frame)
            self._send_truth()  # while the autopilot works on the frame (the answer is not read yet)
            resend_at = self._clock() + self.config.resend_after_s
            while not self._stop and self._answered_time_us != self.world.time_us:
                self._receive_until(min(resend_at, self._clock() + 0.25), until_answer=True)
                if self._answered_time_us != self.world.time_us and self._clock() >= resend_at:
                    self.counters.resent_frames += 1
                    self._send_frame(frame)  # the same bytes: a lost datagram, or a late autopilot
                    resend_at = self._clock() + self.config.resend_after_s
                self._maybe_status()
            if self._stop:
                break
            self._hold_for_arm(frame)
            if self._stop:
                break
            self._step_world()
            self._maybe_status()

    def _hold_for_arm(self, frame: bytes) -> None:
        """At the hold time, wait (re-sending the answered frame, whose answers carry the armed flag) until
        the autopilot is armed; then the boat is released."""
        if self._released or self.config.hold_at_s is None:
            return
        if self.world.time_us < round(self.config.hold_at_s * 1e6):
            return
        if not self._armed_seen:
            log.info("holding at t=%.1f s until the autopilot is armed", self.world.time_s)
        while not self._stop and not self._armed_seen:
            self._receive_until(self._clock() + 0.05)
            if not self._armed_seen:
                self.counters.resent_frames += 1
                self._send_frame(frame)
            self._maybe_status()
        self._released = True
        log.info("released at t=%.1f s: the autopilot is armed", self.world.time_s)

    def _finished(self) -> bool:
        return self.config.duration_s is not None and self.world.time_us >= round(self.config.duration_s * 1e6)

    # -- the world --------------------------------------------------------------------------

    def _step_world(self) -> None:
        normals = self._frame_normals
        before = self.world
        try:
            self._advance(normals)
        except IntegrationError as err:  # the world cannot go on: say where and why, and stop cleanly
            self.failure = f"the model could not integrate at t={self.world.time_s:.1f} s: {err}"
            log.error("%s", self.failure)
            self._stop = True
            return
        if self._traffic is not None:
            self._advance_traffic(before)

    def _advance_traffic(self, world: WorldState) -> None:
        """The vessels one frame period on from the world's time before its step, as the boat: the mean wind
        then, and the boat's true position and velocity then (what a rule-following vessel gives way to)."""
        assert self._traffic is not None
        state = world.boat
        east, north, _ = world_velocity_enu(state)
        self._traffic = advance_traffic(
            self._traffic,
            dt_s=self.config.sensors.frame_period_us * 1e-6,
            wind_xy_m_s=traffic_wind_xy(self.config.wind, world.time_s),
            own_xy_m=(float(state[S.POS_X]), float(state[S.POS_Y])),
            own_velocity_xy_m_s=(east, north),
            own_length_m=self.boat.length_m,
            polar=self._polar,
        )

    def _advance(self, normals: np.ndarray) -> None:
        self.world = advance(
            self.world,
            model=self.model,
            wind=self.config.wind,
            wave=self.config.wave,
            sensors=self.config.sensors,
            rudder_rad=self._rudder_rad,
            sail_rad=self._sail_rad,
            normals=normals,
            moored=not self._released,
        )

    def _frame_bytes(self) -> bytes:
        """Sense and encode the frame at the world's time (its truth: _send_truth, once the frame is out)."""
        self._frame_normals = self._rng.standard_normal(NORMALS_PER_FRAME)
        readings = self._frame_readings = sense(
            self.world,
            wind=self.config.wind,
            sensors=self.config.sensors,
            frame=self.config.home,
            normals=self._frame_normals,
        )
        self.counters.frames += 1
        return frame_bytes(
            self._link,
            readings,
            frame_index=self.world.frame_index,
            frame_rate_hz=self.config.sensors.frame_rate_hz,
            ais=self._ais_messages() if self._traffic is not None else (),
        )

    def _ais_messages(self) -> list[mavlink.MAVLink_message]:
        """The vessels' reports heard at the frame's time, as AIS_VESSEL (and as AIVDM sentences): one loss
        draw a vessel a frame."""
        assert self._traffic is not None
        uniforms = self._traffic_rng.random(len(self._traffic.specs))
        self._traffic, heard = due_reports(
            self._traffic, t_s=self.world.time_s, frame=self.config.home, uniforms=uniforms
        )
        self.counters.ais_lost = sum(vessel.lost for vessel in self._traffic.vessels)
        self.counters.ais_sent += len(heard)
        messages = []
        for index, report in heard:
            messages.append(encode_ais_vessel(self._link, report))
            if self.aivdm_sock is not None:
                self._send_aivdm(index, report)
        return messages

    def _send_aivdm(self, index: int, report: AisReport) -> None:
        """One datagram a report: the static message with every 6th transmission (the first included, lost
        ones counted: they were sent), then the position; each sentence ends in CR LF."""
        assert self._traffic is not None and self.aivdm_sock is not None and self.config.aivdm_out is not None
        ais_class = self._traffic.specs[index].ais_class
        lines = encode_static(report, ais_class) if (self._traffic.vessels[index].reports - 1) % 6 == 0 else []
        lines = [*lines, *encode_position(report, ais_class)]
        datagram = "".join(line + "\r\n" for line in lines).encode("ascii")
        try:
            self.aivdm_sock.sendto(datagram, self.config.aivdm_out)
        except OSError as err:  # a listener not there yet, a full buffer: counted, never fatal
            self.counters.aivdm_errors += 1
            self._problem("aivdm-send", f"cannot send AIVDM to {self.config.aivdm_out}: {err}")

    def _truth_values(self, readings: Readings) -> tuple[float, ...]:
        return truth_values(self.world, readings, rudder_rad=self._rudder_rad, sail_rad=self._sail_rad)

    def _send_truth(self) -> None:
        """The truth of the frame just sent (to the log and the subscribers): after the frame, so that in
        lockstep the autopilot works on it meanwhile (it was a third of the simulator's frame, issue 23)."""
        if self._traffic_truth is not None and self._traffic is not None:
            self._traffic_truth.write(self.world.time_s, self._traffic)
        if self._truth_log is None and not self._truth_subscribers:
            return
        values = self._truth_values(self._frame_readings)
        if self._truth_log is not None:
            self._truth_log.write(self.world.time_s, values)
        if not self._truth_subscribers or self.truth_sock is None:
            return
        state = self.world.boat
        roll, pitch, yaw_ned = attitude_frd_from_flu(state[S.ROLL], state[S.PITCH], state[S.YAW])
        lat, lon, alt = self.config.home.to_geodetic(state[S.POS_X], state[S.POS_Y], state[S.POS_Z])
        link = self._truth_link
        payload = pack(link, encode_truth(link, time_usec=self.world.time_us, values=values)) + pack(
            link,
            encode_truth_state(
                link,
                time_usec=self.world.time_us,
                lat_deg=lat,
                lon_deg=lon,
                alt_m=alt,
                quaternion=quaternion_from_euler(roll, pitch, yaw_ned),
                rates_frd_rad_s=rates_frd_from_flu(state[S.ROLL_RATE], state[S.PITCH_RATE], state[S.YAW_RATE]),
                velocity_ned_m_s=velocity_ned_from_enu(*world_velocity_enu(state)),
            ),
        )
        for subscriber in self._truth_subscribers:
            try:
                self.truth_sock.sendto(payload, subscriber)
            except OSError as err:
                self._problem("truth-send", f"cannot send truth to {subscriber}: {err}")

    def _send_frame(self, frame: bytes) -> None:
        if self._peer is None:
            return
        try:
            self.sock.sendto(frame, self._peer)
        except OSError as err:  # e.g. the autopilot went away (ICMP port unreachable)
            self._problem("send", f"cannot send to {self._peer}: {err}")

    # -- receiving ------------------------------------------------------------------------

    def _receive_until(self, deadline: float, *, until_answer: bool = False) -> None:
        sockets = [self.sock] + ([self.truth_sock] if self.truth_sock is not None else [])
        while not self._stop:
            timeout = deadline - self._clock()
            if timeout <= 0:
                # Drain what is already there without waiting.
                timeout = 0.0
            readable, _, _ = select.select(sockets, [], [], timeout)
            if not readable:
                return
            for ready in readable:
                if ready is self.sock:
                    self._receive_link()
                else:
                    self._receive_truth_subscription()
            if until_answer and self._answered_time_us == self.world.time_us:
                return
            if timeout == 0.0:
                return

    def _receive_link(self) -> None:
        try:
            data, address = self.sock.recvfrom(_RECV_BYTES)
        except (BlockingIOError, InterruptedError):
            return
        except OSError as err:  # ICMP errors surface here on some systems
            self._problem("recv", f"receive error: {err}")
            return
        parser = new_link(system_id=SIM_SYSTEM_ID, component_id=SIM_COMPONENT_ID)
        try:
            messages = parser.parse_buffer(data) or []
        except Exception as err:  # pymavlink raises on some malformed input even when robust
            messages = []
            self._malformed(address, f"{type(err).__name__}: {err}")
        if not messages:
            self._malformed(address, f"{len(data)} bytes with no MAVLink message")
        for message in messages:
            self._handle(message, address)

    def _receive_truth_subscription(self) -> None:
        assert self.truth_sock is not None
        try:
            _, address = self.truth_sock.recvfrom(_RECV_BYTES)
        except OSError:
            return
        if address not in self._truth_subscribers:
            if len(self._truth_subscribers) >= _MAX_TRUTH_SUBSCRIBERS:
                self._truth_subscribers.pop(0)
            self._truth_subscribers.append(address)
            log.info("truth subscriber %s:%d", *address)

    def _malformed(self, address: tuple[str, int], detail: str) -> None:
        self.counters.malformed += 1
        self._problem("malformed", f"malformed packet from {address[0]}:{address[1]}: {detail}")

    def _handle(self, message: mavlink.MAVLink_message, address: tuple[str, int]) -> None:
        kind = message.get_type()
        if kind == "BAD_DATA":
            self._malformed(address, getattr(message, "reason", "bad data"))
            return
        if message.get_srcSystem() != self.config.autopilot_system_id:
            self.counters.foreign += 1
            self._problem(
                "foreign",
                f"ignoring {kind} from system {message.get_srcSystem()} at {address[0]}:{address[1]} "
                f"(the autopilot is system {self.config.autopilot_system_id})",
            )
            return
        if self._peer != address:
            # The first autopilot to speak is the one the world answers; another address (a second process
            # sending as the same system) is ignored while it lives, and taken over only when it has been
            # silent for PEER_TAKEOVER_S (an autopilot restarted on a new port).
            now = self._clock()
            heard = self._peer_heard_wall
            if self._peer is not None and heard is not None and now - heard < PEER_TAKEOVER_S:
                self.counters.foreign += 1
                self._problem(
                    "intruder",
                    f"ignoring {kind} from {address[0]}:{address[1]}: the autopilot at "
                    f"{self._peer[0]}:{self._peer[1]} is alive",
                )
                return
            log.info("autopilot at %s:%d", *address)
            self._peer = address
        self._peer_heard_wall = self._clock()
        if kind != "HIL_ACTUATOR_CONTROLS":
            self.counters.other += 1
            return
        if self.config.lockstep and message.time_usec != self.world.time_us:
            self.counters.stale += 1
            self._problem(
                "stale",
                f"HIL_ACTUATOR_CONTROLS for t={message.time_usec} us while the frame is "
                f"t={self.world.time_us} us: ignored",
            )
            return
        try:
            command, clipped = decode_actuators(message)
        except SimLinkError as err:
            self.counters.rejected += 1
            self._problem(
                "rejected",
                f"{err}; keeping rudder {math.degrees(self._rudder_rad):.1f} deg, "
                f"sail {math.degrees(self._sail_rad):.1f} deg",
            )
            self._answered_time_us = self.world.time_us  # the frame was answered, badly: go on with the last command
            return
        if clipped:
            self.counters.clipped += 1
            self._problem("clipped", "command clipped to the actuator limits: " + "; ".join(clipped))
        self._rudder_rad = rudder_angle_from_norm(
            command.rudder_norm, rudder_max_angle_rad=self.boat.rudder_max_angle_rad
        )
        self._sail_rad = sail_angle_from_norm(command.sail_norm, sail_max_angle_rad=self.boat.sail_max_angle_rad)
        self.counters.commands += 1
        self._armed_seen = self._armed_seen or command.armed
        self._answered_time_us = self.world.time_us
        self._last_command_wall = self._clock()
        if self._holding_reported:
            log.info("actuator commands resumed")
            self._holding_reported = False

    def _check_command_timeout(self) -> None:
        if self._last_command_wall is None or self._holding_reported:
            return
        if self._clock() - self._last_command_wall > self.config.command_timeout_s:
            self._holding_reported = True
            log.warning(
                "no actuator commands for %.1f s: holding rudder %.1f deg, sail %.1f deg",
                self.config.command_timeout_s,
                math.degrees(self._rudder_rad),
                math.degrees(self._sail_rad),
            )

    def _problem(self, kind: str, message: str) -> None:
        """Log the first problem of each kind in full; the status line counts the rest."""
        if kind not in self._problems_seen:
            self._problems_seen.add(kind)
            log.warning("%s (further ones are counted in the status line)", message)

    # -- status ----------------------------------------------------------------------------

    def _maybe_status(self) -> None:
        now = self._clock()
        if now >= self._next_status:
            self._next_status = now + self.config.status_interval_s
            self._status()

    def _status(self, *, final: bool = False) -> None:
        state = self.world.boat
        east, north, _ = world_velocity_enu(state)
        speed, from_ned = wind_from_compass(self._truth_wind())
        heading_deg = math.degrees(compass_rad(yaw_ned_from_enu(state[S.YAW])))
        line = (
            f"sitl t={self.world.time_s:8.1f} s | x {state[S.POS_X]:8.1f} y {state[S.POS_Y]:8.1f} m | hdg {heading_deg:5.1f} deg "
            f"sog {math.hypot(east, north):4.2f} m/s | rudder {math.degrees(self._rudder_rad):5.1f} sail "
            f"{math.degrees(self._sail_rad):5.1f} deg | wind {wind_from_text(speed, math.degrees(from_ned))} | "
            f"{self.counters.summary()}"
        )
        if self.config.lockstep and self._peer is None:
            line += " | waiting for the autopilot to speak first"
        elif not self._released:
            line += " | held at the start until the autopilot is armed"
        if final:
            line = "sitl stopped: " + line
        print(line, file=self._status_stream, flush=True)

    def _truth_wind(self) -> tuple[float, float]:
        return true_wind_xy(self.config.wind, self.world.gusts, self.world.time_s)
