"""Hostile datagrams into the real processes (bounded here; benchmarks/fuzz.py sends 10^5): every message
type they handle with wild fields, truncated, with broken checksums, or noise. No datagram ends a process,
the vehicle still answers, and its mission is intact."""

from __future__ import annotations

import socket
import time

import pytest
from fuzz import GCS_MESSAGES, SIGNED_GCS_MESSAGES, SIM_MESSAGES, datagrams

from groundstation.client import GroundStation
from inprocess import mission_through
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.signing import key_from_passphrase, load_key_file
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

COUNT = 1500


def _send(
    address: tuple[str, int], seed: int, names: tuple[str, ...], *, system_id: int = 255, key: bytes | None = None
) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for index, data in enumerate(datagrams(seed, names, COUNT, system_id=system_id, key=key)):
            sock.sendto(data, address)
            if index % 100 == 0:
                time.sleep(0.01)  # a burst the socket buffers hold: the datagrams are handled, not dropped


def test_no_datagram_ends_a_process_and_the_mission_survives(tmp_path):
    gcs = GroundStation.listen()
    try:
        with (
            running_sitl("--speedup", "5", truth=False) as sim,
            running_autopilot(sim_port=sim.port, gcs_port=gcs.address[1], state_file=tmp_path / "state.json") as ap,
        ):
            gcs.connect(timeout_s=30)
            mission = list(mission_through([(40.0, 40.0), (80.0, 10.0)]))
            assert gcs.upload_mission(mission) == M.MAV_MISSION_ACCEPTED
            # Everything, clears and counts included, into the vehicle's ground-station port ...
            _send(("127.0.0.1", ap.port), 1, GCS_MESSAGES)
            # ... and into the simulator, from a second sender claiming to be the autopilot.
            _send(sim.address, 2, SIM_MESSAGES, system_id=1)
            assert ap.process.poll() is None and sim.process.poll() is None, ap.stderr() + sim.stderr()
            # Mission intact under everything but a clear: MISSION_CLEAR_ALL and a MISSION_COUNT of 0 clear by
            # design, so the second round leaves them out. (An upload the fuzzer began holds the protocol, DENIED
            # to others, until it times out after 8 s: as it should.)
            deadline = time.monotonic() + 20
            while gcs.upload_mission(mission) != M.MAV_MISSION_ACCEPTED:
                assert time.monotonic() < deadline
                time.sleep(1.0)
            careful = tuple(name for name in GCS_MESSAGES if name not in ("MISSION_CLEAR_ALL", "MISSION_COUNT"))
            _send(("127.0.0.1", ap.port), 3, careful)
            time.sleep(1.0)
            assert ap.process.poll() is None and sim.process.poll() is None
            assert gcs.get_parameter("NAV_ACCEPT_M", timeout_s=10) > 0
            assert [(i.x, i.y) for i in gcs.download(timeout_s=20)] == [(i.x, i.y) for i in mission]
            assert "Traceback" not in ap.stderr() and "Traceback" not in sim.stderr()
            # The handlers themselves were total: the last line of defence never had to catch anything.
            assert not [text for text in gcs.statustexts if "not handled" in text]
            assert "not handled" not in ap.stderr()
    finally:
        gcs.close()


def test_a_keyed_vehicle_survives_signed_unsigned_and_wrongly_signed_frames(tmp_path):
    """With a fixed key: frames signed with it reach every handler (SETUP_SIGNING included, refused: the key
    is the file's); unsigned and wrongly signed ones stop at the signature check. The keyed ground station
    is still answered."""
    key_file = tmp_path / "key.txt"
    key_file.write_text("fuzzing passphrase\n")
    key = load_key_file(key_file)
    gcs = GroundStation.listen()
    gcs.sign_with(key)
    try:
        with running_autopilot(
            sim_port=9,
            gcs_port=gcs.address[1],
            state_file=tmp_path / "state.json",
            extra=("--signing-key", str(key_file)),
        ) as ap:
            gcs.connect(timeout_s=30)
            _send(("127.0.0.1", ap.port), 4, SIGNED_GCS_MESSAGES, key=key)
            _send(("127.0.0.1", ap.port), 5, SIGNED_GCS_MESSAGES, key=key_from_passphrase("not the key at all"))
            _send(("127.0.0.1", ap.port), 6, SIGNED_GCS_MESSAGES)
            time.sleep(1.0)
            assert ap.process.poll() is None, ap.stderr()
            assert gcs.get_parameter("NAV_ACCEPT_M", timeout_s=10) > 0
            assert gcs.stats.refused == 0 and gcs.vehicle_signs  # all it hears is signed with the key
            assert "Traceback" not in ap.stderr() and "not handled" not in ap.stderr()
    finally:
        gcs.close()
