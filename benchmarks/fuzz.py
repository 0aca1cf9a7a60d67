"""Process-level fuzzing: 10^5 hostile datagrams (tests/fuzz.py) into each process; exits, answers, memory.

    python benchmarks/fuzz.py [--count 100000] [--seed 1] [--signed]

Starts `sitl` and `autopilot` on loopback, uploads a mission, then sends COUNT datagrams of every message
type the vehicle's ground-station port handles (clears left out, so the mission must survive) and COUNT
into the simulator from a second sender; prints the datagrams sent, whether each process is alive, whether
the vehicle still answers with its mission intact, and the resident memory of each before and after.
"""

from __future__ import annotations

import argparse
import socket
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from fuzz import GCS_MESSAGES, SIGNED_GCS_MESSAGES, SIM_MESSAGES, datagrams

from groundstation.client import GroundStation
from inprocess import mission_through
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.signing import load_key_file
from sitl_harness import running_autopilot, running_sitl


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def send(address, seed: int, names, count: int, system_id: int, key: bytes | None = None) -> float:
    start = time.perf_counter()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for index, data in enumerate(datagrams(seed, names, count, system_id=system_id, key=key)):
            sock.sendto(data, address)
            if index % 100 == 0:
                time.sleep(0.01)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--signed",
        action="store_true",
        help="a vehicle keyed with --signing-key; the datagrams signed with its key (so they reach the handlers, "
        "SETUP_SIGNING included) and this ground station too",
    )
    args = parser.parse_args()
    gcs = GroundStation.listen()
    folder = Path(tempfile.mkdtemp())
    state = folder / "state.json"
    key, extra, names = None, (), GCS_MESSAGES
    if args.signed:
        (folder / "key.txt").write_text("fuzzing benchmark passphrase\n")
        key, extra, names = (
            load_key_file(folder / "key.txt"),
            ("--signing-key", str(folder / "key.txt")),
            SIGNED_GCS_MESSAGES,
        )
        gcs.sign_with(key)
    with (
        running_sitl("--speedup", "5", truth=False) as sim,
        running_autopilot(sim_port=sim.port, gcs_port=gcs.address[1], state_file=state, extra=extra) as ap,
    ):
        gcs.connect(timeout_s=30)
        mission = list(mission_through([(40.0, 40.0), (80.0, 10.0)]))
        assert gcs.upload_mission(mission) == M.MAV_MISSION_ACCEPTED
        before = rss_mib(ap.process.pid), rss_mib(sim.process.pid)
        careful = tuple(n for n in names if n not in ("MISSION_CLEAR_ALL", "MISSION_COUNT"))
        wall_ap = send(("127.0.0.1", ap.port), args.seed, careful, args.count, 255, key)
        wall_sim = send(sim.address, args.seed + 1, SIM_MESSAGES, args.count, 1)
        time.sleep(2.0)
        after = rss_mib(ap.process.pid), rss_mib(sim.process.pid)
        alive = ap.process.poll() is None, sim.process.poll() is None
        answers = gcs.get_parameter("NAV_ACCEPT_M", timeout_s=10) > 0
        intact = [(i.x, i.y) for i in gcs.download(timeout_s=20)] == [(i.x, i.y) for i in mission]
        unhandled = sum("not handled" in text for text in gcs.statustexts)
    gcs.close()
    print(
        f"autopilot: {args.count} datagrams in {wall_ap:.1f} s, alive {alive[0]}, answers {answers}, "
        f"mission intact {intact}, handler errors {unhandled}, RSS {before[0]:.1f} -> {after[0]:.1f} MiB"
    )
    print(
        f"sitl:      {args.count} datagrams in {wall_sim:.1f} s, alive {alive[1]}, "
        f"RSS {before[1]:.1f} -> {after[1]:.1f} MiB"
    )
    return 0 if all(alive) and answers and intact else 1


if __name__ == "__main__":
    sys.exit(main())
