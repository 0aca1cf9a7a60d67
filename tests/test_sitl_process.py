"""The `sitl` process over UDP, driven by plain pymavlink clients."""

import math
import os
import re
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

os.environ["MAVLINK20"] = "1"  # before mavutil is imported: MAVLink 2 framing

from pymavlink import mavutil

from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import mavlink, new_link
from sailcommon.simlink import TRUTH_FIELDS, ActuatorCommand, decode_named_value, encode_actuators
from sitl_harness import RawClient, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

HOME = LocalFrame(47.2667, 8.6667, 0.0)
BEAM = ("--wind", "5@-90", "--heading", "90")  # wind from the north, boat heading east: a beam reach


def test_sensors_arrive_with_documented_fields_and_units():
    with running_sitl(*BEAM, "--noise", "0", "--speedup", "5", "--duration", "30") as sitl:
        connection = mavutil.mavlink_connection(
            f"udpout:127.0.0.1:{sitl.port}", source_system=1, dialect="ardupilotmega"
        )
        try:
            connection.mav.heartbeat_send(mavlink.MAV_TYPE_SURFACE_BOAT, mavlink.MAV_AUTOPILOT_GENERIC, 0, 0, 0)
            seen = {}
            deadline = time.monotonic() + 20
            while len(seen) < 5 and time.monotonic() < deadline:
                message = connection.recv_match(blocking=True, timeout=2)
                if message is None:
                    continue
                kind = message.get_type()
                if kind == "NAMED_VALUE_FLOAT":
                    kind = decode_named_value(message)[0]
                seen.setdefault(kind, message)
        finally:
            connection.close()
    assert {"HEARTBEAT", "HIL_GPS", "ATTITUDE", "AWA_RAD", "AWS_M_S"} <= set(seen), seen.keys()
    gps = seen["HIL_GPS"]
    assert gps.fix_type == 3 and gps.satellites_visible >= 6
    assert HOME.to_local(gps.lat * 1e-7, gps.lon * 1e-7)[:2] == pytest.approx((0.0, 0.0), abs=0.5)
    attitude = seen["ATTITUDE"]
    assert attitude.yaw == pytest.approx(math.pi / 2, abs=0.05)  # heading east, NED radians
    assert seen["HIL_GPS"].get_srcSystem() == 1 and seen["HIL_GPS"].get_srcComponent() == mavlink.MAV_COMP_ID_PERIPHERAL
    # Wind from the north on a boat heading east comes from the port beam: -90 deg, clockwise positive.
    assert decode_named_value(seen["AWA_RAD"])[2] == pytest.approx(-math.pi / 2, abs=0.2)
    assert decode_named_value(seen["AWS_M_S"])[2] == pytest.approx(5.0, abs=0.5)
    heartbeat = seen["HEARTBEAT"]
    assert heartbeat.type == mavlink.MAV_TYPE_GENERIC


def heading_after(rudder_norm: float, seconds: float = 40.0) -> list[float]:
    with running_sitl(*BEAM, "--noise", "0", "--lockstep", "--seed", "1") as sitl:
        client = RawClient(sitl.address)
        try:
            client.hello()
            frames = client.lockstep(int(seconds * 10), lambda t, m: (rudder_norm if t > 20e6 else 0.0, 0.55))
        finally:
            client.close()
    return [m.yaw for _, messages in frames for m in messages if m.get_type() == "ATTITUDE"]


def test_commanded_rudder_turns_the_boat_the_right_way():
    """+1 is starboard helm: the compass heading increases; -1 the other way."""
    starboard = np.unwrap(heading_after(+0.5))
    port = np.unwrap(heading_after(-0.5))
    # Same seed, same first 20 s; then the helm differs: starboard helm turns clockwise (compass up).
    assert starboard[199] == port[199]
    assert starboard[250] - port[250] > math.radians(10)
    assert starboard[399] - port[399] > math.radians(90)


def lockstep_stream(seed: str, frames: int = 300) -> list[bytes]:
    args = (
        "--wind",
        "5@45",
        "--waves",
        "0.5@45:20",
        "--gusts",
        "1.0",
        "--shift",
        "10@6@30:5",
        "--lockstep",
        "--seed",
        seed,
    )
    with running_sitl(*args) as sitl:
        client = RawClient(sitl.address)
        try:
            client.hello()
            received = client.lockstep(frames, lambda t, m: (0.1 * math.sin(t * 1e-6), 0.5))
        finally:
            client.close()
    return [data for data, _ in received]


def test_lockstep_with_the_same_seed_is_byte_identical():
    first, second = lockstep_stream("7"), lockstep_stream("7")
    assert len(first) == 300
    assert first == second
    assert lockstep_stream("8") != first


def test_real_time_pacing_within_2_percent_over_10_s():
    with running_sitl(*BEAM, "--duration", "11.5") as sitl:
        client = RawClient(sitl.address)
        try:
            client.hello()
            times = []
            while True:
                _, messages = client.receive()
                for message in messages:
                    if message.get_type() == "ATTITUDE":
                        times.append((message.time_boot_ms * 1e-3, time.monotonic()))
                if times and times[-1][0] - times[0][0] >= 10.0:
                    break
        finally:
            client.close()
    (sim0, wall0), (sim1, wall1) = times[0], times[-1]
    assert (wall1 - wall0) == pytest.approx(sim1 - sim0, rel=0.02)


def test_bad_packets_are_survived_and_the_last_good_command_stays():
    with running_sitl(*BEAM, "--lockstep", "--status-interval", "0.5") as sitl:
        truth = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        truth.bind(("127.0.0.1", 0))
        truth.settimeout(10)
        truth.sendto(b"subscribe", ("127.0.0.1", sitl.truth_port))
        client = RawClient(sitl.address)
        stranger = RawClient(sitl.address, system_id=42)
        try:
            client.hello()
            client.lockstep(5, lambda t, m: (0.5, 0.5))  # a good command: rudder +0.5
            client.send_raw(b"\x00\x01garbage that is not MAVLink")
            client.send_raw(b"\xfd\x09\x00\x00")  # a truncated MAVLink 2 header
            stranger.send(
                encode_actuators(stranger.link, ActuatorCommand(time_usec=0, rudder_norm=-1.0, sail_norm=0.0))
            )
            # NaN and out-of-range answers: the frame is answered, the command refused or clipped.
            client.lockstep(3, lambda t, m: (math.nan, 0.5))
            client.lockstep(2, lambda t, m: (0.5, 7.0))
            time.sleep(1.0)
            rudder_cmds = []
            truth.setblocking(False)
            while True:  # every frame's truth is queued: read them all, keep the latest
                try:
                    data, _ = truth.recvfrom(65535)
                except BlockingIOError:
                    break
                for message in new_link(system_id=255, component_id=0).parse_buffer(data) or []:
                    if message.get_type() == "DEBUG_FLOAT_ARRAY":
                        rudder_cmds.append(message.data[TRUTH_FIELDS.index("rudder_cmd")])
            assert sitl.process.poll() is None  # still running
            client.lockstep(2, lambda t, m: (0.5, 0.5))  # and still answering
        finally:
            client.close()
            stranger.close()
            truth.close()
        assert sitl.stop() == 0
        stderr = sitl.stderr()
    assert rudder_cmds[-1] == pytest.approx(0.5 * 0.6108652381980153, rel=1e-5)  # the last good rudder
    final = [line for line in stderr.splitlines() if line.startswith("sitl stopped")][-1]
    assert re.search(r"[1-9]\d* rejected", final), final
    assert re.search(r"[1-9]\d* clipped", final), final
    assert re.search(r"[1-9]\d* foreign", final), final
    assert re.search(r"[1-9]\d* malformed", final), final
    assert "non-finite controls" in stderr and "ignoring HIL_ACTUATOR_CONTROLS from system 42" in stderr


def test_truth_stream_and_truth_log(tmp_path):
    log_path = tmp_path / "truth.csv"
    with running_sitl(*BEAM, "--lockstep", "--truth-log", str(log_path), "--duration", "5") as sitl:
        truth = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        truth.bind(("127.0.0.1", 0))
        truth.settimeout(10)
        truth.sendto(b"subscribe", ("127.0.0.1", sitl.truth_port))
        time.sleep(0.2)
        client = RawClient(sitl.address)
        kinds = set()
        try:
            client.hello()
            client.lockstep(50, lambda t, m: (0.0, 0.5))
            for _ in range(4):
                data, _ = truth.recvfrom(65535)
                kinds |= {m.get_type() for m in new_link(system_id=255, component_id=0).parse_buffer(data) or []}
        finally:
            client.close()
            truth.close()
        sitl.process.wait(timeout=20)  # --duration ends the run by itself
        assert sitl.process.returncode == 0
    assert {"DEBUG_FLOAT_ARRAY", "HIL_STATE_QUATERNION"} <= kinds
    lines = log_path.read_text().splitlines()
    assert lines[0].split(",") == ["t_s", *TRUTH_FIELDS]
    assert len(lines) == 1 + 50
    assert float(lines[-1].split(",")[0]) == pytest.approx(4.9)


def test_sigterm_stops_cleanly_and_says_so():
    with running_sitl(*BEAM) as sitl:
        time.sleep(0.5)
        assert sitl.stop() == 0
        assert "sitl stopped" in sitl.stderr()


@pytest.mark.parametrize(
    "args, message",
    [
        (["--wind", "5"], "not in the form SPEED@DIR"),
        (["--wind=-5@10"], "wind speed must be 0-20 m/s"),
        (["--waves", "0.5@45:0"], "Wave.length_m must be"),
        (["--rate", "3"], "whole-millisecond period"),
        (["--speedup", "0"], "speedup must be > 0"),
        (["--home", "95,8"], "home latitude"),
        (["--truth-log", "x.parquet"], None),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_options_are_refused_with_a_message(args, message, tmp_path):
    result = subprocess.run(  # in a temporary folder: the parquet case writes its file there
        [sys.executable, "-m", "sitl", "--port", "0", "--duration", "0.1", *args],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=tmp_path,
    )
    if message is None:  # parquet works where pyarrow is installed, else says how to get it
        assert result.returncode == 0 or "needs pyarrow" in result.stderr
        return
    assert result.returncode == 2, result.stderr
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_port_in_use_is_a_message():
    blocker = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    blocker.bind(("127.0.0.1", 0))
    try:
        port = blocker.getsockname()[1]
        result = subprocess.run(
            [sys.executable, "-m", "sitl", "--port", str(port)], capture_output=True, text=True, timeout=60
        )
    finally:
        blocker.close()
    assert result.returncode == 1
    assert f"cannot bind udp 127.0.0.1:{port}" in result.stderr


def test_when_commands_stop_the_last_ones_are_held_and_it_says_so_once():
    with running_sitl(*BEAM, "--speedup", "4", "--status-interval", "60") as sitl:
        client = RawClient(sitl.address)
        try:
            client.hello()
            for _ in range(5):  # a few commands, then silence
                _, messages = client.receive()
                if any(m.get_type() == "ATTITUDE" for m in messages):
                    client.send(
                        encode_actuators(client.link, ActuatorCommand(time_usec=0, rudder_norm=0.2, sail_norm=0.5))
                    )
            time.sleep(3.0)
        finally:
            client.close()
        assert sitl.stop() == 0
        stderr = sitl.stderr()
    assert stderr.count("no actuator commands for 1.0 s: holding rudder 7.0 deg, sail 45.0 deg") == 1
