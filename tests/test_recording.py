"""The vehicle's Rerun recording: a short lockstep run of the real processes saved to .rrd and read
back with Rerun's own reader (entity paths, the blueprint, the properties, counts and times)."""

import time
from collections import Counter
from pathlib import Path

import pytest

from groundstation.cli import main
from groundstation.client import GroundStation
from inprocess import home_item, waypoint
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.recording import RecordingError, parse_sink
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

rc = pytest.importorskip("rerun.chunk")

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "upwind_course.toml"


def test_sinks_are_named_as_documented():
    assert parse_sink("save:/tmp/x.rrd") == ("save", "/tmp/x.rrd")
    assert parse_sink("spawn") == ("spawn", None)
    assert parse_sink("connect:rerun+http://127.0.0.1:9876/proxy") == ("connect", "rerun+http://127.0.0.1:9876/proxy")
    for bad in ("save:", "file.rrd", "spawn:now", ""):
        with pytest.raises(RecordingError, match="is not a Rerun sink"):
            parse_sink(bad)


def test_a_lockstep_run_is_recorded_with_map_plots_log_and_layout(tmp_path):
    recording, station = tmp_path / "run.rrd", tmp_path / "station.rrd"
    gcs = GroundStation.listen()
    try:
        with (
            running_sitl("--wind", "5@-135", "--lockstep", "--seed", "21", "--duration", "300", truth=False) as sitl,
            running_autopilot(
                sim_port=sitl.port,
                gcs_port=gcs.address[1],
                state_file=tmp_path / "state.json",
                extra=("--lockstep", "--rerun", f"save:{recording}"),
            ) as autopilot,
        ):
            gcs.connect(timeout_s=30)
            assert gcs.upload_mission([home_item(), waypoint(1, 40.0, 40.0)]) == M.MAV_MISSION_ACCEPTED
            assert gcs.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
            deadline = time.monotonic() + 30
            while gcs.arm() != M.MAV_RESULT_ACCEPTED:
                assert time.monotonic() < deadline, gcs.statustexts
                time.sleep(0.2)
            # The ground station records the same run from what the vehicle reports (udpout: the
            # vehicle answers whoever talks to it; the test's own ground station holds the udpin port).
            code = main(
                [
                    "--connect",
                    f"udpout:127.0.0.1:{autopilot.port}",
                    "watch",
                    "--json",
                    "--duration",
                    "1.5",
                    "--rerun",
                    f"save:{station}",
                ]
            )
            assert code == 0
            sitl.process.wait(timeout=120)  # --duration: the simulator ends the run
            autopilot.stop()  # SIGTERM: the recording is flushed and closed
    finally:
        gcs.close()
    reader = rc.RrdReader(recording)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    rows: Counter[str] = Counter()
    for chunk in reader.stream():
        rows[str(chunk.entity_path)] += chunk.num_rows
    frames = rows["/world/map/boat/hull"]
    assert 2900 <= frames <= 3001, frames  # 10 Hz frames over at most 300 s, from the first GPS fix
    # every frame, and the static label that says which way the arrow points
    assert rows["/world/map/wind/true"] == frames + 1 and rows["/world/map/wind/apparent"] == frames + 1
    assert rows["/plots/heading/heading_deg"] >= frames and rows["/plots/actuators/rudder_deg"] >= frames
    assert rows["/world/map/plan/current"] >= 10  # re-planned every NAV_REPLAN_S (5 s) while armed
    assert rows["/plots/planner/planner_solve_ms"] >= 10
    assert rows["/world/map/mission/waypoints"] >= 1 and rows["/world/map/mission/acceptance"] >= 1
    assert rows["/log"] >= 3  # the mission stored, the mode, arming, tacks
    assert rows["/world/map"] == 1  # the y flip, once
    assert rows["/__properties/run"] == 1

    station_rows = _rows(station)
    assert station_rows["/world/map/boat/hull"] >= 3  # position reports at 5 Hz for 1.5 s of wall time
    vehicle_map = {path for path in rows if path.startswith("/world/map/")}
    station_map = {path for path in station_rows if path.startswith("/world/map/")}
    assert (
        station_map <= vehicle_map
        and {"/world/map/boat/hull", "/world/map/mission/waypoints", "/world/map/plan/current"} <= station_map
    ), vehicle_map ^ station_map


def _rows(path) -> Counter[str]:
    rows: Counter[str] = Counter()
    for chunk in rc.RrdReader(path).stream():
        rows[str(chunk.entity_path)] += chunk.num_rows
    return rows


def test_a_scenario_run_records_truth_beside_belief_under_one_recording_id(tmp_path):
    import subprocess
    import sys

    vehicle = tmp_path / "upwind.rrd"
    result = subprocess.run(
        [sys.executable, "-m", "groundstation", "scenario", "run", str(SCENARIO), "--rerun", str(vehicle), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    truth = tmp_path / "upwind.truth.rrd"
    assert f"recording: {vehicle} (the vehicle's belief), {truth} (the simulator's truth)" in result.stdout
    vehicle_id = rc.RrdReader(vehicle).recordings()[0].recording_id
    assert rc.RrdReader(truth).recordings()[0].recording_id == vehicle_id  # they merge in the viewer
    truth_rows = _rows(truth)
    assert truth_rows["/world/map/truth/hull"] > 1000 and truth_rows["/world/map/truth/wind/true"] > 1000
    assert truth_rows["/plots/heading/truth/heading_deg"] > 1000
    assert _rows(vehicle)["/world/map/boat/hull"] > 1000
    assert _rows(vehicle)["/log"] >= 3  # the set-up's texts and the run's, as the processes' recording has them


def test_an_in_process_recording_has_its_log(tmp_path):
    import subprocess
    import sys

    vehicle = tmp_path / "in_process.rrd"
    result = subprocess.run(
        [
            sys.executable, "-m", "groundstation", "scenario", "run", str(SCENARIO), "--in-process",
            "--rerun", str(vehicle), "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )  # fmt: skip
    assert result.returncode == 0, result.stdout + result.stderr
    rows = _rows(vehicle)
    assert rows["/world/map/boat/hull"] > 1000 and rows["/log"] >= 3  # "Mission of 2 items stored", "Armed", ...


def test_the_recording_opens_in_the_viewer_with_its_layout(tmp_path):
    """Rerun's own web viewer, in headless Chromium (software WebGL): the native viewer needs a Vulkan
    driver. Skipped where there is no browser."""
    import os
    import shutil
    import signal
    import socket
    import subprocess
    import sys

    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    rerun_cli = shutil.which("rerun")
    if chromium is None or rerun_cli is None:
        pytest.skip(
            "no headless Chromium for Rerun's web viewer (apt install chromium); the native viewer "
            "needs a Vulkan driver"
        )
    vehicle = tmp_path / "upwind.rrd"
    demo = subprocess.run(
        [sys.executable, "-m", "groundstation", "scenario", "run", str(SCENARIO), "--rerun", str(vehicle), "--quiet"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert demo.returncode == 0, demo.stderr

    def free_port() -> int:
        with socket.socket() as sock:
            sock.bind(("127.0.0.1", 0))
            return sock.getsockname()[1]

    web, grpc = free_port(), free_port()
    server = subprocess.Popen(
        [
            rerun_cli,
            str(vehicle),
            str(tmp_path / "upwind.truth.rrd"),
            "--serve-web",
            "--bind",
            "127.0.0.1",
            "--web-viewer-port",
            str(web),
            "--port",
            str(grpc),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # `rerun` is a wrapper that starts the viewer binary: stop the whole group
    )
    shot = tmp_path / "viewer.png"
    pixels = None
    try:
        time.sleep(3)
        for attempt in range(3):  # a busy machine may shoot before the viewer has drawn: try again
            shot.unlink(missing_ok=True)
            subprocess.run(
                [
                    chromium,
                    "--headless",
                    "--no-sandbox",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--no-first-run",
                    f"--user-data-dir={tmp_path / f'chromium{attempt}'}",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--window-size=1600,1000",
                    "--virtual-time-budget=30000",
                    f"--screenshot={shot}",
                    f"http://127.0.0.1:{web}/?url=rerun%2Bhttp://127.0.0.1:{grpc}/proxy&renderer=webgl",
                ],
                capture_output=True,
                timeout=120,
            )
            if shot.exists():
                import matplotlib.image

                pixels = matplotlib.image.imread(shot)[..., :3]
                height, width = pixels.shape[:2]
                if pixels[: height // 2, : width // 2].std() > 0.02 and pixels[:, width * 2 // 3 :].std() > 0.02:
                    break
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(timeout=10)
    if pixels is None:
        pytest.skip("the headless browser made no screenshot here")
    if pixels.std() < 1e-3:
        # One colour, every try: the page's background before the viewer's WebAssembly ran (a slow or
        # GPU-less browser here: seen on CI), not a drawing of our recording. The layout is tested
        # wherever the viewer draws at all.
        pytest.skip("the web viewer did not start in the headless browser here (a blank page)")
    assert pixels.std() > 0.05  # not an error page
    # The layout's panes are there: the map fills the upper left, the plots the right; a blank or an
    # error page is one colour.
    height, width = pixels.shape[:2]
    assert pixels[: height // 2, : width // 2].std() > 0.02 and pixels[:, width * 2 // 3 :].std() > 0.02
