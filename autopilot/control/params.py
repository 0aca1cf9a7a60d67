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
    # The weights' ranges are where the LQR design is well-conditioned (tests/test_heading_controller.py
    # designs over the corners of the box): any value a ground station can set gives a working controller.
    lqr_q_heading: float = param(0.1, unit="1/rad^2", doc="LQR weight on the heading error", ge=1e-4, le=1e4)
    lqr_q_yaw_rate: float = param(1.0, unit="s^2/rad^2", doc="LQR weight on the yaw rate", ge=0, le=1e4)
    lqr_q_integral: float = param(
        0.3, unit="1/(rad s)^2", doc="LQR weight on the integral of the heading error", ge=1e-4, le=1e4
    )
    lqr_r: float = param(30.0, unit="1", doc="LQR weight on the control effort", ge=1e-3, le=1e5)
    rudder_limit_rad: float = param(
        math.radians(15.0), unit="rad", doc="largest rudder reference the controller commands", gt=0, le=math.pi / 2
    )
    rudder_boost_limit_rad: float = param(
        math.radians(25.0),
        unit="rad",
        doc="largest rudder reference while the sail overpowers the rudder: the rudder on CTL_RUDMAX_RAD and the "
        "boat turning against it for rudder_boost_after_s, with way on, outside a tack (<= CTL_RUDMAX_RAD: never)",
        gt=0,
        le=math.pi / 2,
    )
    rudder_boost_after_s: float = param(
        0.5,
        unit="s",
        doc="how long the sail must have turned the boat against a rudder on CTL_RUDMAX_RAD before the rudder "
        "may go to rudder_boost_limit_rad (an ordinary turn's first seconds swing the old way)",
        ge=0,
    )
    tack_zone_rad: float = param(
        math.radians(35.0),
        unit="rad",
        doc="apparent wind angle off the bow within which the rudder keeps CTL_RUDMAX_RAD however overpowered "
        "(a tack: more rudder brakes the boat head to wind)",
        ge=0,
        le=math.pi,
    )
    astern_reversal: float = param(
        0.0,
        unit="1",
        doc="1: the rudder command is reversed while the boat makes sternway (a boat whose rudder force follows "
        "the flow: sitl --rudder-flow-sign, a real boat); 0: never (the reference model, whose rudder acts as if "
        "the water came from ahead)",
        ge=0,
        le=1,
        integer=True,
    )
    astern_threshold_m_s: float = param(
        0.05,
        unit="m/s",
        doc="sternway beyond which the astern reversal applies (near zero surge the blade grips neither way, "
        "and an estimated surge is noisy: GPS speed, about 5 cm/s)",
        ge=0,
    )
    integral_hold_error_rad: float = param(
        math.radians(10.0),
        unit="rad",
        doc="anti-windup: while the heading error is within this and the integral "
        "alone does not saturate, a saturated rudder holds the integral (waves saturate it for a moment; the "
        "integral is the mean helm) instead of the spec's reset to the limit (0 = always the reset)",
        ge=0,
        le=math.pi,
    )
    min_control_speed_m_s: float = param(
        0.3,
        unit="m/s",
        doc="speed floor in the gain schedule 1/V^2, so a boat at rest gets finite rudder",
        ge=0.05,
        le=5.0,
    )
    # Seaway: waves swing the speed (the boat is stopped and even pushed astern in every trough of a steep
    # following sea), the leeway and the helm at the encounter period; these filters keep the wave
    # frequency out of the gain schedule, the course-through-the-water correction and the helm estimate.
    speed_filter_s: float = param(
        3.0, unit="s", doc="time constant of the low-pass on the speed in the gain schedule (0 = raw speed)", ge=0
    )
    drift_limit_rad: float = param(
        math.radians(20.0),
        unit="rad",
        doc="largest leeway the integral corrects for (the drift angle is ill-defined when a wave stops the boat)",
        ge=0,
        le=math.pi,
    )
    drift_filter_s: float = param(
        3.0, unit="s", doc="time constant of the low-pass on the (limited) leeway in the integral (0 = raw)", ge=0
    )
    helm_filter_s: float = param(
        3.0,
        unit="s",
        doc="time constant of the helm estimate (the low-passed rudder command) the helm relief reads",
        gt=0,
    )
    sail_helm_relief_start: float = param(
        0.6,
        unit="1",
        doc="helm relief: helm, as a fraction of the rudder limit, above which the sail is sheeted in "
        "to take the sail's yaw moment off the rudder (1 = never)",
        gt=0,
        le=1.0,
    )
    sail_helm_relief_release: float = param(
        0.4,
        unit="1",
        doc="helm relief: helm, as a fraction of the rudder limit, below which the sail may be let out again",
        ge=0,
        le=1.0,
    )
    sail_helm_relief_rate_rad_s: float = param(
        math.radians(1.0),
        unit="rad/s",
        doc="helm relief: how fast the largest allowed sail angle comes in at full "
        "helm (proportionally slower nearer the start)",
        ge=0,
    )
    sail_helm_release_rate_rad_s: float = param(
        math.radians(0.2),
        unit="rad/s",
        doc="helm relief: how fast it goes out again at no helm (proportionally slower nearer the release)",
        ge=0,
    )
    sail_helm_relief_min_rad: float = param(
        math.radians(45.0),
        unit="rad",
        doc="helm relief: the smallest largest-allowed sail angle",
        ge=0,
        le=math.pi / 2,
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
    sail_speed_gain: float = param(
        0.2,
        unit="1/m",
        doc="speed cap (DO_CHANGE_SPEED): how fast the sail's power fraction follows the speed error, per "
        "(m/s x s); the sheet eases while the boat is over the cap and comes back in while it is under",
        gt=0,
        le=10.0,
    )

    def __post_init__(self) -> None:
        validate(self)


def load_control_params(path: str | Path) -> ControlParams:
    """Read a tuning file: a [control] table stating only the values it changes."""
    return load_toml(ControlParams, path, table="control", partial=True)
