"""Start the real `sitl` process on ephemeral loopback ports, talk to it, always stop it."""

from __future__ import annotations

import contextlib
import dataclasses
import queue
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.simlink import ActuatorCommand, encode_actuators, encode_heartbeat

START_TIMEOUT_S = 60.0


@dataclasses.dataclass
class SitlProcess:
    process: subprocess.Popen
    port: int
    truth_port: int | None
    stderr_path: Path

    @property
    def address(self) -> tuple[str, int]:
        return ("127.0.0.1", self.port)

    def stderr(self) -> str:
        return self.stderr_path.read_text()

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM by PID, then SIGKILL if it does not go; returns the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=timeout_s)
        return self.process.returncode


@contextlib.contextmanager
def running(command: list[str], patterns: dict[str, str]) -> Iterator[tuple[subprocess.Popen, dict[str, int], Path]]:
    """Start a process, wait until its stdout has matched every pattern (one int group each),
    yield (process, {name: value}, stderr path); always stop it by PID at the end."""
    with tempfile.NamedTemporaryFile("w", prefix="process-stderr-", suffix=".log", delete=False) as stderr_file:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=stderr_file, text=True)
        try:
            found_values: dict[str, int] = {}
            deadline = time.monotonic() + START_TIMEOUT_S
            assert process.stdout is not None
            # A thread reads stdout: select() on a buffered pipe misses lines already in the buffer.
            lines: queue.Queue[str] = queue.Queue()
            threading.Thread(target=_pump, args=(process.stdout, lines), daemon=True).start()
            while len(found_values) < len(patterns):
                try:
                    line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
                except queue.Empty:
                    raise TimeoutError(
                        f"{command[2]} did not start within {START_TIMEOUT_S} s: {Path(stderr_file.name).read_text()}"
                    ) from None
                if not line:
                    raise RuntimeError(f"{command[2]} exited at start: {Path(stderr_file.name).read_text()}")
                for name, pattern in patterns.items():
                    if found := re.search(pattern, line):
                        found_values[name] = int(found[1])
            yield process, found_values, Path(stderr_file.name)
        finally:
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    process.kill()
                    process.wait(timeout=10)


@contextlib.contextmanager
def running_sitl(*args: str, truth: bool = True) -> Iterator[SitlProcess]:
    command = [sys.executable, "-m", "sitl", "--port", "0", *(["--truth-port", "0"] if truth else []), *args]
    patterns = {"port": r"listening on udp:127\.0\.0\.1:(\d+)"}
    if truth:
        patterns["truth"] = r"truth on udp:127\.0\.0\.1:(\d+)"
    with running(command, patterns) as (process, ports, stderr_path):
        yield SitlProcess(process, ports["port"], ports.get("truth"), stderr_path)


@contextlib.contextmanager
def running_autopilot(*, sim_port: int, gcs_port: int, state_file: Path, extra: tuple[str, ...] = ()):
    command = [
        sys.executable,
        "-m",
        "autopilot",
        "--udp",
        f"127.0.0.1:{sim_port}",
        "--gcs",
        f"127.0.0.1:{gcs_port}",
        "--state-file",
        str(state_file),
        *extra,
    ]
    with running(command, {"gcs": r"gcs link on udp:127\.0\.0\.1:(\d+)"}) as (process, ports, stderr_path):
        yield SitlProcess(process, ports["gcs"], None, stderr_path)


def _pump(stream, lines: queue.Queue[str]) -> None:
    for line in stream:
        lines.put(line)
    lines.put("")


class RawClient:
    """A minimal autopilot side: one UDP socket and pymavlink's generated MAVLink class."""

    def __init__(self, sim: tuple[str, int], *, system_id: int = 1, timeout_s: float = 10.0) -> None:
        self.sim = sim
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(timeout_s)
        self.link = new_link(system_id=system_id, component_id=mavlink.MAV_COMP_ID_AUTOPILOT1)

    def close(self) -> None:
        self.sock.close()

    def send(self, message: mavlink.MAVLink_message) -> None:
        self.sock.sendto(pack(self.link, message), self.sim)

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, self.sim)

    def hello(self) -> None:
        self.send(encode_heartbeat(self.link))

    def receive(self) -> tuple[bytes, list[mavlink.MAVLink_message]]:
        data, _ = self.sock.recvfrom(65535)
        return data, new_link(system_id=255, component_id=0).parse_buffer(data) or []

    def lockstep(self, frames: int, command: Callable[[int, list], tuple[float, float]]) -> list[tuple[bytes, list]]:
        """Answer `frames` frames; command(time_usec, messages) -> (rudder_norm, sail_norm)."""
        received = []
        while len(received) < frames:
            data, messages = self.receive()
            attitude = [m for m in messages if m.get_type() == "ATTITUDE"]
            if not attitude:
                continue
            received.append((data, messages))
            time_usec = attitude[-1].time_boot_ms * 1000
            rudder, sail = command(time_usec, messages)
            self.send(
                encode_actuators(
                    self.link, ActuatorCommand(time_usec=time_usec, rudder_norm=rudder, sail_norm=sail, lockstep=True)
                )
            )
        return received
