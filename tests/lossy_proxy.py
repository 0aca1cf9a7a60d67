"""A seeded lossy UDP link between a ground station and a vehicle: each datagram, each way, is lost,
duplicated, held back behind the next one (reordered) or delayed, as a radio at the edge of its range
does it. For the loss tests and benchmarks/lossy_link.py.

    vehicle --(its --gcs)--> [vehicle side | proxy | ground-station side] --> ground station

The vehicle sends to `vehicle_side`; the proxy passes it on from `gcs_side` to the ground station, which
answers there; that goes to the vehicle from `vehicle_side`. A seed fixes what happens to the n-th
datagram of each direction (timing may still shift which datagram is n-th)."""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import select
import socket
import threading
import time

import numpy as np


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Impairment:
    loss: float = 0.3
    duplicate: float = 0.05
    reorder: float = 0.05
    """held back and sent after the next datagram of its direction (or after 50 ms)"""
    delay_s: tuple[float, float] = (0.0, 0.03)
    """a uniform delay on every datagram"""


class LossyProxy:
    def __init__(self, *, gcs_address: tuple[str, int], impairment: Impairment, seed: int) -> None:
        self.gcs_address = gcs_address
        self.impairment = impairment
        self.vehicle_sock = _socket()
        self.gcs_sock = _socket()
        self.vehicle_address: tuple[str, int] | None = None
        self._rng = {"up": np.random.default_rng([seed, 0]), "down": np.random.default_rng([seed, 1])}
        self._held: dict[str, tuple[bytes, float] | None] = {"up": None, "down": None}
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._order = itertools.count()
        self.counts = {"passed": 0, "lost": 0, "duplicated": 0, "reordered": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lossy-proxy", daemon=True)
        self._thread.start()

    @property
    def vehicle_side(self) -> tuple[str, int]:
        """where the vehicle sends its telemetry (autopilot --gcs)"""
        return self.vehicle_sock.getsockname()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.vehicle_sock.close()
        self.gcs_sock.close()

    def __enter__(self) -> LossyProxy:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _run(self) -> None:
        while not self._stop.is_set():
            now = time.monotonic()
            wait = min(0.01, max(0.0, self._queue[0][0] - now)) if self._queue else 0.01
            readable, _, _ = select.select([self.vehicle_sock, self.gcs_sock], [], [], wait)
            for sock in readable:
                try:
                    data, address = sock.recvfrom(65535)
                except OSError:
                    continue
                if sock is self.vehicle_sock:
                    self.vehicle_address = address
                    self._impair("down", data)
                else:
                    self._impair("up", data)
            self._release()

    def _impair(self, direction: str, data: bytes) -> None:
        rng, spec = self._rng[direction], self.impairment
        roll = rng.random(4)
        delay = float(rng.uniform(*spec.delay_s))
        now = time.monotonic()
        if roll[0] < spec.loss:
            self.counts["lost"] += 1
            return
        held = self._held[direction]
        if held is None and roll[1] < spec.reorder:
            self._held[direction] = (data, now + 0.05)  # goes out after the next one
            self.counts["reordered"] += 1
            return
        self._push(now + delay, direction, data)
        if roll[2] < spec.duplicate:
            self.counts["duplicated"] += 1
            self._push(now + delay + 0.001, direction, data)
        if held is not None:
            self._held[direction] = None
            self._push(now + delay + 0.002, direction, held[0])

    def _push(self, when: float, direction: str, data: bytes) -> None:
        heapq.heappush(self._queue, (when, next(self._order), direction, data))

    def _release(self) -> None:
        now = time.monotonic()
        for direction, held in self._held.items():
            if held is not None and now >= held[1]:  # nothing came after it: let it go
                self._held[direction] = None
                self._push(now, direction, held[0])
        while self._queue and self._queue[0][0] <= now:
            _, _, direction, data = heapq.heappop(self._queue)
            self.counts["passed"] += 1
            try:
                if direction == "down":
                    self.gcs_sock.sendto(data, self.gcs_address)
                elif self.vehicle_address is not None:
                    self.vehicle_sock.sendto(data, self.vehicle_address)
            except OSError:
                pass  # a peer not there (yet): lost, as on a radio


def _socket() -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    sock.setblocking(False)
    return sock


# -- what goes over it: a 20-item mission and a 20-item fence, and the trials the tests and benchmark run --


def lossy_plans():
    """(mission, fence) of 20 items each: home and 19 waypoints inside a 12-vertex inclusion polygon, with
    two 4-vertex exclusion squares away from the course."""
    from inprocess import HOME, mission_through
    from sailcommon.gcslink import MissionItem
    from sailcommon.mavlink_setup import mavlink as M

    angles = np.linspace(0.0, 2 * np.pi, 19, endpoint=False)
    mission = mission_through([(250.0 * np.cos(a), 250.0 * np.sin(a)) for a in angles])

    def vertex(seq: int, command: int, count: int, east: float, north: float) -> MissionItem:
        lat, lon, _ = HOME.to_geodetic(east, north, 0.0)
        return MissionItem(
            seq=seq,
            frame=M.MAV_FRAME_GLOBAL_INT,
            command=command,
            param1=float(count),
            x=round(lat * 1e7),
            y=round(lon * 1e7),
        )

    ring = [(1000.0 * np.cos(a), 1000.0 * np.sin(a)) for a in np.linspace(0, 2 * np.pi, 12, endpoint=False)]
    corners = [
        [(600.0, 600.0), (620.0, 600.0), (620.0, 620.0), (600.0, 620.0)],
        [(-600.0, -600.0), (-580.0, -600.0), (-580.0, -580.0), (-600.0, -580.0)],
    ]
    points = [(M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 12, e, n) for e, n in ring]
    points += [(M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, 4, e, n) for square in corners for e, n in square]
    fence = tuple(vertex(seq, *point) for seq, point in enumerate(points))
    return mission, fence


TRIALS = ("mission upload", "mission download", "fence upload", "fence download", "parameters")


def lossy_trial(gcs, kind: str, mission, fence, *, attempt: int) -> tuple[bool, float, str]:
    """One attempt, with the client's usual retries; -> (it worked, seconds, why not)."""
    from groundstation.client import GroundStationError
    from sailcommon.mavlink_setup import mavlink as M

    start = time.monotonic()
    try:
        if kind == "mission upload":
            result = gcs.upload_mission(mission)
            ok, why = result == M.MAV_MISSION_ACCEPTED, f"result {result}"
        elif kind == "fence upload":
            result = gcs.upload_fence(fence)
            ok, why = result == M.MAV_MISSION_ACCEPTED, f"result {result}"
        elif kind == "mission download":
            ok, why = gcs.download() == list(mission), "items differ"
        elif kind == "fence download":
            ok, why = gcs.download(mission_type=M.MAV_MISSION_TYPE_FENCE) == list(fence), "items differ"
        else:
            value = 3.0 + (attempt % 5)
            ok = gcs.set_parameter("NAV_ACCEPT_M", value) == value
            listed = gcs.parameters()
            ok, why = ok and listed.get("NAV_ACCEPT_M") == value, "value not set"
    except GroundStationError as err:
        ok, why = False, str(err)
    return ok, time.monotonic() - start, "" if ok else why


def run_lanes(
    *,
    lanes: int,
    trials: int,
    loss: float,
    seed: int,
    folder,
    kinds: tuple[str, ...] = TRIALS,
    groups: tuple[tuple[str, ...], ...] | None = None,
) -> tuple[dict[str, list[tuple[bool, float, str]]], dict[str, int]]:
    """`lanes` vehicles side by side, each an `autopilot` process behind its own proxy (seed + lane) with its
    own ground station, each running `trials` rounds of every transfer in `kinds` (or, given `groups`, lane i
    those of groups[i % len(groups)], in order: a download after its upload): the retries wait on timers, not
    on the CPU, so lanes cost little more wall time than one. -> (outcomes by transfer, the proxies' counts
    summed)."""
    lane_kinds = groups or (kinds,)
    kinds = tuple(kind for group in lane_kinds for kind in group)
    from concurrent.futures import ThreadPoolExecutor

    from groundstation.client import GroundStation
    from sitl_harness import running_autopilot

    mission, fence = lossy_plans()

    def lane(index: int) -> tuple[list[tuple[str, tuple[bool, float, str]]], dict[str, int]]:
        gcs = GroundStation.listen()
        outcomes = []
        try:
            with LossyProxy(gcs_address=gcs.address, impairment=Impairment(loss=loss), seed=seed + index) as proxy:
                state = folder / f"lane{index}" / "state.json"
                with running_autopilot(sim_port=9, gcs_port=proxy.vehicle_side[1], state_file=state):
                    gcs.connect(timeout_s=60)
                    for attempt in range(trials):
                        for kind in lane_kinds[index % len(lane_kinds)]:
                            outcomes.append((kind, lossy_trial(gcs, kind, mission, fence, attempt=attempt)))
                counts = dict(proxy.counts)
        finally:
            gcs.close()
        return outcomes, counts

    results: dict[str, list[tuple[bool, float, str]]] = {kind: [] for kind in kinds}
    totals = {"passed": 0, "lost": 0, "duplicated": 0, "reordered": 0}
    with ThreadPoolExecutor(max_workers=lanes) as pool:
        for outcomes, counts in pool.map(lane, range(lanes)):
            for kind, outcome in outcomes:
                results[kind].append(outcome)
            for name, value in counts.items():
                totals[name] += value
    return results, totals
