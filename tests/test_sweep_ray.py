"""Sweeps on Ray: a one-node cluster this test starts and stops itself, on loopback (in a network
namespace of its own where the machine allows one), gives the local pool's table; crashed runs (raised,
or a worker killed) are rows with their reason, and a sweep resumes on the cluster as it does locally."""

from __future__ import annotations

import csv
import json
import os
import shlex
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from runner.metrics import without_wall_clock
from runner.sweep import parse_sweep, run_sweep
from runner.sweep_ray import LOCAL, PACKAGES, init_arguments, ray_address

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

pytest.importorskip("ray")

TESTS = Path(__file__).resolve().parent
SCENARIOS = TESTS.parent / "scenarios"
SWEEP = '[base]\nscenario = "{base}"\n[axes]\nplanner = ["baseline"]\nwind_speed_m_s = [5.0, 6.0]\n'


def _own_network_namespace() -> list[str]:
    """`unshare -n` where it works (root, or user namespaces): inside, only lo exists."""
    try:
        probe = subprocess.run(["unshare", "-n", "true"], capture_output=True, timeout=10, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return []
    return ["unshare", "-n"] if probe.returncode == 0 else []


@pytest.fixture(scope="module")
def cluster_runs(tmp_path_factory):
    """One cluster for the module (starting one takes seconds): the CLI's sweep through the processes,
    and the crash driver, both against it. {folder: path, codes: exit codes}."""
    work = tmp_path_factory.mktemp("ray")
    spec = work / "sweep.toml"
    spec.write_text(SWEEP.format(base=SCENARIOS / "paper" / "with_wind.toml"))
    groundstation = Path(sys.executable).with_name("groundstation")
    namespace = _own_network_namespace()
    command = [
        *namespace,
        sys.executable,
        str(TESTS / "ray_cluster.py"),
        str(work),
        *(["--lo-up"] if namespace else []),
        "--run",
        shlex.join([str(groundstation), "scenario", "sweep", str(spec), "--out", str(work / "cli"), "--address"])
        + " {address}",
        "--run",
        shlex.join([sys.executable, str(TESTS / "ray_crash_driver.py")]) + " {address} " + str(work / "crash"),
    ]
    environment = {key: value for key, value in os.environ.items() if key != "RAY_ADDRESS"}
    process = subprocess.Popen(command, env=environment, start_new_session=True)
    try:
        process.wait(timeout=170)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGTERM)
            try:
                process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(process.pid, signal.SIGKILL)
                process.wait()
    results = work / "results.json"
    assert results.exists(), (work / "head.log").read_text(errors="replace")[-3000:]
    return {"work": work, "codes": json.loads(results.read_text()), "namespace": bool(namespace)}


def _table(path: Path) -> dict[str, dict]:
    with path.open() as handle:
        rows = list(csv.DictReader(handle))
    return {row["run_id"]: without_wall_clock({k: v for k, v in row.items() if k != "wall_s"}) for row in rows}


def test_the_same_sweep_on_a_ray_cluster_gives_the_local_pools_table(cluster_runs, tmp_path):
    assert cluster_runs["codes"][0] == 0
    folder = cluster_runs["work"] / "cli"
    sweep = parse_sweep(SWEEP.format(base="paper/with_wind.toml"), source="sweep.toml", directory=SCENARIOS)
    run_sweep(sweep, tmp_path, workers=2, report=lambda _: None)
    on_ray, local = _table(folder / "runs.csv"), _table(tmp_path / "runs.csv")
    assert set(on_ray) == {run.run_id for run in sweep.runs}
    assert all(row["status"] == "ok" for row in on_ray.values()), on_ray
    assert on_ray == local
    import pyarrow.parquet as pq

    parquet = pq.read_table(folder / "runs.parquet").to_pylist()
    assert sorted(row["run_id"] for row in parquet) == sorted(on_ray)
    assert (folder / "report.md").exists()


def test_on_ray_crashed_runs_are_rows_with_their_reason_and_the_sweep_resumes(cluster_runs):
    assert cluster_runs["codes"][1] == 0
    result = json.loads((cluster_runs["work"] / "crash" / "driver.json").read_text())
    first = {row["run_id"]: row for row in result["first"]}
    assert len(first) == 4
    raised = first["wind_speed_m_s=4.0,seed=13"]
    killed = first["wind_speed_m_s=6.0,seed=13"]
    assert raised["status"] == "crashed" and "seed 13 is unlucky" in raised["reason"]
    assert killed["status"] == "crashed" and "the worker died" in killed["reason"], killed
    assert {row["wind"] for row in first.values() if row["status"] == "ok"} == {"4@45", "6@45"}
    assert "Ray at 127.0.0.1:" in result["first_lines"][0]
    # Again over the same folder: the two finished runs are kept, the two crashed ones run again.
    assert "2 already in" in result["again_lines"][0] and "2 to run" in result["again_lines"][0]
    assert len(result["again"]) == 4


def test_no_address_is_the_local_pool_and_local_is_a_private_instance_on_loopback():
    assert ray_address(None, {}) is None
    assert ray_address(None, {"RAY_ADDRESS": "10.0.0.5:6379"}) == "10.0.0.5:6379"
    assert ray_address("auto", {"RAY_ADDRESS": "10.0.0.5:6379"}) == "auto"  # the option wins
    private = init_arguments(LOCAL, workers=3)
    assert private["address"] == "local" and private["num_cpus"] == 3  # Ray's "local": never a running cluster
    assert private["_node_ip_address"] == "127.0.0.1" and not private["include_dashboard"]
    assert "runtime_env" not in private  # the same machine, the same installed code
    remote = init_arguments("10.0.0.5:6379", workers=None)
    shipped = [Path(path).name for path in remote["runtime_env"]["py_modules"]]
    assert shipped == list(PACKAGES)  # the driver's code goes with the job


def test_an_address_without_a_cluster_is_a_clear_error(tmp_path):
    """A head that is not there ends the command at once with exit 2 and why, not a traceback (Ray itself
    would wait two minutes)."""
    import socket

    with socket.socket() as probe:  # a port nothing listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    spec = tmp_path / "sweep.toml"
    spec.write_text(SWEEP.format(base=SCENARIOS / "paper" / "with_wind.toml"))
    groundstation = Path(sys.executable).with_name("groundstation")
    environment = os.environ | {"RAY_USAGE_STATS_ENABLED": "0"}
    done = subprocess.run(
        [
            str(groundstation),
            "scenario",
            "sweep",
            str(spec),
            "--out",
            str(tmp_path / "out"),
            "--address",
            f"127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env=environment,
        check=False,
    )
    assert done.returncode == 2, done.stderr
    assert f"--address 127.0.0.1:{port}: nothing answers there" in done.stderr and "Traceback" not in done.stderr
