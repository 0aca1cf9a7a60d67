"""What a scenario means for the two programs: the `sitl` arguments of its world and the
vehicle parameters of its planner. Both backends build the world from the very same
arguments (the in-process one parses them with sitl's own parser), so they cannot differ."""

from __future__ import annotations

import math

from autopilot.params import ParameterTable
from autopilot.planner.kinds import PLANNER_NAMES
from runner.scenario import HOLD_S, Scenario
from sailcommon.frames import compass_rad, yaw_ned_from_enu
from sitl.model import CALM_WATER
from sitl.run_cli import parse_shift, parse_waves, parse_wind, sim_config
from sitl.server import SimConfig

__all__ = ["HOLD_S", "sitl_arguments", "vehicle_parameters", "scenario_parameter_table", "PLANNER_PARAMETERS"]


PLANNER_PARAMETERS: dict[str, tuple[tuple[str, float], ...]] = {
    name: (("NAV_PLANNER", float(kind)),) for kind, name in PLANNER_NAMES.items()
}
# The paper's planner as the paper ran it: its 50 s horizon, re-planned every 50 s.
PLANNER_PARAMETERS["paper"] += (("NAV_REPLAN_S", 50.0),)


def sitl_arguments(scenario: Scenario) -> list[str]:
    """The world: wind, sea, start, clock (lockstep, held for the arm, stopped at the time limit)."""
    environment = scenario.environment
    heading_deg = math.degrees(compass_rad(yaw_ned_from_enu(scenario.start_yaw_rad)))
    home = scenario.home
    arguments = [
        "--lockstep",
        "--hold-at",
        repr(HOLD_S),
        "--duration",
        repr(HOLD_S + scenario.max_sim_time_s),
        "--seed",
        str(environment.seed),
        "--wind",
        environment.wind,
        "--gusts",
        repr(environment.gusts_m_s),
        "--home",
        f"{home.home_lat_deg!r},{home.home_lon_deg!r},{home.home_alt_m!r}",
        "--start",
        f"{scenario.start_xy_m[0]!r},{scenario.start_xy_m[1]!r}",
        "--heading",
        repr(heading_deg),
    ]
    if environment.waves is not None:
        arguments += ["--waves", environment.waves]
    for shift in environment.shifts:
        arguments += ["--shift", shift]
    return arguments


def world_config(scenario: Scenario) -> SimConfig:
    """The world sitl_arguments describes, built directly (the in-process backend: no argument strings to
    parse back); tests/test_runner_units.py holds it equal to sitl's own reading of those arguments."""
    environment = scenario.environment
    return sim_config(
        wind=parse_wind(environment.wind),
        gusts_m_s=environment.gusts_m_s,
        shifts=tuple(parse_shift(shift) for shift in environment.shifts),
        wave=parse_waves(environment.waves) if environment.waves is not None else CALM_WATER,
        home=scenario.home,
        heading_deg=math.degrees(compass_rad(yaw_ned_from_enu(scenario.start_yaw_rad))),
        start_xy_m=scenario.start_xy_m,
        lockstep=True,
        hold_at_s=HOLD_S,
        duration_s=HOLD_S + scenario.max_sim_time_s,
        seed=environment.seed,
    )


def vehicle_parameters(scenario: Scenario) -> tuple[tuple[str, float], ...]:
    """The planner's parameters, then the scenario's own (which win)."""
    return PLANNER_PARAMETERS[scenario.planner] + scenario.params


def scenario_parameter_table(scenario: Scenario) -> ParameterTable:
    """The vehicle's parameters once the scenario's are set (vehicle_parameters, in order, the last winning)."""
    return ParameterTable.from_dict(dict(vehicle_parameters(scenario)), source=scenario.source)
