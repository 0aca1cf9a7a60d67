"""The `groundstation` command against the real `sitl` and `autopilot` processes over loopback:
plan round trips in every format, refusals with their decoded reasons, commands, parameters,
status, and the errors a user meets first (no vehicle, a malformed file)."""

import json
import re
import socket
import subprocess
import sys
import time

import pytest

from groundstation.cli import main
from groundstation.formats import load_plan
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

UPWIND = """
[home]
lat_deg = 47.2667
lon_deg = 8.6667
[[waypoints]]
x_m = 40.0
y_m = 40.0
acceptance_radius_m = 5.0
[[waypoints]]
x_m = 80.0
y_m = 10.0
"""


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    """sitl + autopilot sending to a port the CLI listens on; -> the --connect argument. The simulator
    runs in real time: these tests exercise the protocols (a lockstep run would race ahead and take a
    core from the test), and nothing they assert depends on how far the boat has sailed. The boat starts
    on a beam reach (heading 135, the wind from 45), so it has way on when it is armed."""
    port = _free_udp_port()
    state = tmp_path_factory.mktemp("vehicle") / "state.json"
    with (
        running_sitl("--wind", "5@-135", "--seed", "11", "--heading", "135", truth=False) as sitl,
        running_autopilot(sim_port=sitl.port, gcs_port=port, state_file=state),
    ):
        yield f"udpin:127.0.0.1:{port}"


@pytest.fixture
def sailing_vehicle(tmp_path):
    """sitl and autopilot in lockstep, so the boat sails (and gets out of irons, issue 14) within seconds."""
    port = _free_udp_port()
    with (
        running_sitl("--wind", "5@-135", "--seed", "12", "--lockstep", truth=False) as sitl,
        running_autopilot(sim_port=sitl.port, gcs_port=port, state_file=tmp_path / "state.json", extra=("--lockstep",)),
    ):
        yield f"udpin:127.0.0.1:{port}"


def gs(capsys, connect, *args):
    """Run the command in this process; -> (exit code, stdout, stderr)."""
    code = main(["--connect", connect, "--timeout", "20", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_no_vehicle_is_one_clear_line_and_exit_2():
    port = _free_udp_port()
    start = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "groundstation", "--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1", "status"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "Traceback" not in result.stderr
    assert f"no vehicle heard on udpin:127.0.0.1:{port} within 1 s" in result.stderr
    assert "autopilot --gcs" in result.stderr
    assert time.monotonic() - start < 30


def test_bad_command_lines_and_malformed_files_are_one_line_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[home]\nlat_deg = 47.2\nlon_deg = 8.6\n[[obstacles]]\nx_m = 1\ny_m = 2\nradius_m = -5\n")
    broken = tmp_path / "broken.waypoints"
    broken.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.2\t8.6\t0\t1\n1\t0\t3\t16\t0\t0\n")
    port = _free_udp_port()
    for args, code, message in (
        (["fence", "upload", str(bad)], 2, "bad.toml: obstacles[0].radius_m: must be positive, got -5"),
        (["mission", "upload", str(broken)], 2, "broken.waypoints:3: expected 12 columns"),
        (["mission", "upload", str(tmp_path / "none.plan")], 2, "none.plan: cannot read"),
        (["--bogus", "status"], 2, "unrecognized arguments: --bogus"),
        (["--connect", "radio:/dev/x", "status"], 2, "is not a connection: use udpin:HOST:PORT"),
        (["--connect", "serial:/dev/no-radio", "status"], 2, "cannot open serial:/dev/no-radio:57600"),
        (["goto", "10"], 2, "give X Y"),
        (["goto", "1e9", "1e9"], 2, "farther than 1e+06 m from home"),
        (["--sysid", "300", "status"], 2, "--sysid must be a MAVLink system id 1..255"),
        (["param", "set", "NAV_ACCEPT_M", "1e39"], 2, "1e+39 does not fit a MAVLink parameter"),
        (["mission", "show", "/dev/zero"], 2, "/dev/zero: not a regular file"),
    ):
        result = subprocess.run(
            [sys.executable, "-m", "groundstation", "--timeout", "1", "--connect", f"udpin:127.0.0.1:{port}", *args],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert result.returncode == code, (args, result.stderr)
        assert message in result.stderr, (args, result.stderr)
        assert "Traceback" not in result.stderr


@pytest.mark.parametrize("suffix", [".toml", ".plan", ".waypoints"])
def test_mission_round_trip_in_each_format(vehicle, capsys, tmp_path, suffix):
    source = tmp_path / "upwind.toml"
    source.write_text(UPWIND)
    if suffix != ".toml":  # the same plan written in the other format first
        code, _, err = gs(capsys, vehicle, "mission", "upload", str(source))
        assert code == 0, err
        source = tmp_path / f"first{suffix}"
        assert gs(capsys, vehicle, "mission", "download", str(source))[0] == 0
    code, out, err = gs(capsys, vehicle, "mission", "upload", str(source))
    assert code == 0, err
    assert "accepted" in out
    downloaded = tmp_path / f"down{suffix}"
    code, out, _ = gs(capsys, vehicle, "mission", "download", str(downloaded))
    assert code == 0 and "written to" in out
    assert load_plan(downloaded).mission == load_plan(source).mission
    again = tmp_path / f"again{suffix}"
    assert gs(capsys, vehicle, "mission", "upload", str(downloaded))[0] == 0
    assert gs(capsys, vehicle, "mission", "download", str(again))[0] == 0
    assert again.read_text() == downloaded.read_text()  # byte for byte: nothing lost on the way


def test_fence_round_trip_and_a_refused_upload_keeps_the_old_plan(vehicle, capsys, tmp_path):
    mission = tmp_path / "mission.toml"
    mission.write_text(UPWIND)
    assert gs(capsys, vehicle, "mission", "upload", str(mission))[0] == 0
    fence = tmp_path / "fence.toml"
    fence.write_text(
        "[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n[[obstacles]]\nx_m = 60.0\ny_m = 30.0\n"
        "radius_m = 5.0\n[[fence.polygons]]\ninclusion = true\n"
        "vertices_m = [[-50.0, -50.0], [150.0, -50.0], [150.0, 100.0], [-50.0, 100.0]]\n"
    )
    code, out, err = gs(capsys, vehicle, "fence", "upload", str(fence))
    assert code == 0, err
    for suffix in (".toml", ".plan", ".waypoints"):
        down = tmp_path / f"fence{suffix}"
        assert gs(capsys, vehicle, "fence", "download", str(down))[0] == 0
        assert load_plan(down).fence == load_plan(fence).fence
    # An exclusion circle over the first waypoint: the vehicle refuses, says why, keeps both plans.
    covering = tmp_path / "covering.toml"
    covering.write_text(
        "[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n[[obstacles]]\nx_m = 40.0\ny_m = 40.0\nradius_m = 10.0\n"
    )
    code, _, err = gs(capsys, vehicle, "fence", "upload", str(covering))
    assert code == 1
    # The vehicle's reason first, then the result's name (no gloss of it)
    assert (
        "fence refused: Plan rejected: item 1 lies inside exclusion circle 1 of the fence (MAV_MISSION_DENIED)" in err
    )
    kept = tmp_path / "kept.toml"
    assert gs(capsys, vehicle, "fence", "download", str(kept))[0] == 0
    assert load_plan(kept).fence == load_plan(fence).fence
    inside = tmp_path / "inside.toml"
    inside.write_text("[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n[[waypoints]]\nx_m = 60.0\ny_m = 31.0\n")
    code, _, err = gs(capsys, vehicle, "mission", "upload", str(inside))
    assert code == 1 and "MAV_MISSION_DENIED" in err and "inside exclusion circle" in err
    kept = tmp_path / "kept-mission.toml"
    assert gs(capsys, vehicle, "mission", "download", str(kept))[0] == 0
    assert load_plan(kept).mission == load_plan(mission).mission
    assert gs(capsys, vehicle, "fence", "clear")[0] == 0
    code, out, _ = gs(capsys, vehicle, "fence", "show", "--json")
    assert code == 0 and out == ""


def test_parameters_get_set_refuse_save_and_load(vehicle, capsys, tmp_path):
    code, out, _ = gs(capsys, vehicle, "param", "get", "NAV_CORRIDOR_M")
    assert code == 0 and out.split() == ["NAV_CORRIDOR_M", "20.0"]
    assert gs(capsys, vehicle, "param", "set", "NAV_CORRIDOR_M", "25")[0] == 0
    code, _, err = gs(capsys, vehicle, "param", "set", "NAV_CORRIDOR_M", "-1")
    assert code == 1 and "NAV_CORRIDOR_M = -1.0 refused, it stays 25.0" in err and "breaks the rule" in err
    code, _, err = gs(capsys, vehicle, "param", "get", "NO_SUCH_PARAM")
    assert code == 1 and "has no parameter 'NO_SUCH_PARAM'" in err
    code, out, _ = gs(capsys, vehicle, "param", "get", "ARMING_CHECK")
    assert code == 0 and out.split() == ["ARMING_CHECK", "1"]  # an INT32 parameter shows as a whole number
    saved = tmp_path / "vehicle.parm"
    code, out, _ = gs(capsys, vehicle, "param", "save", str(saved))
    assert (
        code == 0
        and "SAIL_MAX_RAD" in saved.read_text()
        and re.search(r"^ARMING_CHECK +1(\.0)?$", saved.read_text(), re.M)
    )
    code, out, _ = gs(capsys, vehicle, "param", "load", str(saved))  # float32 values read back unchanged
    assert code == 0 and "0 set" in out and "0 refused" in out
    saved.write_text(saved.read_text().replace("NAV_CORRIDOR_M 25", "NAV_CORRIDOR_M 30"))
    code, out, _ = gs(capsys, vehicle, "param", "load", str(saved))
    assert code == 0 and "1 set" in out
    code, out, _ = gs(capsys, vehicle, "param", "list", "--json")
    assert code == 0 and json.loads(out)["NAV_CORRIDOR_M"] == 30.0


def test_commands_are_acknowledged_and_status_shows_the_boat_sailing(sailing_vehicle, capsys, tmp_path):
    vehicle = sailing_vehicle
    mission = tmp_path / "mission.toml"
    mission.write_text(UPWIND)
    assert gs(capsys, vehicle, "mission", "upload", str(mission))[0] == 0
    code, _, err = gs(capsys, vehicle, "mode", "warp")
    assert code == 2 and "unknown mode 'warp'" in err
    # only the modes the vehicle takes (its AVAILABLE_MODES), not every ArduPilot Rover mode
    assert err.strip().endswith("this vehicle's modes: HOLD, LOITER, AUTO, RTL, GUIDED"), err
    code, out, _ = gs(capsys, vehicle, "mode", "loiter")
    assert code == 0 and "LOITER" in out
    deadline = time.monotonic() + 30
    while (result := gs(capsys, vehicle, "arm"))[0] != 0:  # pre-arm waits for GPS and the wind sensor
        assert "PreArm" in result[2]
        assert time.monotonic() < deadline, result
        time.sleep(0.5)
    assert gs(capsys, vehicle, "mode", "AUTO")[0] == 0
    code, out, _ = gs(capsys, vehicle, "status", "--json")
    first = json.loads(out)
    assert code == 0 and first["mode"] == "AUTO" and first["armed"] is True
    deadline = time.monotonic() + 30
    while True:
        second = json.loads(gs(capsys, vehicle, "status", "--json")[1])
        assert second["x_m"] is not None and second["true_wind_speed_m_s"] == pytest.approx(5.0, abs=1.5)
        moved = ((second["x_m"] - first["x_m"]) ** 2 + (second["y_m"] - first["y_m"]) ** 2) ** 0.5
        if moved > 2.0 and second["speed_m_s"] > 0.1 and second["plan_xy_m"]:
            break
        assert second["packet_loss_percent"] < 5.0, second  # loopback: the sequence numbers have no gaps
        assert time.monotonic() < deadline, json.dumps([first, second], indent=0)
        time.sleep(0.5)
    assert len(second["plan_xy_m"]) >= 2  # the polar planner's plan, as the vehicle sends it
    code, out, _ = gs(capsys, vehicle, "status")
    assert code == 0 and "AUTO, ARMED" in out and "m East" in out and "tack" in out and "legs:" in out
    code, out, err = gs(capsys, vehicle, "goto", "400", "-400")  # far: still under way when status looks
    assert code == 0, err
    assert json.loads(gs(capsys, vehicle, "status", "--json")[1])["mode"] == "GUIDED"
    code, _, err = gs(capsys, vehicle, "goto", "--lat", "47.3", "--lon", "200")
    assert code == 2 and "is not a position" in err
    assert gs(capsys, vehicle, "rtl")[0] == 0
    # The boat may already be home, loitering there.
    assert json.loads(gs(capsys, vehicle, "status", "--json")[1])["mode"] in ("RTL", "LOITER")
    code, out, _ = gs(capsys, vehicle, "watch", "--json", "--duration", "2")
    lines = [json.loads(line) for line in out.splitlines()]
    assert code == 0 and any(line["type"] == "status" for line in lines)
    code, out, _ = gs(capsys, vehicle, "watch", "--duration", "2")  # not a terminal (captured): JSON lines too
    assert code == 0 and any(json.loads(line)["type"] == "status" for line in out.splitlines())
    assert gs(capsys, vehicle, "disarm")[0] == 0
    assert json.loads(gs(capsys, vehicle, "status", "--json")[1])["armed"] is False


def test_the_console_script_runs_a_command(vehicle):
    result = subprocess.run(
        [sys.executable, "-m", "groundstation", "--connect", vehicle, "mission", "show"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert "WAYPOINT" in result.stdout


def test_rally_points_are_sent_and_the_refusal_explained(vehicle, capsys, tmp_path):
    rally = tmp_path / "rally.toml"
    rally.write_text("[home]\nlat_deg = 47.2667\nlon_deg = 8.6667\n[[rally]]\nx_m = 0.0\ny_m = -20.0\n")
    code, _, err = gs(capsys, vehicle, "rally", "upload", str(rally))
    assert code == 1 and "MAV_MISSION_UNSUPPORTED" in err and "Rally points are not supported" in err


def test_a_reader_that_goes_away_ends_watch_quietly(vehicle):
    process = subprocess.Popen(
        [sys.executable, "-m", "groundstation", "--connect", vehicle, "watch", "--json", "--duration", "20"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert json.loads(process.stdout.readline())
        process.stdout.close()  # as `| head -1` does
        _, err = process.communicate(timeout=30)
        assert process.returncode == 0 and "Traceback" not in err, err
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(timeout=10)


def test_a_port_another_ground_station_holds_is_explained(tmp_path):
    """Taken, and no vehicle runs here to talk to directly (an empty runtime directory)."""
    import os

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as holder:
        holder.bind(("127.0.0.1", 0))
        port = holder.getsockname()[1]
        result = subprocess.run(
            [sys.executable, "-m", "groundstation", "--connect", f"udpin:127.0.0.1:{port}", "--timeout", "1", "status"],
            capture_output=True,
            text=True,
            timeout=60,
            env={**os.environ, "XDG_RUNTIME_DIR": str(tmp_path)},
        )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "is taken" in result.stderr and "--connect udpout:HOST:PORT" in result.stderr


def test_a_command_beside_watch_talks_to_the_vehicle_s_own_port(vehicle, capsys):
    """`watch` holds the port the vehicle sends to; a one-shot command then finds the vehicle's own port (the
    autopilot publishes it) and works beside it."""
    port = int(vehicle.rsplit(":", 1)[1])
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as watch:
        watch.bind(("127.0.0.1", port))
        code, out, err = gs(capsys, vehicle, "status")
        assert code == 0, err
        assert "is taken" in err and "talking to vehicle 1 at its own port" in err
        assert "mode" in out.lower()
