"""The heading controller: a PID whose gains come from an LQR design on the yaw model.

Design (docs/boat-model.md): state (heading error, yaw rate, integral of the
error), A = [[0, 1, 0], [0, -1/T_yaw, 0], [-1, 0, 0]], B = [0, 1, 1]^T, the
continuous Riccati equation gives K = B^T P / R, and K_P = K[0],
K_D = K[1], K_I = -K[2]. The rudder is scheduled by the plant gain
b V^2 cos(roll), b = d_r A_r pi rho_w / I_z, so one design holds at every
speed. The controller is a pure function: its memory (the integral and the
last command) is an explicit state value passed in and returned.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import scipy.linalg

from autopilot.control.params import ControlParams
from sailcommon.angles import wrap_pi
from sailcommon.boat import BoatParams

__all__ = ["HeadingGains", "HeadingControllerState", "HeadingCommand", "design_heading_gains", "update_heading"]

# Below this cos(roll) the 1/cos schedule would demand absurd rudder; a boat
# heeled past ~84 deg is being knocked down, and full rudder is all there is.
_MIN_COS_ROLL = 0.1


@dataclasses.dataclass(frozen=True, slots=True)
class HeadingGains:
    k_p: float
    """proportional gain [1/s^2 per rad of error, before the plant schedule]"""
    k_i: float
    """integral gain [1/s^3 per rad s]"""
    k_d: float
    """yaw-rate gain [1/s]"""
    plant_gain: float
    """b = d_r A_r pi rho_w / I_z [1/m^2]: yaw acceleration per rudder radian per (m/s)^2"""


@dataclasses.dataclass(frozen=True, slots=True)
class HeadingControllerState:
    integral_rad_s: float = 0.0
    """integral of (heading error - drift) [rad s]"""
    rudder_ref_rad: float = 0.0
    """the last command, held when an update's inputs are invalid"""


@dataclasses.dataclass(frozen=True, slots=True)
class HeadingCommand:
    rudder_ref_rad: float
    state: HeadingControllerState
    valid: bool
    """False when an input was not finite or dt_s < 0: the last command is held."""
    saturated: bool
    heading_error_rad: float


def design_heading_gains(boat: BoatParams, params: ControlParams) -> HeadingGains:
    t_yaw = boat.yaw_time_constant_s
    a = np.array([[0.0, 1.0, 0.0], [0.0, -1.0 / t_yaw, 0.0], [-1.0, 0.0, 0.0]])
    b = np.array([[0.0], [1.0], [1.0]])
    q = np.diag([params.lqr_q_heading, params.lqr_q_yaw_rate, params.lqr_q_integral])
    r = np.array([[params.lqr_r]])
    p = scipy.linalg.solve_continuous_are(a, b, q, r)
    k = (b.T @ p / params.lqr_r).ravel()
    plant_gain = boat.rudder_lever_m * boat.rudder_area_m2 * math.pi * boat.water_density_kg_m3 / boat.moi_z_kg_m2
    return HeadingGains(k_p=float(k[0]), k_i=float(-k[2]), k_d=float(k[1]), plant_gain=plant_gain)


def update_heading(
    state: HeadingControllerState,
    *,
    heading_ref_rad: float,
    heading_rad: float,
    yaw_rate_rad_s: float,
    speed_m_s: float,
    roll_rad: float,
    drift_rad: float,
    dt_s: float,
    gains: HeadingGains,
    params: ControlParams,
) -> HeadingCommand:
    """One controller update. Headings in any one angle convention that
    increases counter-clockwise (the model's yaw); the error is wrapped, so
    179 deg -> -179 deg is a 2 deg turn. A positive rudder turns to starboard."""
    inputs = (heading_ref_rad, heading_rad, yaw_rate_rad_s, speed_m_s, roll_rad, drift_rad, dt_s)
    if not all(math.isfinite(value) for value in inputs) or dt_s < 0:
        return HeadingCommand(state.rudder_ref_rad, state, valid=False, saturated=False, heading_error_rad=math.nan)
    error = wrap_pi(heading_ref_rad - heading_rad)
    integral = state.integral_rad_s + dt_s * (error - drift_rad)
    speed = max(abs(speed_m_s), params.min_control_speed_m_s)
    schedule = gains.plant_gain * speed * speed * max(math.cos(roll_rad), _MIN_COS_ROLL)
    rudder = -(gains.k_p * error + gains.k_i * integral - gains.k_d * yaw_rate_rad_s) / schedule
    limit = params.rudder_limit_rad
    saturated = abs(rudder) > limit
    if saturated:
        rudder = math.copysign(limit, rudder)
        # Anti-windup: the integral for which the unclipped law gives exactly the limit.
        integral = (-rudder * schedule - gains.k_p * error + gains.k_d * yaw_rate_rad_s) / gains.k_i
    return HeadingCommand(
        rudder, HeadingControllerState(integral_rad_s=integral, rudder_ref_rad=rudder),
        valid=True, saturated=saturated, heading_error_rad=error,
    )
