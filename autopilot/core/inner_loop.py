"""The inner loop: the heading controller (every CTL_PERIOD_S of sensor time; between its updates the
rudder holds) and the sail law."""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.control.heading import HeadingCommand, HeadingGains, update_heading
from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_power_fraction, update_sheet
from autopilot.core.state import VehicleState
from sailcommon.boat import BoatParams

__all__ = ["InnerLoop", "inner_loop"]


class InnerLoop(NamedTuple):
    command: HeadingCommand
    heading_updated_s: float | None
    sail_ref_rad: float
    next_sail_update_s: float
    sail_power: float


def inner_loop(
    state: VehicleState,
    course_rad: float,
    *,
    t: float,
    dt: float,
    gains: HeadingGains,
    control: ControlParams,
    boat: BoatParams,
) -> InnerLoop:
    estimate = state.estimate
    heading_due = state.heading_updated_s is None or t >= state.heading_updated_s + control.heading_period_s - 1e-9
    if heading_due:
        heading_dt = dt if state.heading_updated_s is None else max(0.0, t - state.heading_updated_s)
        command = update_heading(
            state.controller,
            heading_ref_rad=course_rad,
            heading_rad=estimate.yaw_rad,
            yaw_rate_rad_s=estimate.yaw_rate_rad_s,
            speed_m_s=estimate.speed_m_s,
            roll_rad=estimate.roll_rad,
            drift_rad=estimate.drift_rad,
            dt_s=heading_dt,
            gains=gains,
            params=control,
            apparent_wind_angle_rad=estimate.apparent_wind_angle_rad if estimate.wind_time_s is not None else math.nan,
        )
    else:
        command = HeadingCommand(
            state.controller.rudder_ref_rad, state.controller, valid=True, saturated=False, heading_error_rad=math.nan
        )
    sail, next_sail = state.sail_ref_rad, state.next_sail_update_s
    power = sail_power_fraction(
        state.sail_power,
        speed_m_s=estimate.speed_m_s,
        cap_m_s=state.speed_cap_m_s,
        dt_s=dt,
        gain=control.sail_speed_gain,
    )
    if estimate.wind_time_s is not None:
        sheet = update_sheet(
            sail,
            next_sail,
            t_s=t,
            apparent_wind_angle_rad=estimate.apparent_wind_angle_rad,
            apparent_wind_speed_m_s=estimate.apparent_wind_speed_m_s,
            sail_stretching=boat.sail_stretching,
            params=control,
            relief_rad=command.state.sail_relief_rad,
            power=power,
        )
        sail, next_sail = sheet.sail_ref_rad, sheet.next_update_s
    return InnerLoop(command, t if heading_due else state.heading_updated_s, sail, next_sail, power)
