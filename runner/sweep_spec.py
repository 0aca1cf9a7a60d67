"""Sweep files: a base scenario and axes to vary, expanded into runs (the full product or a seeded sample).

    [base]
    scenario = "../paper/channel.toml"        # relative to this file
    [axes]                                     # the full product of these
    wind_speed_m_s = [4.0, 5.0, 6.0]
    wind_direction_offset_deg = [-20, 0, 20]   # added to the base wind direction
    gusts = [0.0, 0.5]                         # gust sigma, m/s
    wave_amplitude_m = [0.0, 0.25, 0.5]        # the base's waves (or waves with the wind), this high
    seed = [1, 2]
    planner = ["polar", "paper", "baseline"]
    start_heading_deg = [0, 90]                # ENU, counter-clockwise from East
    "obstacles[0].radius_m" = [8, 10, 12]      # any [[obstacles]] entry's x_m, y_m or radius_m
    "vessels[0].approach.course_rel_deg" = [45, 90]  # any [[vessels]] entry's approach field, length_m
    "vessels[0].follows_rules" = [true, false]       # or follows_rules
    "params.NAV_REPLAN_S" = [5, 10]            # any vehicle parameter
    [params]                                   # optional: vehicle parameters, fixed
    NAV_REPLAN_S = 5
    [sample]                                   # optional: a seeded random sample of the product instead
    n = 100
    seed = 0

Every run's scenario is checked as a scenario file is (an obstacle moved onto a waypoint is a bad sweep,
named by its axis and run, not a failed run).
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import hashlib
import json
import math
import random
import re
import tomllib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import tomli_w

from groundstation.formats import read_text_file
from groundstation.formats.local_toml import PlanFileError, TableReader
from runner.scenario import PLANNERS, Environment, Scenario, ScenarioError, parse_scenario
from sailcommon.params import ParamsError
from sitl.run_cli import MAX_GUST_SIGMA_M_S, parse_shift, parse_waves, parse_wind

__all__ = [
    "AXES",
    "SweepError",
    "Sweep",
    "SweepRun",
    "load_sweep",
    "parse_sweep",
    "replay_text",
    "scenario_fingerprint",
    "wind_text_parts",
]

AXES = (
    "wind_speed_m_s",
    "wind_direction_offset_deg",
    "gusts",
    "wave_amplitude_m",
    "seed",
    "planner",
    "start_heading_deg",
)
"""the axes a sweep may vary, besides "params.NAME" for any vehicle parameter and "obstacles[N].FIELD\""""
_PARAM_AXIS = "params."
_OBSTACLE_AXIS = re.compile(r"obstacles\[(0|[1-9][0-9]*)\]\.(x_m|y_m|radius_m)", re.ASCII)
_VESSEL_AXIS = re.compile(
    r"vessels\[(0|[1-9][0-9]*)\]\.(approach\.course_rel_deg|approach\.speed_m_s|approach\.offset_m|approach\.meet_s|"
    r"length_m|follows_rules)",
    re.ASCII,
)
_TOP_KEYS = ("base", "axes", "params", "sample")
_MAX_RUNS = 100_000
_MAX_PRODUCT = 10**15
"""the largest product a [sample] draws from (random.sample needs a C size)"""
_MAX_HEADING_DEG = 1e4
"""as a scenario file's start.yaw_deg"""
_DEFAULT_WAVELENGTH_M = 50.0
"""sitl's own, for waves added to a base scenario that has none"""


class SweepError(ValueError):
    """A sweep file that cannot be run: the message names the file and the key."""


@dataclasses.dataclass(frozen=True, slots=True)
class SweepRun:
    run_id: str
    """the axes' values, the run's name in the table and for resuming"""
    values: tuple[tuple[str, Any], ...]
    scenario: Scenario

    @property
    def fingerprint(self) -> str:
        """What the run is, whatever its name: a row resumed must be of this scenario, not of one with the
        same axes' values whose base or [params] have changed since."""
        return scenario_fingerprint(self.scenario)


def scenario_fingerprint(scenario: Scenario) -> str:
    """16 hex digits of SHA-256 over everything that makes a run (not the file's name, nor the text)."""
    plan = scenario.plan
    content = {
        "environment": dataclasses.asdict(scenario.environment),
        "start": [*scenario.start_xy_m, scenario.start_yaw_rad],
        "max_sim_time_s": scenario.max_sim_time_s,
        "planner": scenario.planner,
        "params": [list(pair) for pair in scenario.params],
        "passing": dataclasses.asdict(scenario.passing),
        "plan": [[dataclasses.asdict(item) for item in items] for items in (plan.mission, plan.fence, plan.rally)],
        "home": dataclasses.asdict(scenario.home),
    }
    text = json.dumps(content, sort_keys=True, default=float)  # numpy scalars as plain numbers
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclasses.dataclass(frozen=True, slots=True)
class Sweep:
    source: str
    base: Scenario
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    runs: tuple[SweepRun, ...]
    base_data: dict[str, Any] = dataclasses.field(default_factory=dict, compare=False, repr=False)
    """the base scenario file's tables, for writing a run out as a scenario file of its own"""


@dataclasses.dataclass(frozen=True, slots=True)
class _Base:
    """What a run is made from: the base scenario (fixed [params] applied), and its file's text and
    tables for the axes that edit the file (obstacles)."""

    scenario: Scenario
    data: dict[str, Any]
    fixed: tuple[tuple[str, Any], ...]


def load_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    try:
        text = read_text_file(path, what="a sweep file")
    except PlanFileError as err:
        raise SweepError(str(err)) from None
    return parse_sweep(text, source=str(path), directory=path.parent)


def parse_sweep(text: str, *, source: str, directory: Path) -> Sweep:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"{source}: not TOML: {err}") from None
    read = TableReader(source)
    try:
        read.keys(data, "", _TOP_KEYS, required=("base", "axes"))
        base = _base(read, data, directory)
        axes = _axes(read, read.table(data["axes"], "axes"), base)
        product = _combinations(read, data, [values for _, values in axes])
        names = [name for name, _ in axes]
        runs = tuple(_run(base, tuple(zip(names, combination, strict=True)), read) for combination in product)
    except PlanFileError as err:
        raise SweepError(str(err)) from None
    return Sweep(source=source, base=base.scenario, axes=axes, runs=runs, base_data=base.data)


def _base(read: TableReader, data: dict[str, Any], directory: Path) -> _Base:
    base_table = read.table(data["base"], "base")
    read.keys(base_table, "base", ("scenario",), required=("scenario",))
    scenario_path = base_table["scenario"]
    if not isinstance(scenario_path, str):
        raise read.fail("base.scenario", f"must be a path (a string), got {scenario_path!r}")
    path = directory / scenario_path
    try:
        text = read_text_file(path, what="a scenario")
        scenario = parse_scenario(text, source=str(path))
    except (PlanFileError, ScenarioError) as err:
        raise read.fail("base.scenario", str(err)) from None
    scenario_data = tomllib.loads(text)  # it parsed as a scenario: it is TOML
    fixed = tuple(read.table(data.get("params", {}), "params").items())
    if fixed:
        scenario = _with_params(scenario, fixed, read, "params")
    return _Base(scenario=scenario, data=scenario_data, fixed=fixed)


def _combinations(read: TableReader, data: dict[str, Any], axes: list[tuple[Any, ...]]) -> list[tuple[Any, ...]]:
    """The full product of the axes (the last varying fastest), or a seeded sample of it, never more than
    _MAX_RUNS, and never the whole product in memory to sample from it."""
    total = math.prod(len(values) for values in axes)
    if total > _MAX_PRODUCT:
        raise read.fail("axes", f"{total} runs in the product: more than {_MAX_PRODUCT:.0e}, even to sample from")
    indices: Iterable[int] = range(total)
    if "sample" in data:
        sample = read.table(data["sample"], "sample")
        read.keys(sample, "sample", ("n", "seed"), required=("n",))
        n = read.number(sample, "n", "sample", positive=True, limit=_MAX_RUNS)
        seed = read.number(sample, "seed", "sample", default=0.0, minimum=0.0, limit=2**32)
        if not n.is_integer() or not seed.is_integer():
            raise read.fail("sample", f"n and seed must be whole numbers, got n = {n:g}, seed = {seed:g}")
        if n < total:  # random.sample picks indices alike from a range and from the list of the product
            indices = random.Random(int(seed)).sample(range(total), int(n))
    elif total > _MAX_RUNS:
        raise read.fail("axes", f"{total} runs: more than {_MAX_RUNS}; sample them ([sample] n)")
    return [_combination(axes, index) for index in indices]


def _combination(axes: list[tuple[Any, ...]], index: int) -> tuple[Any, ...]:
    """The index-th element of itertools.product(*axes)."""
    chosen = []
    for values in reversed(axes):
        index, digit = divmod(index, len(values))
        chosen.append(values[digit])
    return tuple(reversed(chosen))


def _axes(read: TableReader, table: dict[str, Any], base: _Base) -> tuple[tuple[str, tuple[Any, ...]], ...]:
    axes = []
    obstacles = base.data.get("obstacles", [])
    vessels = base.data.get("vessels", [])
    for name, values in table.items():
        key = f"axes.{name}"
        obstacle = _OBSTACLE_AXIS.fullmatch(name)
        vessel = _VESSEL_AXIS.fullmatch(name)
        if name not in AXES and not name.startswith(_PARAM_AXIS) and not obstacle and not vessel:
            raise read.fail(
                key,
                f"not an axis (known: {', '.join(AXES)}, params.NAME for a vehicle parameter, "
                "obstacles[N].x_m, .y_m or .radius_m, vessels[N].approach.course_rel_deg, .speed_m_s, .offset_m, "
                ".meet_s, vessels[N].length_m or .follows_rules)",
            )
        if obstacle and int(obstacle[1]) >= len(obstacles):
            raise read.fail(key, f"the base scenario has {len(obstacles)} [[obstacles]] (numbered from 0)")
        if vessel and int(vessel[1]) >= len(vessels):
            raise read.fail(key, f"the base scenario has {len(vessels)} [[vessels]] (numbered from 0)")
        if not isinstance(values, list) or not values:
            raise read.fail(key, f"must be a non-empty list of values, got {values!r}")
        if vessel and vessel[2] == "follows_rules":
            if any(not isinstance(v, bool) for v in values) or len(set(values)) != len(values):
                raise read.fail(key, f"must be a list of distinct true/false, got {values!r}")
            axes.append((name, tuple(values)))
            continue
        if name == "planner":
            bad = [v for v in values if v not in PLANNERS]
            if bad:
                raise read.fail(key, f"{bad[0]!r} is not a planner ({', '.join(PLANNERS)})")
        else:
            for value in values:
                if not _is_number(value) or abs(value) > 1e300:
                    raise read.fail(key, f"values must be finite numbers, got {str(value)[:40]!r}")
                if not math.isfinite(value):
                    raise read.fail(key, f"values must be finite numbers, got {value!r}")
        if len({float(v) if _is_number(v) else repr(v) for v in values}) != len(values):
            raise read.fail(key, "has a value twice")  # by value: 1 and 1.0, 0.0 and -0.0 are one
        if name == "seed" and any(not float(v).is_integer() or not 0 <= v < 2**32 for v in values):
            raise read.fail(key, "seeds must be whole numbers 0 to 2**32-1")
        axes.append((name, tuple(values)))
    return tuple(axes)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _run(base: _Base, values: tuple[tuple[str, Any], ...], read: TableReader) -> SweepRun:
    run_id = ",".join(f"{name}={value}" for name, value in values) or "base"
    scenario = _with_file_edits(base, [(name, value) for name, value in values if _is_file_axis(name)], read)
    environment = scenario.environment
    for name, value in values:
        key = f"axes.{name}"
        if name == "gusts":
            if not 0.0 <= value <= MAX_GUST_SIGMA_M_S:
                raise read.fail(key, f"gust sigmas must be 0-{MAX_GUST_SIGMA_M_S:g} m/s, got {value!r}")
            environment = dataclasses.replace(environment, gusts_m_s=float(value))
        elif name == "wave_amplitude_m":
            environment = dataclasses.replace(environment, waves=_waves(base.scenario, float(value), read, key))
        elif name == "seed":
            environment = dataclasses.replace(environment, seed=int(value))
        elif name == "planner":
            scenario = scenario.with_changes(planner=value)
        elif name == "start_heading_deg":
            if abs(value) > _MAX_HEADING_DEG:
                raise read.fail(key, f"headings must be within +-{_MAX_HEADING_DEG:g} deg, got {value!r}")
            scenario = dataclasses.replace(scenario, start_yaw_rad=math.radians(float(value)))
        elif name.startswith(_PARAM_AXIS):
            scenario = _with_params(scenario, ((name[len(_PARAM_AXIS) :], value),), read, key)
    given = dict(values)
    if "wind_speed_m_s" in given or "wind_direction_offset_deg" in given:
        environment = _wind(environment, given.get("wind_speed_m_s"), given.get("wind_direction_offset_deg", 0.0), read)
    try:
        scenario = scenario.with_environment(environment)  # the vessels' approaches for this wind
    except ScenarioError as err:
        raise read.fail("axes", f"run {run_id}: {err}") from None
    return SweepRun(run_id=run_id, values=values, scenario=scenario)


def _wind(environment: Environment, speed_m_s: float | None, offset_deg: float, read: TableReader) -> Environment:
    """The wind at this speed (None: the base's) and turned by this offset, and its shifts with it: each
    turned by the offset, and scaled by the new speed over the base's, so the weather keeps its shape.
    Checked with sitl's own parsers (what the model integrates)."""
    base_speed, base_direction = wind_text_parts(environment.wind)
    speed = base_speed if speed_m_s is None else float(speed_m_s)
    scale = speed / base_speed if base_speed > 0 else 1.0
    key = "axes.wind_speed_m_s" if speed_m_s is not None else "axes.wind_direction_offset_deg"
    wind = f"{_text(speed)}@{_text(base_direction + offset_deg)}"
    shifts = []
    for shift in environment.shifts:
        at, shift_speed, rest = shift.split("@", 2)
        direction, colon, ramp = rest.partition(":")
        shifts.append(f"{at}@{_text(float(shift_speed) * scale)}@{_text(float(direction) + offset_deg)}{colon}{ramp}")
    try:
        parse_wind(wind)
        for shift in shifts:
            parse_shift(shift)
    except argparse.ArgumentTypeError as err:
        raise read.fail(key, str(err)) from None
    return dataclasses.replace(environment, wind=wind, shifts=tuple(shifts))


def _text(value: float) -> str:
    """A number as sitl's options read it, to 12 digits (':g' keeps 6: 4.1234561 and 4.1234562 would be one wind)."""
    return format(value, ".12g")


def _with_file_edits(base: _Base, edits: list[tuple[str, Any]], read: TableReader) -> Scenario:
    """The base scenario with these obstacle fields changed in its file and the file read again: every
    check a scenario file gets (an obstacle over a waypoint, a radius of 0) applies to the edited one."""
    if not edits:
        return base.scenario
    data = _with_obstacle_edits(base.data, edits)
    described = ", ".join(f"{name} = {value}" for name, value in edits)
    try:
        scenario = parse_scenario(tomli_w.dumps(data), source=f"{base.scenario.source} with {described}")
    except ScenarioError as err:
        raise read.fail(f"axes.{edits[0][0]}", str(err)) from None
    scenario = dataclasses.replace(scenario, source=base.scenario.source)
    return _with_params(scenario, base.fixed, read, "params") if base.fixed else scenario


def _is_file_axis(name: str) -> bool:
    """An axis that edits the scenario's file: an obstacle's or a vessel's field."""
    return bool(_OBSTACLE_AXIS.fullmatch(name) or _VESSEL_AXIS.fullmatch(name))


def _with_obstacle_edits(data: dict[str, Any], values: Iterable[tuple[str, Any]]) -> dict[str, Any]:
    """A copy of a scenario file's tables with the obstacle and vessel axes among these values written in."""
    data = copy.deepcopy(data)
    for name, value in values:
        found = _OBSTACLE_AXIS.fullmatch(name)
        if found:
            data["obstacles"][int(found[1])][found[2]] = float(value)
        vessel = _VESSEL_AXIS.fullmatch(name)
        if vessel:
            table = data["vessels"][int(vessel[1])]
            *path, field = vessel[2].split(".")
            for step in path:
                table = table.setdefault(step, {})
            table[field] = value if isinstance(value, bool) else float(value)
    return data


def _waves(base: Scenario, amplitude_m: float, read: TableReader, key: str) -> str | None:
    """The base scenario's waves at this amplitude (0: none); a base without waves gets them with the wind,
    sitl's default length."""
    if amplitude_m == 0.0:
        return None
    if base.environment.waves:
        _, _, rest = base.environment.waves.partition("@")
        direction, _, length = rest.partition(":")
    else:
        direction, length = _text(wind_text_parts(base.environment.wind)[1]), _text(_DEFAULT_WAVELENGTH_M)
    text = f"{_text(amplitude_m)}@{direction}" + (f":{length}" if length else "")
    try:
        parse_waves(text)
    except argparse.ArgumentTypeError as err:  # sitl's limits on what the model integrates
        raise read.fail(key, str(err)) from None
    return text


def replay_text(sweep: Sweep, run: SweepRun) -> str:
    """The run as a scenario file of its own (the base's, with the axes' values and every parameter
    written in), so `groundstation scenario run FILE` replays it: the same scenario, fingerprint and all."""
    data = _with_obstacle_edits(sweep.base_data, run.values)
    scenario = run.scenario
    given = dict(run.values)
    environment = data.setdefault("environment", {})
    environment.update(wind=scenario.environment.wind, gusts=scenario.environment.gusts_m_s)
    environment.update(seed=scenario.environment.seed, shifts=list(scenario.environment.shifts))
    environment.pop("waves", None)
    if scenario.environment.waves:
        environment["waves"] = scenario.environment.waves
    if "start_heading_deg" in given:
        data.setdefault("start", {})["yaw_deg"] = float(given["start_heading_deg"])
    data.setdefault("run", {})["planner"] = scenario.planner
    data["params"] = dict(scenario.params)
    data["name"] = f"{scenario.name} ({run.run_id})"
    data["description"] = f"Run {run.run_id} of the sweep {sweep.source}. " + str(data.get("description", ""))
    return tomli_w.dumps(data)


def wind_text_parts(text: str) -> tuple[float, float]:
    """A scenario's 'SPEED@DIR' -> (m/s, degrees toward, counter-clockwise from East, as the scenario writes it)."""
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
