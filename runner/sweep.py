"""Sweeps: a base scenario and axes to vary, expanded into runs, run on all cores, streamed into one table.

A sweep file (TOML, docs/scenarios.md "Sweeps"):

    [base]
    scenario = "../paper/channel.toml"        # relative to this file
    [axes]                                     # the full product of these
    wind_speed_m_s = [4.0, 5.0, 6.0]
    wind_direction_offset_deg = [-20, 0, 20]   # added to the base wind direction
    gusts = [0.0, 0.5]                         # gust sigma, m/s
    seed = [1, 2]
    planner = ["polar", "paper", "baseline"]
    start_heading_deg = [0, 90]                # ENU, counter-clockwise from East
    "params.NAV_REPLAN_S" = [5, 10]            # any vehicle parameter
    [params]                                   # optional: vehicle parameters, fixed
    NAV_REPLAN_S = 5
    [sample]                                   # optional: a seeded random sample of the product instead
    n = 100
    seed = 0

One run is a pure function of its scenario (`run_one`): it allocates its own ports and stops its own
children (the process backend) or runs in this process's loop (in-process). Every finished run is
appended to DIR/runs.jsonl at once (a crashed one with its reason), DIR/runs.csv is written again from
it, and a sweep started again over the same DIR skips the runs it has.
"""

from __future__ import annotations

import concurrent.futures
import csv
import dataclasses
import itertools
import json
import math
import os
import random
import sys
import time
import tomllib
import traceback
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from groundstation.formats.local_toml import PlanFileError, TableReader
from runner.scenario import PLANNERS, Scenario, ScenarioError, load_scenario
from sailcommon.params import ParamsError

__all__ = ["AXES", "SweepError", "Sweep", "SweepRun", "load_sweep", "parse_sweep", "run_sweep", "run_one"]

AXES = ("wind_speed_m_s", "wind_direction_offset_deg", "gusts", "seed", "planner", "start_heading_deg")
"""the axes a sweep may vary, besides "params.NAME" for any vehicle parameter"""
_PARAM_AXIS = "params."
_TOP_KEYS = ("base", "axes", "params", "sample")
_MAX_RUNS = 100_000


class SweepError(ValueError):
    """A sweep file that cannot be run: the message names the file and the key."""


@dataclasses.dataclass(frozen=True, slots=True)
class SweepRun:
    run_id: str
    """the axes' values, the run's name in the table and for resuming"""
    values: tuple[tuple[str, Any], ...]
    scenario: Scenario


@dataclasses.dataclass(frozen=True, slots=True)
class Sweep:
    source: str
    base: Scenario
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    runs: tuple[SweepRun, ...]


def load_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise SweepError(f"{path}: cannot read the sweep file: {err}") from None
    return parse_sweep(text, source=str(path), directory=path.parent)


def parse_sweep(text: str, *, source: str, directory: Path) -> Sweep:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"{source}: not TOML: {err}") from None
    read = TableReader(source)
    try:
        read.keys(data, "", _TOP_KEYS, required=("base", "axes"))
        base_table = read.table(data["base"], "base")
        read.keys(base_table, "base", ("scenario",), required=("scenario",))
        scenario_path = base_table["scenario"]
        if not isinstance(scenario_path, str):
            raise read.fail("base.scenario", f"must be a path (a string), got {scenario_path!r}")
        try:
            base = load_scenario(directory / scenario_path)
        except ScenarioError as err:
            raise read.fail("base.scenario", str(err)) from None
        fixed = read.table(data.get("params", {}), "params")
        if fixed:
            base = _with_params(base, tuple(fixed.items()), read, "params")
        axes = _axes(read, read.table(data["axes"], "axes"), base)
        product = list(itertools.product(*(values for _, values in axes)))
        if "sample" in data:
            sample = read.table(data["sample"], "sample")
            read.keys(sample, "sample", ("n", "seed"), required=("n",))
            n = int(read.number(sample, "n", "sample", positive=True, limit=_MAX_RUNS))
            rng = random.Random(int(read.number(sample, "seed", "sample", default=0.0, limit=2**32)))
            product = rng.sample(product, n) if n < len(product) else product
        if len(product) > _MAX_RUNS:
            raise read.fail("axes", f"{len(product)} runs: more than {_MAX_RUNS}; sample them ([sample] n)")
        names = [name for name, _ in axes]
        runs = tuple(_run(base, tuple(zip(names, combination, strict=True)), read) for combination in product)
    except PlanFileError as err:
        raise SweepError(str(err)) from None
    return Sweep(source=source, base=base, axes=axes, runs=runs)


def _axes(read: TableReader, table: dict[str, Any], base: Scenario) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    axes = []
    for name, values in table.items():
        key = f"axes.{name}"
        if name not in AXES and not name.startswith(_PARAM_AXIS):
            raise read.fail(key, f"not an axis (known: {', '.join(AXES)}, or params.NAME for a vehicle parameter)")
        if not isinstance(values, list) or not values:
            raise read.fail(key, f"must be a non-empty list of values, got {values!r}")
        if len(set(map(repr, values))) != len(values):
            raise read.fail(key, "has a value twice")
        if name == "planner":
            bad = [v for v in values if v not in PLANNERS]
            if bad:
                raise read.fail(key, f"{bad[0]!r} is not a planner ({', '.join(PLANNERS)})")
        else:
            for value in values:
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise read.fail(key, f"values must be finite numbers, got {value!r}")
        if name == "seed" and any(not float(v).is_integer() or not 0 <= v < 2**32 for v in values):
            raise read.fail(key, "seeds must be whole numbers 0 to 2**32-1")
        axes.append((name, tuple(values)))
    return tuple(axes)


def _run(base: Scenario, values: tuple[tuple[str, Any], ...], read: TableReader) -> SweepRun:
    scenario = base
    environment = base.environment
    for name, value in values:
        key = f"axes.{name}"
        if name == "wind_speed_m_s" or name == "wind_direction_offset_deg":
            speed, direction = _wind(environment.wind)
            if name == "wind_speed_m_s":
                if not 0.0 <= value <= 25.0:
                    raise read.fail(key, f"wind speeds must be 0-25 m/s, got {value!r}")
                speed = float(value)
            else:
                direction += float(value)
            environment = dataclasses.replace(environment, wind=f"{speed:g}@{direction:g}")
        elif name == "gusts":
            if not 0.0 <= value <= 5.0:
                raise read.fail(key, f"gust sigmas must be 0-5 m/s, got {value!r}")
            environment = dataclasses.replace(environment, gusts_m_s=float(value))
        elif name == "seed":
            environment = dataclasses.replace(environment, seed=int(value))
        elif name == "planner":
            scenario = scenario.with_changes(planner=value)
        elif name == "start_heading_deg":
            scenario = dataclasses.replace(scenario, start_yaw_rad=math.radians(float(value)))
        else:
            scenario = _with_params(scenario, ((name[len(_PARAM_AXIS) :], value),), read, key)
    scenario = dataclasses.replace(scenario, environment=environment)
    run_id = ",".join(f"{name}={value}" for name, value in values) or "base"
    return SweepRun(run_id=run_id, values=values, scenario=scenario)


def _wind(text: str) -> tuple[float, float]:
    """'SPEED@DIR' -> (m/s, degrees toward, as the scenario writes it)."""
    speed, _, direction = text.partition("@")
    return float(speed), float(direction)


def _with_params(scenario: Scenario, pairs: tuple[tuple[str, Any], ...], read: TableReader, key: str) -> Scenario:
    """The scenario with these vehicle parameters set after its own (checked as a scenario's are)."""
    from runner.scenario import _params

    try:
        checked = _params(read, dict(pairs))
    except (PlanFileError, ParamsError) as err:
        raise read.fail(key, str(err)) from None
    kept = tuple((name, value) for name, value in scenario.params if name not in dict(checked))
    return dataclasses.replace(scenario, params=kept + checked)


# -- running ------------------------------------------------------------------------------------------


def run_one(scenario: Scenario, in_process: bool) -> dict[str, Any]:
    """One run, its metrics (runner.metrics.summarise). The process backend starts its own sitl and
    autopilot on free loopback ports and stops them, whatever happens."""
    from runner.metrics import summarise

    if in_process:
        from runner.in_process import run_in_process

        record = run_in_process(scenario, planners=_planners())
    else:
        from runner.processes import run_processes

        record = run_processes(scenario)
    return summarise(scenario, record)


_PLANNERS: Any = None


def _planners() -> Any:
    """One PlannerCache per worker process (CasADi set-up takes a second; runs reuse it)."""
    global _PLANNERS
    if _PLANNERS is None:
        from runner.in_process import PlannerCache

        _PLANNERS = PlannerCache()
    return _PLANNERS


def _task(job: tuple[Callable[[Scenario, bool], dict[str, Any]], SweepRun, bool]) -> dict[str, Any]:
    """In a worker: the run's row; a run that raises is a row too, with its reason."""
    task, run, in_process = job
    started = time.perf_counter()
    row: dict[str, Any] = {"run_id": run.run_id, **dict(run.values), "target_twa_deg": _target_twa_deg(run.scenario)}
    try:
        row |= {"status": "ok", "reason": ""} | task(run.scenario, in_process)
    except Exception as err:  # a crashed run is recorded and the sweep goes on
        last = traceback.extract_tb(err.__traceback__)[-1:] if err.__traceback__ else []
        where = f" at {Path(last[0].filename).name}:{last[0].lineno}" if last else ""
        row |= {"status": "crashed", "reason": f"{type(err).__name__}: {err}{where}"}
    row["wall_s"] = round(time.perf_counter() - started, 3)
    return row


def _target_twa_deg(scenario: Scenario) -> float | None:
    """The true wind angle of the target from the start: 0 dead upwind, 180 dead downwind."""
    if not scenario.waypoints_xy_m:
        return None
    (x, y), (gx, gy) = scenario.start_xy_m, scenario.waypoints_xy_m[-1]
    _, toward_deg = _wind(scenario.environment.wind)
    bearing = math.atan2(gy - y, gx - x)
    return round(abs(math.degrees(math.remainder(bearing - math.radians(toward_deg + 180.0), 2 * math.pi))), 3)


def run_sweep(
    sweep: Sweep,
    out: Path,
    *,
    workers: int | None = None,
    in_process: bool = False,
    only: Iterable[str] = (),
    task: Callable[[Scenario, bool], dict[str, Any]] = run_one,
    report: Callable[[str], None] | None = None,
) -> list[dict[str, Any]]:
    """Every run of the sweep not yet in out/runs.jsonl (of those named in `only`, if any, run again
    whether there or not), on a local pool of `workers` processes (all cores by default); the rows of all
    runs, those found and those made. task: what one run is (tests give their own)."""
    out.mkdir(parents=True, exist_ok=True)
    store = out / "runs.jsonl"
    chosen = set(only)
    unknown = chosen - {run.run_id for run in sweep.runs}
    if unknown:
        raise SweepError(f"{sweep.source}: no run {sorted(unknown)[0]!r} in this sweep")
    known = {run.run_id for run in sweep.runs}
    found = {row["run_id"]: row for row in _read_rows(store) if row["run_id"] in known}  # the last of each
    done = {run_id for run_id, row in found.items() if row.get("status") == "ok"}  # crashed ones run again
    todo = [run for run in sweep.runs if (run.run_id in chosen if chosen else run.run_id not in done)]
    rows = [row for run_id, row in found.items() if run_id not in {run.run_id for run in todo}]
    say = report or (lambda line: print(line, file=sys.stderr, flush=True))
    say(f"{len(sweep.runs)} runs: {len(done)} already in {store}, {len(todo)} to run")
    count = max(1, workers or os.cpu_count() or 1)
    started, failed = time.perf_counter(), 0
    with concurrent.futures.ProcessPoolExecutor(max_workers=count) as pool:
        futures = [pool.submit(_task, (task, run, in_process)) for run in todo]
        for finished, future in enumerate(concurrent.futures.as_completed(futures), start=1):
            row = future.result()
            failed += row["status"] != "ok"
            rows.append(row)
            with store.open("a", encoding="utf-8") as handle:
                handle.write(json.dumps(row, sort_keys=True) + "\n")
            _write_csv(out / "runs.csv", rows, sweep)
            elapsed = time.perf_counter() - started
            left = elapsed / finished * (len(todo) - finished)
            say(f"[{finished}/{len(todo)}] {failed} failed, {left:.0f} s left: {row['run_id']} {row['status']}")
    _write_csv(out / "runs.csv", rows, sweep)
    return rows


def _read_rows(store: Path) -> list[dict[str, Any]]:
    """The rows a sweep has written (a torn last line, from an interrupted write, is dropped)."""
    if not store.exists():
        return []
    rows = []
    for line in store.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and "run_id" in row:
            rows.append(row)
    return rows


def _write_csv(path: Path, rows: Iterable[dict[str, Any]], sweep: Sweep) -> None:
    """One row a run: run_id, the axes, status, reason, then every metric (nested ones as JSON)."""
    rows = list(rows)
    first = ["run_id", *(name for name, _ in sweep.axes), "status", "reason"]
    rest = sorted({key for row in rows for key in row} - set(first))
    temporary = path.with_suffix(".csv.tmp")
    with temporary.open("w", encoding="utf-8", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=first + rest)
        writer.writeheader()
        for row in rows:
            writer.writerow(
                {key: json.dumps(value) if isinstance(value, (dict, list)) else value for key, value in row.items()}
            )
    temporary.replace(path)
