"""Sweeps: the file, its expansion into runs, a small sweep on the local pool, resuming, crashed runs."""

import contextlib
import csv
import json
import math
import os
from pathlib import Path

import pytest

from runner.scenario import Scenario
from runner.sweep import SweepError, parse_sweep, run_sweep

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def sweep_text(axes: str, extra: str = "") -> str:
    return f'[base]\nscenario = "paper/with_wind.toml"\n[axes]\n{axes}\n{extra}'


def parse(axes: str, extra: str = ""):
    return parse_sweep(sweep_text(axes, extra), source="test.toml", directory=SCENARIOS)


def test_the_axes_expand_to_their_product_applied_to_the_base():
    sweep = parse(
        "wind_speed_m_s = [4.0, 6.0]\nwind_direction_offset_deg = [-20, 0, 20]\ngusts = [0.0, 0.5]\nseed = [1, 2]\n"
        'planner = ["polar", "baseline"]\nstart_heading_deg = [90]\n"params.NAV_REPLAN_S" = [5, 10]',
        "[params]\nNAV_ACCEPT_M = 6\n",
    )
    assert len(sweep.runs) == 2 * 3 * 2 * 2 * 2 * 1 * 2
    base_speed, base_direction = (float(v) for v in sweep.base.environment.wind.split("@"))
    assert (base_speed, base_direction) == (5.0, 45.0)  # the paper's experiment A
    run = next(
        r
        for r in sweep.runs
        if dict(r.values)
        == {
            "wind_speed_m_s": 6.0,
            "wind_direction_offset_deg": -20,
            "gusts": 0.5,
            "seed": 2,
            "planner": "baseline",
            "start_heading_deg": 90,
            "params.NAV_REPLAN_S": 10,
        }
    )
    scenario: Scenario = run.scenario
    assert scenario.environment.wind == "6@25"
    assert scenario.environment.gusts_m_s == 0.5 and scenario.environment.seed == 2
    assert scenario.planner == "baseline" and scenario.start_yaw_rad == pytest.approx(math.pi / 2)
    assert dict(scenario.params)["NAV_REPLAN_S"] == 10 and dict(scenario.params)["NAV_ACCEPT_M"] == 6
    assert len({r.run_id for r in sweep.runs}) == len(sweep.runs)  # every run has a name of its own


def test_a_sample_is_seeded_and_a_subset():
    axes = "wind_speed_m_s = [3.0, 4.0, 5.0, 6.0]\nseed = [1, 2, 3, 4, 5]"
    one = parse(axes, "[sample]\nn = 7\nseed = 3\n")
    again = parse(axes, "[sample]\nn = 7\nseed = 3\n")
    other = parse(axes, "[sample]\nn = 7\nseed = 4\n")
    everything = {r.run_id for r in parse(axes).runs}
    assert [r.run_id for r in one.runs] == [r.run_id for r in again.runs]
    assert len(one.runs) == 7 and {r.run_id for r in one.runs} <= everything
    assert [r.run_id for r in one.runs] != [r.run_id for r in other.runs]


@pytest.mark.parametrize(
    "axes, extra, says",
    [
        ("wind_speeds = [4]", "", "not an axis"),
        ("wind_speed_m_s = []", "", "non-empty list"),
        ("wind_speed_m_s = [4, 4]", "", "twice"),
        ("wind_speed_m_s = [30]", "", "0-20 m/s"),
        ("wind_direction_offset_deg = [4000]", "", "wind direction"),
        ("start_heading_deg = [1e300]", "", "headings must be within"),
        ("seed = [1, 1.0]", "", "twice"),
        ("gusts = [0.0, -0.0]", "", "twice"),
        ("seed = [1]", "[sample]\nn = 1.5\n", "whole numbers"),
        ("seed = [1]", "[sample]\nn = 1\nseed = -3\n", "must be >= 0"),
        ('"obstacles[00].x_m" = [1]', "", "not an axis"),
        ('planner = ["fastest"]', "", "not a planner"),
        ("seed = [1.5]", "", "whole numbers"),
        ('gusts = ["high"]', "", "finite numbers"),
        ('"params.NO_SUCH" = [1]', "", "not a vehicle parameter"),
        ('"params.NAV_REPLAN_S" = [-1]', "", "NAV_REPLAN_S"),
        ("seed = [1]", "[params]\nFS_GCS_TOUT_S = 3\n", "wall clock"),
        ("seed = [1]", "[sample]\nn = 0\n", "positive"),
        ("seed = [1]", "[extra]\n", "unknown key"),
    ],
)
def test_a_bad_sweep_file_is_refused_with_the_key_and_why(axes, extra, says):
    with pytest.raises(SweepError, match=says):
        parse(axes, extra)


def test_a_missing_base_scenario_is_refused():
    with pytest.raises(SweepError, match=r"base\.scenario"):
        parse_sweep('[base]\nscenario = "nowhere.toml"\n[axes]\nseed = [1]\n', source="t.toml", directory=SCENARIOS)


def fake_run(scenario: Scenario, in_process: bool) -> dict:
    """A run that costs nothing: its 'metrics' say what it was given (the pool, the table and resuming are
    what is tested here; real runs are below)."""
    if scenario.environment.seed == 13:
        raise RuntimeError("seed 13 is unlucky")
    return {"reached": True, "wind": scenario.environment.wind, "in_process": in_process, "nested": {"a": 1}}


def test_a_sweep_streams_rows_resumes_without_redoing_and_records_a_crash(tmp_path):
    sweep = parse("wind_speed_m_s = [4.0, 6.0]\nseed = [1, 13, 2]")
    lines: list[str] = []
    rows = run_sweep(sweep, tmp_path, workers=2, in_process=True, task=fake_run, report=lines.append)
    assert len(rows) == 6
    crashed = [row for row in rows if row["status"] == "crashed"]
    assert len(crashed) == 2 and all("RuntimeError: seed 13 is unlucky" in row["reason"] for row in crashed)
    assert all(row["in_process"] for row in rows if row["status"] == "ok")
    with (tmp_path / "runs.csv").open() as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 6
    assert list(table[0])[:5] == ["run_id", "wind_speed_m_s", "seed", "status", "reason"]
    assert {row["wind"] for row in table if row["status"] == "ok"} == {"4@45", "6@45"}
    assert json.loads(next(row for row in table if row["status"] == "ok")["nested"]) == {"a": 1}
    assert "6 to run" in lines[0] and any("2 failed" in line for line in lines)
    # Again over the same folder: the four finished runs are kept, only the crashed two run again.
    lines.clear()
    again = run_sweep(sweep, tmp_path, workers=2, in_process=True, task=fake_run, report=lines.append)
    assert "4 already in" in lines[0] and "2 to run" in lines[0]
    assert len(again) == 6 and sum(row["status"] == "crashed" for row in again) == 2
    # An interrupted write leaves a torn last line: it is dropped, not fatal.
    with (tmp_path / "runs.jsonl").open("a") as handle:
        handle.write('{"run_id": "wind_speed_m_s=4.0,se')
    assert len(run_sweep(sweep, tmp_path, workers=1, task=fake_run, report=lines.append)) == 6


def test_a_real_sweep_in_process_gives_the_single_runs_result(tmp_path):
    """Two real runs of the paper's experiment A on two workers: each row is what `scenario run
    --in-process` gives for that scenario (deterministic: lockstep and seeded)."""
    from runner.in_process import PlannerCache, run_in_process
    from runner.metrics import summarise, without_wall_clock

    sweep = parse('planner = ["baseline"]\nwind_speed_m_s = [5.0, 6.0]')
    rows = {row["run_id"]: row for row in run_sweep(sweep, tmp_path, workers=2, in_process=True, report=lambda _: None)}
    run = sweep.runs[1]
    alone = summarise(run.scenario, run_in_process(run.scenario, planners=PlannerCache()))
    row = rows[run.run_id]
    assert row["status"] == "ok" and row["reached"]
    kept = without_wall_clock(alone)
    assert {key: row[key] for key in kept} == json.loads(json.dumps(kept))


def test_only_reruns_the_runs_named_and_the_report_lists_the_worst(tmp_path):
    from runner.sweep_report import write_report

    sweep = parse('planner = ["polar", "baseline"]\nseed = [1, 13]\nwind_direction_offset_deg = [0, 90]')
    rows = run_sweep(sweep, tmp_path, workers=2, task=fake_run, report=lambda _: None)
    # The target at (100, 40), bearing 21.8 deg; the wind from 225 deg, or from 315 with the offset.
    assert sorted({row["target_twa_deg"] for row in rows}) == pytest.approx([66.8, 156.8], abs=0.05)
    lines: list[str] = []
    target = sweep.runs[0].run_id
    again = run_sweep(sweep, tmp_path, workers=1, only=[target], task=fake_run, report=lines.append)
    assert "1 to run" in lines[0] and len(again) == len(rows)
    with pytest.raises(SweepError, match="no run"):
        run_sweep(sweep, tmp_path, only=["seed=99"], task=fake_run, report=lambda _: None)
    report = write_report(again, tmp_path, spec="sweep.toml").read_text()
    assert "| polar | 4 | 2 (50 %) | 2 |" in report and "| baseline | 4 | 2 (50 %) | 2 |" in report
    worst = report.split("## The worst runs")[1]
    assert worst.index("crashed") < worst.index("| ok |") and "seed 13 is unlucky" in worst
    assert (tmp_path / "sweep-success.png").stat().st_size > 1000


def test_obstacle_and_wave_axes_edit_the_base_scenario_and_are_checked_as_it_is():
    base = "paper/channel.toml"
    text = (
        f'[base]\nscenario = "{base}"\n[axes]\n"obstacles[1].radius_m" = [6, 9]\n"obstacles[0].x_m" = [55, 65]\n'
        "wave_amplitude_m = [0.0, 0.25]\n"
    )
    sweep = parse_sweep(text, source="t.toml", directory=SCENARIOS)
    assert len(sweep.runs) == 8
    run = next(
        r
        for r in sweep.runs
        if dict(r.values) == {"obstacles[1].radius_m": 9, "obstacles[0].x_m": 65, "wave_amplitude_m": 0.25}
    )
    circles = sorted(item.param1 for item in run.scenario.plan.fence)
    assert circles == [9.0, 10.0]  # obstacle 1's radius, obstacle 0's kept
    east = sorted(run.scenario.home.to_local(i.x * 1e-7, i.y * 1e-7, 0.0)[0] for i in run.scenario.plan.fence)
    assert east == pytest.approx([60.0, 65.0], abs=0.01)
    assert run.scenario.environment.waves == "0.25@0:100"  # the base's direction and length
    calm = next(r for r in sweep.runs if dict(r.values)["wave_amplitude_m"] == 0.0)
    assert calm.scenario.environment.waves is None
    assert run.scenario.source == sweep.base.source
    # A base without waves gets them with the wind, at sitl's default length.
    windy = parse("wave_amplitude_m = [0.5]")
    assert windy.runs[0].scenario.environment.waves == "0.5@45:50"


@pytest.mark.parametrize(
    "axes, says",
    [
        ('"obstacles[2].radius_m" = [5]', "has 2 \\[\\[obstacles\\]\\]"),
        ('"obstacles[0].z_m" = [5]', "not an axis"),
        ('"obstacles[0].radius_m" = [0]', "must be positive"),
        ('"obstacles[0].x_m" = [100]\n"obstacles[0].y_m" = [40]', "would refuse this plan"),  # over the target
        ("wave_amplitude_m = [3.0]", "waves up to"),
    ],
)
def test_a_bad_obstacle_or_wave_axis_is_refused_with_the_axis(axes, says):
    text = f'[base]\nscenario = "paper/channel.toml"\n[axes]\n{axes}\n'
    with pytest.raises(SweepError, match=says):
        parse_sweep(text, source="t.toml", directory=SCENARIOS)


def test_the_parquet_table_has_the_csv_rows_typed_by_column(tmp_path):
    import pyarrow.parquet as pq

    sweep = parse("wind_speed_m_s = [4.0, 6.0]\nseed = [1, 13]")
    run_sweep(sweep, tmp_path, workers=1, task=fake_run, report=lambda _: None)
    table = pq.read_table(tmp_path / "runs.parquet")
    with (tmp_path / "runs.csv").open() as handle:
        header = next(csv.reader(handle))
    assert table.column_names == header
    types = {field.name: str(field.type) for field in table.schema}
    assert types["wind_speed_m_s"] == "double" and types["seed"] == "int64" and types["reached"] == "bool"
    assert types["nested"] == "string"  # JSON, as in the CSV
    rows = {row["run_id"]: row for row in table.to_pylist()}
    crashed = rows["wind_speed_m_s=6.0,seed=13"]
    assert crashed["status"] == "crashed" and crashed["reached"] is None and crashed["wind"] is None
    assert json.loads(rows["wind_speed_m_s=4.0,seed=1"]["nested"]) == {"a": 1}


def test_a_dead_worker_is_a_crashed_row_and_the_sweep_goes_on(tmp_path):
    sweep = parse("seed = [1, 14]")
    rows = run_sweep(sweep, tmp_path, workers=1, task=killing_run, report=lambda _: None)
    by_seed = {row["seed"]: row for row in rows}
    assert by_seed[14]["status"] == "crashed" and "the worker died" in by_seed[14]["reason"]
    assert len(rows) == 2 and len((tmp_path / "runs.jsonl").read_text().splitlines()) == 2


def killing_run(scenario: Scenario, in_process: bool) -> dict:
    import os

    if scenario.environment.seed == 14:
        os._exit(3)
    return {"reached": True}


def test_a_run_that_kills_its_worker_breaks_no_other_run(tmp_path):
    """On the local pool a dead worker breaks the pool, and every run in it: those are run again alone,
    and only the one that kills its own worker again is a crashed row."""
    sweep = parse("seed = [1, 2, 14, 3, 4, 5]")
    rows = run_sweep(sweep, tmp_path, workers=2, task=killing_run, report=lambda _: None)
    by_seed = {row["seed"]: row for row in rows}
    assert by_seed[14]["status"] == "crashed" and "the worker died" in by_seed[14]["reason"]
    assert all(by_seed[seed]["status"] == "ok" for seed in (1, 2, 3, 4, 5)), rows


def test_every_row_has_its_planner_and_seed_even_when_neither_is_an_axis_or_it_crashed(tmp_path):
    sweep = parse("wind_speed_m_s = [4.0, 6.0]", "[params]\nNAV_ACCEPT_M = 6\n")
    rows = run_sweep(sweep, tmp_path, workers=1, task=lambda_free_crash, report=lambda _: None)
    assert all(row["status"] == "crashed" for row in rows)
    assert {(row["planner"], row["seed"]) for row in rows} == {("polar", 1)}  # the base scenario's


def lambda_free_crash(scenario: Scenario, in_process: bool) -> dict:
    raise ValueError("always")


def test_the_wind_axes_turn_and_scale_the_bases_wind_shifts_with_the_wind():
    text = '[base]\nscenario = "wind_shift.toml"\n[axes]\nwind_speed_m_s = [2.5]\nwind_direction_offset_deg = [30]\n'
    run = parse_sweep(text, source="t.toml", directory=SCENARIOS).runs[0]
    assert run.scenario.environment.wind == "2.5@-60"
    assert run.scenario.environment.shifts == ("60@2.5@-130:20",)  # 5 m/s of a 5 m/s wind halved; turned 30 deg


def test_a_sample_of_a_huge_product_is_drawn_without_building_it():
    hundred = ", ".join(str(v) for v in range(100))
    accept = ", ".join(str(2 + v / 10) for v in range(100))
    axes = (
        f"seed = [{hundred}]\nstart_heading_deg = [{hundred}]\nwind_direction_offset_deg = [{hundred}]\n"
        f'"params.NAV_ACCEPT_M" = [{accept}]'
    )  # 10**8 runs
    sweep = parse(axes, "[sample]\nn = 5\n")
    assert len(sweep.runs) == 5 and len({run.run_id for run in sweep.runs}) == 5
    with pytest.raises(SweepError, match="100000000 runs: more than 100000"):
        parse(axes)


def test_the_sample_is_the_same_as_sampling_the_listed_product():
    """The channel sweep's 200 runs were drawn from the list of the product: drawing indices draws the same."""
    import itertools
    import random

    sweep = parse(
        "seed = [1, 2, 3, 4]\nwind_direction_offset_deg = [-30, 0, 30]\ngusts = [0.0, 1.0]",
        "[sample]\nn = 7\nseed = 5\n",
    )
    listed = random.Random(5).sample(list(itertools.product([1, 2, 3, 4], [-30, 0, 30], [0.0, 1.0])), 7)
    assert [tuple(v for _, v in run.values) for run in sweep.runs] == listed


def test_a_torn_last_line_does_not_swallow_the_next_row(tmp_path):
    sweep = parse("seed = [1, 2]")
    run_sweep(sweep, tmp_path, workers=1, task=fake_run, only=[sweep.runs[0].run_id], report=lambda _: None)
    with (tmp_path / "runs.jsonl").open("a") as handle:
        handle.write('{"run_id": "seed=2", "sta')
    lines: list[str] = []
    run_sweep(sweep, tmp_path, workers=1, task=fake_run, report=lines.append)
    assert "1 already in" in lines[0] and "1 to run" in lines[0]
    lines.clear()
    run_sweep(sweep, tmp_path, workers=1, task=fake_run, report=lines.append)
    assert "2 already in" in lines[0] and "0 to run" in lines[0]  # seed=2's row was kept, not glued to the torn line


def test_rows_of_a_changed_scenario_are_run_again_not_reused(tmp_path):
    before = parse("seed = [1, 2]", "[params]\nNAV_REPLAN_S = 5\n")
    run_sweep(before, tmp_path, workers=1, task=fake_run, report=lambda _: None)
    after = parse("seed = [1, 2]", "[params]\nNAV_REPLAN_S = 10\n")  # the same run ids, another vehicle
    lines: list[str] = []
    run_sweep(after, tmp_path, workers=1, task=fake_run, report=lines.append)
    assert "0 already in" in lines[0] and "2 to run (2 of them of a scenario changed since" in lines[0]


def test_a_run_that_exits_is_a_crashed_row_and_a_reason_with_markup_shows(tmp_path, capsys):
    from runner.sweep_progress import BarProgress

    sweep = parse("seed = [1, 13]")
    rows = run_sweep(sweep, tmp_path, workers=1, task=exiting_run, report=lambda _: None)
    assert {row["seed"]: row["status"] for row in rows} == {1: "ok", 13: "crashed"}
    bar = BarProgress()
    bar.start(total=1, found=0, stale=0, todo=1, store=tmp_path / "runs.jsonl", backend="test")
    bar.update(
        finished=1, failed=1, left_s=0.0, row={"run_id": "seed=[/x]", "status": "crashed", "reason": "[/tmp] gone"}
    )
    bar.close()
    assert "[/tmp] gone" in capsys.readouterr().err


def exiting_run(scenario: Scenario, in_process: bool) -> dict:
    if scenario.environment.seed == 13:
        raise SystemExit(2)  # what argparse does with a bad value
    return {"reached": True}


@pytest.mark.e2e
def test_sigterm_stops_the_sweep_its_workers_and_their_children_and_keeps_the_table(tmp_path):
    """Through the processes: each worker runs a sitl and an autopilot. SIGTERM to the command (as Ctrl-C)
    while they run ends it with 130 at once, every process it started gone (the whole session is
    checked), and the table written with what had finished."""
    import signal
    import subprocess
    import sys
    import time

    spec = tmp_path / "sweep.toml"
    spec.write_text(f'[base]\nscenario = "{SCENARIOS / "paper" / "with_wind.toml"}"\n[axes]\nseed = [1, 2, 3, 4]\n')
    out = tmp_path / "out"
    groundstation = Path(sys.executable).with_name("groundstation")
    process = subprocess.Popen(
        [str(groundstation), "scenario", "sweep", str(spec), "--out", str(out), "--workers", "2"],
        start_new_session=True,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while len(_session_commands(process.pid, "-m sitl ", "-m autopilot ")) < 4 and time.monotonic() < deadline:
            time.sleep(0.1)  # both workers' sitl and autopilot running
        assert len(_session_commands(process.pid, "-m sitl ", "-m autopilot ")) >= 4
        process.send_signal(signal.SIGTERM)
        stopped = time.monotonic()
        assert process.wait(timeout=20) == 130
        while _session_commands(process.pid, "") and time.monotonic() - stopped < 10:
            time.sleep(0.1)  # the children die with their worker (PR_SET_PDEATHSIG), a second later
        assert time.monotonic() - stopped < 10
        with pytest.raises(ProcessLookupError):  # nothing of the session is left
            os.killpg(process.pid, 0)
        assert "the same command again goes on from there" in process.stderr.read()
        assert (out / "runs.csv").exists() and (out / "runs.parquet").exists()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        with contextlib.suppress(ProcessLookupError):  # whatever the test left
            os.killpg(process.pid, signal.SIGKILL)


def _session_commands(session: int, *names: str) -> list[str]:
    """The command lines of the processes in this session that name one of these modules."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            if os.getsid(int(entry.name)) != session:
                continue
            command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, ProcessLookupError):
            continue
        if any(name in command for name in names):
            found.append(command)
    return found


def test_scenario_check_checks_sweep_files_too(tmp_path):
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text('[base]\nscenario = "nowhere.toml"\n[axes]\nseed = [1]\n')
    groundstation = Path(sys.executable).with_name("groundstation")
    good = SCENARIOS / "sweeps" / "channel_gap.toml"
    done = subprocess.run(
        [str(groundstation), "scenario", "check", str(good), str(bad)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert "a sweep of 36 runs" in done.stdout and "base.scenario" in done.stderr


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_the_workers_stop_with_the_sweep_however_it_is_stopped(tmp_path, how):
    """The workers are forked from a command with its own SIGTERM handler: they must not inherit it (a
    SIGTERM would become a KeyboardInterrupt their pool catches, and they would go on with the queue).
    SIGTERM: the command ends at once with 130; kill -9: the workers die with it (PR_SET_PDEATHSIG)."""
    import signal
    import subprocess
    import sys
    import time

    driver = Path(__file__).resolve().parent / "sweep_signal_driver.py"
    process = subprocess.Popen([sys.executable, str(driver), str(tmp_path / "out")], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(_session_commands(process.pid, "")) < 3 and time.monotonic() < deadline:
            time.sleep(0.1)  # the command and its two workers, each in a run
        time.sleep(1.0)
        process.send_signal(getattr(signal, how))
        stopped = time.monotonic()
        code = process.wait(timeout=30)
        assert code == (130 if how == "SIGTERM" else -signal.SIGKILL)
        while _session_commands(process.pid, "") and time.monotonic() - stopped < 10:
            time.sleep(0.1)
        assert _session_commands(process.pid, "") == []  # no worker left, none going on with the queue
        assert time.monotonic() - stopped < 10  # not after the 20 s runs
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        if process.poll() is None:
            process.wait()


def test_with_only_the_rows_of_a_changed_scenario_leave_the_table(tmp_path):
    run_sweep(parse("seed = [1, 2]", "[params]\nNAV_REPLAN_S = 5\n"), tmp_path, workers=1, task=fake_run, report=print)
    after = parse("seed = [1, 2]", "[params]\nNAV_REPLAN_S = 10\n")
    rows = run_sweep(after, tmp_path, workers=1, task=fake_run, only=["seed=1"], report=lambda _: None)
    assert [row["run_id"] for row in rows] == ["seed=1"]  # seed=2's row was of the other vehicle
    assert all(row["scenario_sha"] == after.runs[0].fingerprint for row in rows)


@pytest.mark.parametrize(
    "axes, says",
    [
        ("start_heading_deg = [" + "1" * 401 + "]", "finite numbers"),  # a TOML integer no float holds
        (
            "\n".join(
                f"{name} = [{', '.join(str(v) for v in range(1000))}]"
                for name in ("seed", "start_heading_deg", "wind_direction_offset_deg")
            )
            + f'\n"params.NAV_ACCEPT_M" = [{", ".join(str(2 + v / 1000) for v in range(1000))}]'
            + f'\n"params.NAV_REPLAN_S" = [{", ".join(str(1 + v / 10) for v in range(1000))}]'
            + '\nplanner = ["polar", "paper", "baseline"]',
            "even to sample from",
        ),
    ],
)
def test_numbers_and_products_too_big_are_refused_not_a_traceback(axes, says):
    with pytest.raises(SweepError, match=says):
        parse(axes, "[sample]\nn = 5\n")
