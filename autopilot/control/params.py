"""Tunables of the inner loop: the heading controller's design and the sail law."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from sailcommon.params import load_toml, param, validate

__all__ = ["ControlParams", "load_control_params"]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class ControlParams:
    # LQR design of the heading PID (docs/boat-model.md): Q = diag(q_heading, q_yaw_rate, q_integral), R = r.
    lqr_q_heading: float = param(0.1, unit="1/rad^2", doc="LQR weight on the heading error", gt=0)
    lqr_q_yaw_rate: float = param(1.0, unit="s^2/rad^2", doc="LQR weight on the yaw rate", ge=0)
    lqr_q_integral: float = param(0.3, unit="1/(rad s)^2", doc="LQR weight on the integral of the heading error", gt=0)
    lqr_r: float = param(30.0, unit="1", doc="LQR weight on the control effort", gt=0)
    rudder_limit_rad: float = param(
        math.radians(15.0), unit="rad", doc="largest rudder reference the controller commands", gt=0, le=math.pi / 2
    )
    min_control_speed_m_s: float = param(
        0.3, unit="m/s", doc="speed floor in the gain schedule 1/V^2, so a boat at rest gets finite rudder", gt=0
    )
    heading_period_s: float = param(0.1, unit="s", doc="heading controller update interval", gt=0, le=5.0)
    sail_period_s: float = param(2.0, unit="s", doc="sail law update interval (the sheet winch is slow)", gt=0, le=60.0)
    sail_max_angle_of_attack_rad: float = param(
        math.radians(14.0), unit="rad", doc="sail law: largest angle of attack the trim aims for", ge=0, lt=math.pi / 2
    )
    sail_depower_wind_speed_m_s: float = param(
        6.0, unit="m/s", doc="sail law: apparent wind above which the angle of attack shrinks as (v0/AWS)^2", gt=0
    )
    sail_max_rad: float = param(math.pi / 2, unit="rad", doc="largest sheet (sail) reference", gt=0, le=math.pi / 2)

    def __post_init__(self) -> None:
        validate(self)


def load_control_params(path: str | Path) -> ControlParams:
    """Read a tuning file: a [control] table stating only the values it changes."""
    return load_toml(ControlParams, path, table="control", partial=True)
