"""Flood: hostile datagrams into each process, its resident memory traced as they go, the vehicle answering.

    python benchmarks/flood.py [--datagrams 1000000] [--every 100000] [--process autopilot|sitl|both]

Starts `sitl` and `autopilot` (real time, nothing kept: --state-file '') and sends each process the hostile
datagrams of the suite's fuzzer (tests/fuzz.py: 60 % whole messages with wild field values, the rest
truncated, with a bad CRC, or noise): the ground-station messages into the autopilot's ground-station port
(SETUP_SIGNING left out: from this host it would key the vehicle, which then refuses the rest unread), the
simulator's messages into sitl's port. They go in batches of 500. After each batch a probe must be answered:
the autopilot's PARAM_VALUE for a PARAM_REQUEST_READ, or sitl's next frame reaching the autopilot (its
ATTITUDE time advancing in the autopilot's telemetry). So every datagram has been read before the next batch,
and a process that stops answering ends the run.

Prints, every --every datagrams: the count, each process's resident memory (MiB, VmRSS) and the probe's
round trip. Then the growth after the warm-up (the first --every datagrams: one-time growth, such as a planner
kind built when a parameter selects it) to the end, per process. Goal (issue 25): <= 5 MB.
"""

from __future__ import annotations

import argparse
import socket
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))  # the suite's fuzzer: one generator of hostile datagrams

from fuzz import GCS_MESSAGES, SIM_MESSAGES, datagrams  # noqa: E402

from runner.children import start_child  # noqa: E402
from sailcommon.gcslink import param_id_text  # noqa: E402
from sailcommon.mavlink_setup import new_link, pack  # noqa: E402

BATCH = 500
PROBE_TIMEOUT_S = 60.0
SLOW_PROBE_MS = 1000.0
"""a probe slower than this is printed with what the vehicle said meanwhile"""


def rss_mib(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


class Listener:
    """Where the autopilot sends its telemetry; answers probes."""

    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        # The vehicle answers every hostile command to us too (a ground station it sends to): room for a batch's.
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.reader = new_link(system_id=255, component_id=190)
        self.frame_ms = 0
        self.texts: list[str] = []
        """the newest sensor time the autopilot's ATTITUDE has carried"""

    def until(self, condition, *, what: str, resend=None) -> float:
        """Read until a message meets the condition; resend() (a probe) again every second meanwhile, as a
        ground station re-sends a request whose answer was lost. -> how long it took, ms."""
        start = next_resend = time.monotonic()
        while time.monotonic() - start < PROBE_TIMEOUT_S:
            if resend is not None and time.monotonic() >= next_resend:
                resend()
                next_resend += 1.0
            try:
                data, _ = self.sock.recvfrom(65535)
            except TimeoutError:
                continue
            for message in self.reader.parse_buffer(data) or []:
                if message.get_type() == "STATUSTEXT":
                    self.texts = [*self.texts[-4:], message.text]
                if message.get_type() == "ATTITUDE":
                    self.frame_ms = max(self.frame_ms, int(message.time_boot_ms))
                if message.get_type() != "BAD_DATA" and condition(message):
                    return (time.monotonic() - start) * 1e3
        raise SystemExit(f"flood: no {what} within {PROBE_TIMEOUT_S:g} s: the process stopped answering")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--datagrams", type=int, default=1_000_000, help="per process")
    parser.add_argument("--every", type=int, default=100_000, help="datagrams between two trace lines")
    parser.add_argument("--process", choices=("autopilot", "sitl", "both"), default="both")
    args = parser.parse_args()
    listener = Listener()
    sitl, sitl_ports = start_child(
        "sitl", [sys.executable, "-m", "sitl", "--port", "0"], {"port": r"listening on udp:127\.0\.0\.1:(\d+)"}
    )
    autopilot, ap_ports = start_child(
        "autopilot",
        [
            sys.executable, "-m", "autopilot", "--udp", f"127.0.0.1:{sitl_ports['port']}",
            "--gcs", f"127.0.0.1:{listener.port}", "--state-file", "",
        ],
        {"gcs": r"gcs link on udp:127\.0\.0\.1:(\d+)"},
    )  # fmt: skip
    gcs = new_link(system_id=255, component_id=190)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sender.bind(("127.0.0.1", 0))
    pids = {"sitl": sitl.pid, "autopilot": autopilot.pid}
    hostile = tuple(name for name in GCS_MESSAGES if name != "SETUP_SIGNING")
    try:
        listener.until(lambda m: m.get_type() == "ATTITUDE", what="telemetry")
        targets = ("autopilot", "sitl") if args.process == "both" else (args.process,)
        for target in targets:
            port = ap_ports["gcs"] if target == "autopilot" else sitl_ports["port"]
            names = hostile if target == "autopilot" else SIM_MESSAGES
            trace = []
            print(f"# {target} (pid {pids[target]}): {args.datagrams} hostile datagrams into udp:127.0.0.1:{port}")
            print("| datagrams | " + " | ".join(f"{name} MiB" for name in pids) + " | probe ms |")
            print("|---|" + "---|" * len(pids) + "---|")
            sent = 0
            for data in datagrams(17 if target == "autopilot" else 23, names, args.datagrams):
                sender.sendto(data, ("127.0.0.1", port))
                sent += 1
                if sent % BATCH and sent != args.datagrams:
                    continue
                if target == "autopilot":

                    def probe() -> None:
                        request = gcs.param_request_read_encode(1, 1, b"NAV_ACCEPT_M", -1)
                        sender.sendto(pack(gcs, request), ("127.0.0.1", ap_ports["gcs"]))

                    ms = listener.until(
                        lambda m: m.get_type() == "PARAM_VALUE" and param_id_text(m.param_id) == "NAV_ACCEPT_M",
                        what="PARAM_VALUE",
                        resend=probe,
                    )
                else:  # a frame sitl made after the batch: its loop read the batch and goes on
                    before = listener.frame_ms
                    ms = listener.until(
                        lambda m, before=before: m.get_type() == "ATTITUDE" and m.time_boot_ms > before + 100,
                        what="a new frame through the autopilot",
                    )
                if ms > SLOW_PROBE_MS:
                    print(f"# slow probe at {sent}: {ms:.0f} ms; the vehicle said: {' | '.join(listener.texts)}")
                if sent % args.every == 0 or sent == args.datagrams:
                    rss = {name: rss_mib(pid) for name, pid in pids.items()}
                    trace.append((sent, rss))
                    cells = " | ".join(f"{rss[name]:.1f}" for name in pids)
                    print(f"| {sent} | {cells} | {ms:.0f} |", flush=True)
            warm, last = trace[0][1], trace[-1][1]
            growth = ", ".join(f"{name} {last[name] - warm[name]:+.1f} MiB" for name in pids)
            print(f"# {target}: growth after the first {trace[0][0]} datagrams: {growth}\n", flush=True)
    finally:
        sender.close()
        autopilot.stop()
        sitl.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
