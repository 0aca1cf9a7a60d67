"""Start the real `sitl` process on ephemeral loopback ports, talk to it, always stop it."""

from __future__ import annotations

import contextlib
import dataclasses
import socket
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from runner.children import Child, ChildFailed, start_child
from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.simlink import ActuatorCommand, encode_actuators, encode_heartbeat

START_TIMEOUT_S = 60.0


@dataclasses.dataclass
class SitlProcess:
    child: Child
    port: int
    truth_port: int | None

    @property
    def process(self) -> subprocess.Popen:
        return self.child.process

    @property
    def address(self) -> tuple[str, int]:
        return ("127.0.0.1", self.port)

    def stderr(self) -> str:
        return self.child.stderr_path.read_text()

    def stop(self, timeout_s: float = 10.0) -> int:
        """SIGTERM by PID, then SIGKILL if it does not go; returns the exit code."""
        return self.child.stop(timeout_s)


@contextlib.contextmanager
def running(command: list[str], patterns: dict[str, str]) -> Iterator[tuple[Child, dict[str, int]]]:
    """Start a process (the scenario runner's way: runner.children), wait until its stdout has matched
    every pattern (one int group each), yield (the child, {name: value}); always stop it by PID."""
    try:
        child, found_values = start_child(command[2], command, patterns, timeout_s=START_TIMEOUT_S)
    except ChildFailed as err:
        raise RuntimeError(str(err)) from None
    try:
        yield child, found_values
    finally:
        child.stop()


@contextlib.contextmanager
def running_sitl(*args: str, truth: bool = True) -> Iterator[SitlProcess]:
    command = [sys.executable, "-m", "sitl", "--port", "0", *(["--truth-port", "0"] if truth else []), *args]
    patterns = {"port": r"listening on udp:127\.0\.0\.1:(\d+)"}
    if truth:
        patterns["truth"] = r"truth on udp:127\.0\.0\.1:(\d+)"
    with running(command, patterns) as (child, ports):
        yield SitlProcess(child, ports["port"], ports.get("truth"))


@contextlib.contextmanager
def running_autopilot(*, sim_port: int, gcs_port: int, state_file: Path | str, extra: tuple[str, ...] = ()):
    """state_file: a path, or '' for none (nothing persists)."""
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
    with running(command, {"gcs": r"gcs link on udp:127\.0\.0\.1:(\d+)"}) as (child, ports):
        yield SitlProcess(child, ports["gcs"], None)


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
