"""Interoperability: the real MAVProxy (from PyPI) loads a QGC WPL 110 waypoint file and a fence file,
sets AUTO and arms our autopilot, unmodified, and the boat sails the mission."""

import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from autopilot.params import ParameterTable
from groundstation.formats.wpl import format_wpl
from inprocess import HOME, home_item, waypoint
from sailcommon.gcslink import MissionItem
from sailcommon.mavlink_setup import mavlink
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

M = mavlink
MAVPROXY = shutil.which("mavproxy.py") or str(Path(sys.executable).parent / "mavproxy.py")


class MavProxy:
    def __init__(self, port: int, workdir: Path) -> None:
        self.process = subprocess.Popen(
            [
                sys.executable,
                MAVPROXY,
                f"--master=udpin:127.0.0.1:{port}",
                "--aircraft=test",
                f"--state-basedir={workdir}",
                "--moddebug=0",
            ],
            cwd=workdir,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.output: list[str] = []
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self) -> None:
        for line in self.process.stdout:
            self.lines.put(line)

    def send(self, command: str) -> None:
        self.process.stdin.write(command + "\n")
        self.process.stdin.flush()

    def expect(self, text: str, timeout_s: float = 30.0) -> None:
        deadline = time.monotonic() + timeout_s
        if any(text in line for line in self.output):
            return
        while time.monotonic() < deadline:
            try:
                line = self.lines.get(timeout=0.2)
            except queue.Empty:
                continue
            self.output.append(line)
            if text in line:
                return
        raise AssertionError(f"MAVProxy never printed {text!r}; it printed:\n{''.join(self.output[-40:])}")

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is a test dependency: pip install '.[test]'")
def test_mavproxy_loads_waypoints_and_fence_sets_auto_and_arms(tmp_path):
    waypoints = tmp_path / "mission.txt"
    waypoints.write_text(format_wpl([home_item(), waypoint(1, 40, 40), waypoint(2, 80, 10), waypoint(3, 20, -10)]))
    lat, lon, _ = HOME.to_geodetic(-60.0, -60.0, 0.0)
    fence = tmp_path / "fence.txt"
    fence.write_text(
        format_wpl(
            [
                MissionItem(
                    seq=0,
                    frame=M.MAV_FRAME_GLOBAL_INT,
                    command=M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
                    param1=15.0,
                    x=int(round(lat * 1e7)),
                    y=int(round(lon * 1e7)),
                )
            ]
        )
    )
    gcs_port = _free_udp_port()
    with (
        running_sitl("--wind", "5@-135", "--lockstep", "--seed", "2", truth=False) as sitl,
        running_autopilot(sim_port=sitl.port, gcs_port=gcs_port, state_file=tmp_path / "state.json"),
    ):
        proxy = MavProxy(gcs_port, tmp_path)
        try:
            proxy.expect("Detected vehicle 1:1")
            detected = time.monotonic()
            # Our NAK to its MAVLink FTP request sends it straight to the parameter protocol (else ~11 s).
            proxy.expect(f"Received {len(ParameterTable.names())} parameters", timeout_s=30)
            assert time.monotonic() - detected < 8.0, "MAVProxy waited for its FTP timeout"
            proxy.expect("HOLD>")  # the mode display knows our modes
            proxy.send(f"wp load {waypoints}")
            proxy.expect("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
            proxy.send(f"fence load {fence}")
            proxy.expect("Got MISSION_ACK: TYPE_FENCE: ACCEPTED")
            proxy.send("mode AUTO")
            proxy.expect("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED")
            deadline = time.monotonic() + 30
            while True:  # the pre-arm checks wait for GPS and wind
                proxy.send("arm throttle")
                try:
                    proxy.expect("Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", timeout_s=2)
                    break
                except AssertionError:
                    assert time.monotonic() < deadline, "MAVProxy could not arm the vehicle"
            proxy.expect("Reached waypoint #3", timeout_s=120)
            assert not any("Arming checks disabled" in line for line in proxy.output)  # ARMING_CHECK = 1
            assert not any("fence breach" in line for line in proxy.output)
        finally:
            proxy.stop()


def _free_udp_port() -> int:
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    sock.close()
    return port


@pytest.mark.skipif(not Path(MAVPROXY).exists(), reason="MAVProxy is a test dependency: pip install '.[test]'")
def test_mavproxy_keys_our_vehicle_and_both_ground_stations_talk_signed(tmp_path, capsys):
    """MAVProxy's `signing setup PASSPHRASE` keys the vehicle; its own signed commands are obeyed; our
    `groundstation` with the same passphrase is answered, and without it is told the vehicle signs."""
    from groundstation.cli import main as groundstation

    key_file = tmp_path / "key.txt"
    key_file.write_text("sailingpassphrase\n")
    gcs_port = _free_udp_port()
    with running_autopilot(sim_port=9, gcs_port=gcs_port, state_file=tmp_path / "state.json") as autopilot:
        proxy = MavProxy(gcs_port, tmp_path)
        try:
            proxy.expect("Detected vehicle 1:1")
            proxy.expect("HOLD>")
            proxy.send("signing setup sailingpassphrase")
            proxy.expect("Sent secret_key")
            ours = ["--connect", f"udpout:127.0.0.1:{autopilot.port}", "--timeout", "10"]
            assert groundstation([*ours, "--signing-key", str(key_file), "param", "get", "NAV_ACCEPT_M"]) == 0
            assert "NAV_ACCEPT_M" in capsys.readouterr().out
            # Unsigned, over its own port: refused, so not answered at all (nothing to strangers but telemetry
            # to its --gcs targets), and the ground station says what may be wrong.
            assert groundstation([*ours, "--timeout", "3", "param", "get", "NAV_ACCEPT_M"]) == 2
            assert "signed with its key" in capsys.readouterr().err
            proxy.send("mode LOITER")  # signed by MAVProxy with the key it set up
            proxy.expect("Got COMMAND_ACK: DO_SET_MODE: ACCEPTED")
            proxy.send("signing remove")
            proxy.expect("Signing off")
        finally:
            proxy.stop()
