"""Scenarios end to end: the `groundstation scenario run` command starts the real
`sitl` and `autopilot` on loopback ports in lockstep, and the result is what the
truth shows; the same seed gives the same result, on either backend; failures
give a clear result and leave no process behind."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from runner.in_process import run_in_process
from runner.metrics import summarise, without_wall_clock
from runner.processes import run_processes
from runner.scenario import parse_scenario

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

ROOT = Path(__file__).resolve().parents[1]
PAPER = ("with_wind", "crosswind", "against_wind", "single_obstacle", "channel")

# Seeded gusts, waves and sensor noise, an obstacle, a fence and a parameter: every source of difference.
GUSTY = """
name = "gusty reach past a mark"
[environment]
wind = "5@100"
gusts = 1.0
waves = "0.3@80:15"
seed = 7
[start]
yaw_deg = 20.0
[[waypoints]]
x_m = 30.0
y_m = 25.0
[[obstacles]]
x_m = 18.0
y_m = 8.0
radius_m = 4.0
[[fence.polygons]]
inclusion = true
vertices_m = [[-30.0, -30.0], [80.0, -30.0], [80.0, 80.0], [-30.0, 80.0]]
[params]
NAV_ACCEPT_M = 6.0
[run]
max_sim_time_s = 120
"""


def _scenario_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "groundstation", "scenario", "run", *args]


def _run_cli(*args: str, timeout_s: float = 170) -> subprocess.CompletedProcess:
    return subprocess.run(_scenario_command(*args), capture_output=True, text=True, timeout=timeout_s, cwd=ROOT)


def _children_of(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        text = (task / "children").read_text().split()
        found.extend(int(child) for child in text)
    return found


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # A zombie is gone too: it only waits for its (dead) parent's reaping.
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return True


@pytest.mark.parametrize("name", PAPER)
def test_the_paper_experiments_pass_through_the_processes_with_the_polar_planner(name):
    run = _run_cli(f"scenarios/paper/{name}.toml", "--planner", "polar", "--json", "-")
    assert run.returncode == 0, run.stdout + run.stderr
    result = json.loads(run.stdout)
    assert result["backend"] == "processes" and result["planner"] == "polar"
    assert result["reached"] and result["passed"], result["failures"]
    assert result["waypoints_reached"] == result["waypoints_total"] == 1
    assert 0 < result["time_to_target_s"] <= result["sim_time_s"] + 1e-6
    # Every tack the vehicle announced was sailed, and none was sailed unannounced (issue 14, goal 2).
    assert result["announced_tacks"] == result["tacks"], (result["announced_tacks"], result["tacks"])
    assert (result["tacks"] > 0) == (name == "against_wind")
    # The vehicle judges arrival from its estimate; the truth is within the acceptance radius plus GPS error.
    assert result["final_distance_m"] < 5.0 + 3.0
    if name in ("single_obstacle", "channel"):
        assert result["min_clearance_m"] > 0
    else:
        assert result["min_clearance_m"] is None
    assert result["replans"] > 0 and result["planner_solve_ms"]["count"] == result["replans"]
    assert result["path_length_m"] >= 0.9 * (40 * 2**0.5 if name == "against_wind" else (100**2 + 40**2) ** 0.5)
    # Sailed, not planned (issue 22): the true track within 3 m of the plan in force, 95 % of the time.
    assert result["plan_tracking_m"]["p95"] <= 3.0, result["plan_tracking_m"]


def test_a_seeded_run_repeats_exactly_and_both_backends_agree(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    scenario = parse_scenario(GUSTY, source="gusty.toml")
    with ThreadPoolExecutor(max_workers=2) as pool:  # side by side: each on its own free ports, in lockstep
        first, second = (summarise(scenario, record) for record in pool.map(run_processes, [scenario, scenario]))
    in_process = summarise(scenario, run_in_process(scenario))
    assert first["error"] is None and first["replans"] > 0 and first["min_clearance_m"] is not None
    assert without_wall_clock(first) == without_wall_clock(second)
    assert without_wall_clock(first) == without_wall_clock(in_process)
    # Not a constant: another seed sails another race.
    other = summarise(scenario.with_changes(seed=9), run_in_process(scenario.with_changes(seed=9)))
    assert without_wall_clock(other) != without_wall_clock(first)


def test_a_target_out_of_reach_in_time_is_reported_not_reached(tmp_path):
    path = tmp_path / "short.toml"
    path.write_text(
        (ROOT / "scenarios/paper/against_wind.toml").read_text().replace("max_sim_time_s = 400", "max_sim_time_s = 15")
    )
    report = tmp_path / "report"
    run = _run_cli(str(path), "--report", str(report))
    assert run.returncode == 1, run.stdout + run.stderr
    assert "FAIL" in run.stdout and "not reached" in run.stdout
    result = json.loads((report / "short.json").read_text())
    assert result["reached"] is False and result["time_to_target_s"] is None and result["error"] is None
    assert result["sim_time_s"] == pytest.approx(15.0 - 0.1)  # the last frame before the limit
    assert result["final_distance_m"] > 40
    assert any("not reached" in failure for failure in result["failures"])
    assert (report / "short.png").stat().st_size > 10_000


def test_a_bad_scenario_file_names_the_key_or_line(tmp_path):
    cases = {
        "wind.toml": ('name = "x"\n[environment]\nwind = "5@"\n[[waypoints]]\nx_m = 1\ny_m = 2\n', "environment.wind"),
        "typo.toml": (
            'name = "x"\n[environment]\nwind = "5@0"\n[run]\nmax_time_s = 3\n[[waypoints]]\nx_m = 1\ny_m = 2\n',
            "run.max_time_s",
        ),
        "syntax.toml": ('name = "x"\n[environment\nwind = "5@0"\n', "line 2"),
        "param.toml": (
            'name = "x"\n[environment]\nwind = "5@0"\n[params]\nNAV_ACCEPT_M = -1\n[[waypoints]]\nx_m = 1\ny_m = 2\n',
            "params.NAV_ACCEPT_M",
        ),
    }
    for name, (text, named) in cases.items():
        (tmp_path / name).write_text(text)
        run = _run_cli(str(tmp_path / name), timeout_s=60)
        assert run.returncode == 2, (name, run.stdout, run.stderr)
        assert named in run.stderr and name in run.stderr, (name, run.stderr)
        assert "Traceback" not in run.stderr
    missing = _run_cli(str(tmp_path / "nothing-here.toml"), timeout_s=60)
    assert missing.returncode == 2 and "nothing-here.toml" in missing.stderr
    paper = "scenarios/paper/with_wind.toml"
    for options, named in (
        (("--sim-port", "70000"), "0-65535"),
        (("--in-process", "--sim-port", "5000"), "--in-process"),
        (("--json", str(tmp_path / "no" / "such" / "x.json")), "does not exist"),
        (("--json", str(tmp_path)), "is a folder"),
        (("--rerun",), "needs --report"),
        (("--planner", "fast"), "invalid choice"),
    ):
        run = _run_cli(paper, *options, timeout_s=60)
        assert run.returncode == 2 and named in run.stderr and "Traceback" not in run.stderr, (options, run.stderr)


def test_a_port_in_use_is_a_clear_failed_run():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        run = _run_cli("scenarios/paper/with_wind.toml", "--sim-port", str(port), "--json", "-", timeout_s=90)
    assert run.returncode == 1, run.stdout + run.stderr
    result = json.loads(run.stdout)
    assert "sitl" in result["error"] and "cannot bind" in result["error"] and str(port) in result["error"]
    assert result["reached"] is False and result["passed"] is False


def test_a_child_that_dies_is_named_with_its_last_words_and_nothing_is_left_running():
    scenario = parse_scenario(GUSTY.replace("max_sim_time_s = 120", "max_sim_time_s = 600"), source="gusty.toml")
    children: list[int] = []

    def kill_the_autopilot(sim_s: float, _x: float, _y: float) -> None:
        if sim_s > 3.0 and not children:
            children.extend(_children_of(os.getpid()))
            for pid in children:
                if "autopilot" in Path(f"/proc/{pid}/cmdline").read_text():
                    os.kill(pid, signal.SIGKILL)

    record = run_processes(scenario, progress=kill_the_autopilot)
    assert record.error is not None and "autopilot" in record.error and "exited with code -9" in record.error
    result = summarise(scenario, record)
    assert result["passed"] is False and result["error"] == record.error
    assert len(children) == 2 and all(_gone(pid) for pid in children)


def test_ctrl_c_stops_the_run_and_its_children(tmp_path):
    runner = subprocess.Popen(
        _scenario_command("scenarios/paper/channel.toml", "--quiet"),
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        children: list[int] = []
        while len(children) < 2 and time.monotonic() < deadline:
            time.sleep(0.5)
            children = _children_of(runner.pid)
        assert len(children) == 2
        time.sleep(2.0)  # sailing by now
        runner.send_signal(signal.SIGINT)
        _, stderr = runner.communicate(timeout=30)
    finally:
        if runner.poll() is None:
            runner.kill()
            runner.wait(timeout=10)
    assert runner.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    assert all(_gone(pid) for pid in children)
