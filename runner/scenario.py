"""Scenario files (docs/scenarios.md): a plan file in local metres (the waypoints,
obstacles, fences and rally points of `groundstation.formats.local_toml`) plus
the tables that say in which world it is sailed and what counts as a pass:

    name = "channel"
    [environment]
    wind = "5@45"              # m/s @ degrees the wind blows toward (as sitl --wind); or wind_from = "5@225"
    waves = "0.5@45:20"        # optional: amplitude m @ direction deg : length m
    gusts = 0.0                # optional: gust intensity, m/s
    shifts = ["120@6@0:30"]    # optional: T s @ speed m/s @ toward deg [: ramp s] (as sitl --shift)
    seed = 1                   # optional
    [start]
    x_m = 0.0                  # local metres, East / North of home
    y_m = 0.0
    yaw_deg = 0.0              # counter-clockwise from East, like the paper
    [run]
    max_sim_time_s = 600
    planner = "polar"          # optional: polar, paper, baseline or polar-ipopt
    [params]                   # optional: vehicle parameters by their MAVLink names
    NAV_ACCEPT_M = 5.0
    [pass]                     # optional: what the run must show to pass
    reached = true
    min_clearance_m = 0.0
    max_time_to_target_s = 400

Everything is checked here, once, with the key (or the TOML line) named.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import Any

from autopilot.mission import ItemError, fence_from_items, validate_mission
from autopilot.params import ParameterTable
from autopilot.planner.kinds import PLANNER_ORDER
from groundstation.formats import read_text_file
from groundstation.formats.local_toml import PLAN_KEYS, TableReader, parse_local_toml
from groundstation.plan import Plan, PlanFileError, check_items
from runner.traffic_setup import TrafficSetupError, resolve_vessels
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import float32
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.params import ParamsError
from sailcommon.wind_text import wind_both_text
from sitl.run_cli import DEFAULT_HOME, MAX_GUST_SIGMA_M_S, parse_shift, parse_waves, parse_wind, parse_wind_from
from sitl.traffic import TrafficError, VesselSpec, parse_vessels

__all__ = ["ScenarioError", "Scenario", "load_scenario", "parse_scenario", "PLANNERS", "DEFAULT_HOME", "HOLD_S"]

PLANNERS = PLANNER_ORDER
_TOP_KEYS = ("name", "description", "environment", "start", "run", "params", "pass", "vessels")
_PASS_KEYS = ("reached", "min_clearance_m", "max_time_to_target_s", "max_tacks")
_WALL_CLOCK_PARAMETERS = ("FS_GCS_TOUT_S", "FS_GCS_ACTION")


HOLD_S = 2.0
"""The simulated second at which the ground station sets up and arms (sitl --hold-at), and the run begins:
the vehicle has had GPS and wind readings for long enough to pass its pre-arm checks."""


class ScenarioError(ValueError):
    """A scenario file that cannot be run: the message names the file and the key or line."""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Environment:
    wind: str
    """SPEED@DIR, m/s @ degrees the wind blows toward, counter-clockwise from East (sitl --wind); a scenario's
    wind_from (the marine form) is converted to it"""
    waves: str | None = None
    gusts_m_s: float = 0.0
    shifts: tuple[str, ...] = ()
    seed: int = 1


def wind_words(environment: Environment) -> str:
    """The scenario's wind as a person reads it: '5.0 m/s from 045 (compass) = 5 m/s toward -135 deg (CCW from
    East)'."""
    speed, toward = parse_wind(environment.wind)
    return wind_both_text(speed, math.degrees(toward))


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PassCriteria:
    reached: bool = True
    min_clearance_m: float | None = None
    max_time_to_target_s: float | None = None
    max_tacks: int | None = None


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Scenario:
    name: str
    source: str
    description: str = ""
    environment: Environment
    start_xy_m: tuple[float, float] = (0.0, 0.0)
    start_yaw_rad: float = 0.0
    """counter-clockwise from East"""
    max_sim_time_s: float = 600.0
    planner: str = "polar"
    params: tuple[tuple[str, float], ...] = ()
    """vehicle parameters by MAVLink name, in file order"""
    passing: PassCriteria = PassCriteria()
    plan: Plan
    home: LocalFrame = DEFAULT_HOME
    vessels: tuple[VesselSpec, ...] = ()
    """other vessels (sitl.traffic), every `approach` worked out (runner.traffic_setup)"""
    vessel_tables: tuple[dict[str, Any], ...] = ()
    """the same as the simulator's traffic file gives them (sitl --traffic)"""
    declared_vessels: tuple[Any, ...] = ()
    """the file's [[vessels]] as written (an approach is worked out again when the wind changes)"""

    @property
    def waypoints_xy_m(self) -> tuple[tuple[float, float], ...]:
        """The waypoints to reach (NAV_WAYPOINT items up to the target), local metres East, North of home."""
        points = []
        for item in self.plan.mission[1 : self.target_seq + 1]:
            if item.command == M.MAV_CMD_NAV_WAYPOINT:
                east, north, _ = self.home.to_local(item.x * 1e-7, item.y * 1e-7, 0.0)
                points.append((east, north))
        return tuple(points)

    @property
    def target_seq(self) -> int:
        """The mission item whose arrival ends the run: the last waypoint (a loiter or RTL after it is
        what the vehicle does next; the vehicle never reports those reached)."""
        return max(item.seq for item in self.plan.mission[1:] if item.command == M.MAV_CMD_NAV_WAYPOINT)

    def with_environment(self, environment: Environment, *, vessels: object = None) -> Scenario:
        """The scenario in another environment: its vessels' approaches worked out again for that wind.
        vessels: the [[vessels]] tables to work out (None: the ones declared)."""
        declared = self.declared_vessels if vessels is None else vessels
        if not declared and vessels is None:
            return dataclasses.replace(self, environment=environment)
        speed, toward = parse_wind(environment.wind)
        first = next(item for item in self.plan.mission[1:] if item.command == M.MAV_CMD_NAV_WAYPOINT)
        goal = self.home.to_local(first.x * 1e-7, first.y * 1e-7, 0.0)
        try:
            resolved = resolve_vessels(
                list(declared) if isinstance(declared, tuple) else declared,
                where=self.source,
                start_xy_m=self.start_xy_m,
                start_yaw_rad=self.start_yaw_rad,
                goal_xy_m=(goal[0], goal[1]),
                wind_toward_rad=toward,
                wind_speed_m_s=speed,
                release_s=HOLD_S,
            )
            specs = parse_vessels(resolved, source=self.source)
        except (TrafficSetupError, TrafficError) as err:
            raise ScenarioError(str(err)) from None
        return dataclasses.replace(
            self, environment=environment, vessels=specs, vessel_tables=tuple(dict(table) for table in resolved)
        )

    def with_changes(self, *, planner: str | None = None, seed: int | None = None) -> Scenario:
        scenario = self
        if planner is not None:
            if planner not in PLANNERS:
                raise ScenarioError(f"planner must be one of {', '.join(PLANNERS)}, got {planner!r}")
            scenario = dataclasses.replace(scenario, planner=planner)
        if seed is not None:
            if not 0 <= seed < 2**32:
                raise ScenarioError(f"seed must be 0 to 2**32-1, got {seed}")
            scenario = dataclasses.replace(scenario, environment=dataclasses.replace(scenario.environment, seed=seed))
        return scenario


def load_scenario(path: str | Path) -> Scenario:
    path = Path(path)
    try:
        text = read_text_file(path)
    except PlanFileError as err:
        raise ScenarioError(str(err)) from None
    return parse_scenario(text, source=str(path))


def parse_scenario(text: str, *, source: str) -> Scenario:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{source}: not TOML: {err}") from None
    read = TableReader(source)
    try:
        read.keys(data, "", _TOP_KEYS + PLAN_KEYS)
        return _scenario(data, read, text, source)
    except PlanFileError as err:
        raise ScenarioError(str(err)) from None


def _scenario(data: dict[str, Any], read: TableReader, text: str, source: str) -> Scenario:
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise read.fail("name", f"a scenario needs a name (a non-empty string), got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise read.fail("description", f"must be a string, got {description!r}")

    environment = _environment(read, read.table(data.get("environment"), "environment"))

    start = read.table(data.get("start", {}), "start")
    read.keys(start, "start", ("x_m", "y_m", "yaw_deg"))
    start_xy = (
        read.number(start, "x_m", "start", default=0.0, limit=1e6),
        read.number(start, "y_m", "start", default=0.0, limit=1e6),
    )
    yaw_rad = math.radians(read.number(start, "yaw_deg", "start", default=0.0, limit=1e4))

    run = read.table(data.get("run", {}), "run")
    read.keys(run, "run", ("max_sim_time_s", "planner"))
    max_time = read.number(run, "max_sim_time_s", "run", default=600.0, minimum=1.0, limit=86400)
    planner = run.get("planner", "polar")
    if planner not in PLANNERS:
        raise read.fail("run.planner", f"must be one of {', '.join(PLANNERS)}, got {planner!r}")

    params = _params(read, read.table(data.get("params", {}), "params"))
    passing = _passing(read, read.table(data.get("pass", {}), "pass"))

    default = (DEFAULT_HOME.home_lat_deg, DEFAULT_HOME.home_lon_deg, DEFAULT_HOME.home_alt_m)
    plan = parse_local_toml(text, source=source, home=lambda: default)
    home = DEFAULT_HOME
    if "home" in data:  # checked by the plan reader
        table = data["home"]
        home = LocalFrame(float(table["lat_deg"]), float(table["lon_deg"]), float(table.get("alt_m", 0.0)))
    for mission_type in (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE, M.MAV_MISSION_TYPE_RALLY):
        check_items(plan, mission_type, source=source)
    if plan.rally:
        raise read.fail(
            "rally", "the vehicle keeps no rally points (MAV_MISSION_UNSUPPORTED): use [fence.return_point]"
        )
    if not any(item.command == M.MAV_CMD_NAV_WAYPOINT for item in plan.mission[1:]):
        raise read.fail("waypoints", "a scenario needs at least one [[waypoints]] entry (kind waypoint) to sail to")
    _check_as_the_vehicle_does(read, plan, home)
    scenario = Scenario(
        name=name.strip(),
        source=source,
        description=description.strip(),
        environment=environment,
        start_xy_m=start_xy,
        start_yaw_rad=yaw_rad,
        max_sim_time_s=max_time,
        planner=planner,
        params=params,
        passing=passing,
        plan=plan,
        home=home,
        declared_vessels=tuple(data["vessels"]) if isinstance(data.get("vessels"), list) else (),
    )
    if "vessels" in data:
        scenario = scenario.with_environment(environment, vessels=data["vessels"])
    return scenario


def _check_as_the_vehicle_does(read: TableReader, plan: Plan, home: LocalFrame) -> None:
    """The vehicle's own whole-plan checks (no waypoint inside an exclusion zone or outside the inclusion
    zone): a mission it would refuse is a bad file, not a failed run."""
    try:
        fence = fence_from_items(plan.fence)
        validate_mission(plan.mission, fence, home)
    except ItemError as err:
        raise read.fail("waypoints", f"the vehicle would refuse this plan: {err}") from None


def _environment(read: TableReader, table: dict[str, Any]) -> Environment:
    read.keys(table, "environment", ("wind", "wind_from", "waves", "gusts", "shifts", "seed"))
    if ("wind" in table) == ("wind_from" in table):
        raise read.fail(
            "environment",
            'needs one wind: wind = "SPEED@DIR" (toward, degrees CCW from East, as sitl --wind) or wind_from = '
            '"SPEED@FROM" (compass degrees it comes from, as sitl --wind-from)'
            + (", not both" if "wind" in table else ""),
        )

    def parsed(key: str, value: Any, parse: Any) -> str:
        if not isinstance(value, str):
            raise read.fail(key, f"must be a string such as {parse.__doc__ or ''}, got {value!r}".rstrip())
        try:
            parse(value)
        except argparse.ArgumentTypeError as err:
            raise read.fail(key, str(err)) from None
        return value.strip()

    # sitl's own parsers: its limits (what the model integrates) are the scenario's.
    if "wind" in table:
        wind = parsed("environment.wind", table["wind"], parse_wind)
    else:  # the marine form, kept as the toward form every other part reads
        speed, toward = parse_wind_from(parsed("environment.wind_from", table["wind_from"], parse_wind_from))
        wind = f"{speed:g}@{math.degrees(toward):g}"
    waves = parsed("environment.waves", table["waves"], parse_waves) if "waves" in table else None
    gusts = read.number(table, "gusts", "environment", default=0.0, minimum=0.0, limit=MAX_GUST_SIGMA_M_S)
    shifts_value = table.get("shifts", [])
    if not isinstance(shifts_value, list):
        raise read.fail("environment.shifts", f"must be a list of strings T@SPEED@DIR[:RAMP], got {shifts_value!r}")
    shifts = tuple(parsed(f"environment.shifts[{i}]", s, parse_shift) for i, s in enumerate(shifts_value))
    seed = table.get("seed", 1)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise read.fail("environment.seed", f"must be a whole number 0 to 2**32-1, got {seed!r}")
    return Environment(wind=wind, waves=waves, gusts_m_s=gusts, shifts=shifts, seed=seed)


def _params(read: TableReader, table: dict[str, Any]) -> tuple[tuple[str, float], ...]:
    names = ParameterTable.names()
    values = []
    check = ParameterTable()
    for name, value in table.items():
        if name not in names:
            raise read.fail(f"params.{name}", "not a vehicle parameter (see docs/parameters.md)")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise read.fail(f"params.{name}", f"must be a number, got {value!r}")
        if name in _WALL_CLOCK_PARAMETERS:
            raise read.fail(
                f"params.{name}",
                "the ground-station failsafe runs on the wall clock, which a lockstep run does not follow: "
                "a scenario cannot set it",
            )
        wire = float(float32(value)) if abs(value) < 3.5e38 else math.inf  # PARAM_SET carries a float32
        if not math.isfinite(wire):
            raise read.fail(f"params.{name}", f"{value!r} does not fit a MAVLink parameter (float32)")
        try:
            check = check.with_value(name, wire)
        except ParamsError as err:
            raise read.fail(f"params.{name}", str(err)) from None
        values.append((name, float(value)))
    return tuple(values)


def _passing(read: TableReader, table: dict[str, Any]) -> PassCriteria:
    read.keys(table, "pass", _PASS_KEYS)
    max_tacks = table.get("max_tacks")
    if max_tacks is not None and (isinstance(max_tacks, bool) or not isinstance(max_tacks, int) or max_tacks < 0):
        raise read.fail("pass.max_tacks", f"must be a whole number >= 0, got {max_tacks!r}")
    return PassCriteria(
        reached=read.flag(table, "reached", "pass", True),
        min_clearance_m=read.number(table, "min_clearance_m", "pass", limit=1e4)
        if "min_clearance_m" in table
        else None,
        max_time_to_target_s=read.number(table, "max_time_to_target_s", "pass", positive=True, limit=86400)
        if "max_time_to_target_s" in table
        else None,
        max_tacks=max_tacks,
    )
