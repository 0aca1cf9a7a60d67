"""Lockstep real-time factor of `sitl` over UDP, with a minimal client answering every frame.

    python benchmarks/sitl_lockstep.py [--duration 600] [--rate 10]

Starts the real `sitl --lockstep` process on an ephemeral loopback port; the
client (one UDP socket, pymavlink's generated MAVLink class, no mavutil)
answers each frame's ATTITUDE with a HIL_ACTUATOR_CONTROLS for that time,
holding a fixed helm, at the frame rate (10 Hz by default, the autopilot's
control rate). Prints simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import os
import re
import socket
import subprocess
import sys
import time

from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.simlink import ActuatorCommand, encode_actuators, encode_heartbeat


def start_sitl(*extra: str) -> tuple[subprocess.Popen, int]:
    process = subprocess.Popen(
        [sys.executable, "-m", "sitl", "--port", "0", *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    assert process.stdout is not None
    line = process.stdout.readline()
    found = re.search(r"udp:127\.0\.0\.1:(\d+)", line)
    if not found:
        process.kill()
        raise RuntimeError(f"sitl did not start: {line!r}")
    return process, int(found[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 600)")
    parser.add_argument("--rate", type=float, default=10.0, help="frame and control rate, Hz (default 10)")
    args = parser.parse_args()
    process, port = start_sitl(
        "--lockstep",
        "--wind",
        "5@-90",
        "--seed",
        "1",
        "--rate",
        f"{args.rate:g}",
        "--duration",
        f"{args.duration:g}",
        "--status-interval",
        "3600",
    )
    try:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(10.0)
        link = new_link(system_id=1, component_id=mavlink.MAV_COMP_ID_AUTOPILOT1)
        sim = ("127.0.0.1", port)
        sock.sendto(pack(link, encode_heartbeat(link)), sim)  # speak first
        frames = 0
        start = time.perf_counter()
        last_answer = start
        last_time_us = 0
        period_us = round(1e6 / args.rate)
        while last_time_us + period_us < args.duration * 1e6:
            data, _ = sock.recvfrom(65535)
            for message in new_link(system_id=1, component_id=1).parse_buffer(data) or []:
                if message.get_type() == "ATTITUDE":
                    last_time_us = message.time_boot_ms * 1000
                    command = ActuatorCommand(time_usec=last_time_us, rudder_norm=0.05, sail_norm=0.5, lockstep=True)
                    sock.sendto(pack(link, encode_actuators(link, command)), sim)
                    frames += 1
                    last_answer = time.perf_counter()
        elapsed = last_answer - start
        process.wait(timeout=10)
        simulated_s = last_time_us * 1e-6
        print(f"machine: {os.uname().machine}, Python {sys.version.split()[0]}")
        print(
            f"lockstep over UDP loopback, {args.rate:g} Hz frames, {frames} frames answered: "
            f"{simulated_s:.1f} s simulated in {elapsed:.2f} s wall = {simulated_s / elapsed:,.0f}x real time "
            f"({elapsed / max(frames, 1) * 1e6:.0f} us per frame round trip)"
        )
    finally:
        if process.poll() is None:
            process.terminate()
            try:
                process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                process.kill()


if __name__ == "__main__":
    main()
