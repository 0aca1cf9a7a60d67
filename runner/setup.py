"""What a scenario means for the two programs: the `sitl` arguments of its world and the
vehicle parameters of its planner. Both backends build the world from the very same
arguments (the in-process one parses them with sitl's own parser), so they cannot differ."""

from __future__ import annotations

import math

from autopilot.planner.kinds import PLANNER_NAMES
from runner.scenario import Scenario
from sailcommon.frames import compass_rad, yaw_ned_from_enu

__all__ = ["HOLD_S", "sitl_arguments", "vehicle_parameters", "PLANNER_PARAMETERS"]

HOLD_S = 2.0
"""The simulated second at which the ground station sets up and arms (sitl --hold-at): the vehicle has
had GPS and wind readings for long enough to pass its pre-arm checks."""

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


def vehicle_parameters(scenario: Scenario) -> tuple[tuple[str, float], ...]:
    """The planner's parameters, then the scenario's own (which win)."""
    return PLANNER_PARAMETERS[scenario.planner] + scenario.params
