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

__all__ = [
    "HeadingGains",
    "HeadingControllerState",
    "HeadingCommand",
    "design_heading_gains",
    "update_heading",
    "low_pass",
]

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
    speed_m_s: float = math.nan
    """the low-passed speed of the gain schedule (NaN: not yet measured, the first update takes its input)"""
    drift_rad: float = math.nan
    """the low-passed, limited leeway the integral corrects for (NaN: not yet measured)"""
    helm_rad: float = 0.0
    """the low-passed rudder command: the mean helm the boat is carrying"""
    sail_relief_rad: float = 0.0
    """helm relief: how far the sail is held in from the sail law's angle (grows while the helm is overloaded)"""
    overpowered_s: float = 0.0
    """how long the sail has been turning the boat against a rudder on its limit (the boost's clock)"""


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


def _overpowered(
    state: HeadingControllerState,
    *,
    error_rad: float,
    yaw_rate_rad_s: float,
    speed_m_s: float,
    apparent_wind_angle_rad: float,
    dt_s: float,
    params: ControlParams,
) -> float:
    """How long (s) the sail has been overpowering the rudder: the last command on CTL_RUDMAX_RAD, steering
    toward the course, and the boat turning the other way, with way on and outside a tack (the apparent wind
    more than tack_zone_rad off the bow). 0 when not.

    Past rudder_boost_after_s of it the rudder may go to rudder_boost_limit_rad (measured in the gusty reach
    past a close obstacle: a gust rounded the boat up 60 deg with the rudder on its 15 deg stop, onto the
    obstacle). The delay keeps the boost out of the first seconds of an ordinary turn, when the boat still
    swings the old way: there more rudder only slams the turn (and a gybe). Inside the tack zone more rudder
    brakes a boat that must carry its way through head to wind; elsewhere it costs its drag (quadratic in its
    angle) for nothing. It lasts while the heading error stays beyond integral_hold_error_rad on its side.
    """
    if params.rudder_boost_limit_rad <= params.rudder_limit_rad:
        return 0.0
    if not (math.isfinite(apparent_wind_angle_rad) and abs(apparent_wind_angle_rad) > params.tack_zone_rad):
        return 0.0
    if speed_m_s < params.min_control_speed_m_s or abs(error_rad) <= params.integral_hold_error_rad:
        return 0.0
    last = state.rudder_ref_rad
    if last == 0.0 or math.copysign(1.0, last) != -math.copysign(1.0, error_rad):
        return 0.0  # the last command did not steer toward the course (a positive rudder turns clockwise)
    boosted = state.overpowered_s > params.rudder_boost_after_s
    if boosted or (abs(last) >= params.rudder_limit_rad - 1e-9 and last * yaw_rate_rad_s > 0.0):
        return state.overpowered_s + dt_s
    return 0.0


def low_pass(previous: float, value: float, *, dt_s: float, tau_s: float) -> float:
    """One step of the first-order low-pass 1 / (tau s + 1), discretised exactly for an input held over dt_s.

    A NaN `previous` (no history yet) or tau_s = 0 gives the input itself; DC gain 1, and a step settles as
    1 - exp(-t / tau).
    """
    if tau_s <= 0.0 or not math.isfinite(previous):
        return value
    return previous + (1.0 - math.exp(-dt_s / tau_s)) * (value - previous)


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
    apparent_wind_angle_rad: float = math.nan,
) -> HeadingCommand:
    """One controller update. Headings in any one angle convention that
    increases counter-clockwise (the model's yaw); the error is wrapped, so
    179 deg -> -179 deg is a 2 deg turn. A positive rudder turns to starboard."""
    inputs = (heading_ref_rad, heading_rad, yaw_rate_rad_s, speed_m_s, roll_rad, drift_rad, dt_s)
    if not all(math.isfinite(value) for value in inputs) or dt_s < 0:
        return HeadingCommand(state.rudder_ref_rad, state, valid=False, saturated=False, heading_error_rad=math.nan)
    error = wrap_pi(heading_ref_rad - heading_rad)
    limit = params.drift_limit_rad
    drift = low_pass(state.drift_rad, min(max(drift_rad, -limit), limit), dt_s=dt_s, tau_s=params.drift_filter_s)
    integral = state.integral_rad_s + dt_s * (error - drift)
    filtered_speed = low_pass(state.speed_m_s, abs(speed_m_s), dt_s=dt_s, tau_s=params.speed_filter_s)
    speed = max(filtered_speed, params.min_control_speed_m_s)
    schedule = gains.plant_gain * speed * speed * max(math.cos(roll_rad), _MIN_COS_ROLL)
    rudder = -(gains.k_p * error + gains.k_i * integral - gains.k_d * yaw_rate_rad_s) / schedule
    overpowered_s = _overpowered(
        state,
        error_rad=error,
        yaw_rate_rad_s=yaw_rate_rad_s,
        speed_m_s=filtered_speed,
        apparent_wind_angle_rad=apparent_wind_angle_rad,
        dt_s=dt_s,
        params=params,
    )
    boosted = overpowered_s > params.rudder_boost_after_s
    limit = params.rudder_boost_limit_rad if boosted else params.rudder_limit_rad
    saturated = abs(rudder) > limit
    if saturated:
        rudder = math.copysign(limit, rudder)
        if abs(error) < params.integral_hold_error_rad and gains.k_i * abs(integral) <= limit * schedule:
            # On course, the P and D terms saturate the rudder for a moment (a wave): hold the integral, the
            # mean helm it carries; the reset would take the wave into it.
            integral = state.integral_rad_s
        else:
            # The spec's anti-windup: the integral for which the unclipped law gives exactly the limit.
            integral = (-rudder * schedule - gains.k_p * error + gains.k_d * yaw_rate_rad_s) / gains.k_i
    helm = low_pass(state.helm_rad, rudder, dt_s=dt_s, tau_s=params.helm_filter_s)
    relief = _relieve_helm(state.sail_relief_rad, helm, dt_s=dt_s, params=params)
    if params.astern_reversal and speed_m_s * math.cos(drift_rad) < -params.astern_threshold_m_s:
        # Going astern the water meets the blade from behind and a rudder turns the boat the other way: the
        # law's whole output (P, I and D alike) is negated, which keeps its loop's sign. Only for a boat
        # whose rudder does that (sitl --rudder-flow-sign, a real boat); the reference model's rudder pushes
        # as if the water came from ahead whatever the flow, and a reversed rudder steers it the long way
        # round (benchmarks/out_of_irons.py). The helm estimate keeps the law's own demand.
        rudder = -rudder
    return HeadingCommand(
        rudder,
        HeadingControllerState(
            integral_rad_s=integral,
            rudder_ref_rad=rudder,
            speed_m_s=filtered_speed,
            drift_rad=drift,
            helm_rad=helm,
            sail_relief_rad=relief,
            overpowered_s=overpowered_s,
        ),
        valid=True,
        saturated=saturated,
        heading_error_rad=error,
    )


def _relieve_helm(relief_rad: float, helm_rad: float, *, dt_s: float, params: ControlParams) -> float:
    """Helm relief: an integral loop from the helm to how far the sail is held in from the sail law's angle.

    Eased out, the sail's drive acts off the centreline and turns the boat; when that (plus a seaway's mean
    yaw moment) takes more than sail_helm_relief_start of the rudder limit, the sail comes in, at up to
    sail_helm_relief_rate_rad_s at full helm. Below sail_helm_relief_release it goes out again, slowly; in
    between it stays. The sail law applies it (`sail_reference_rad(..., relief_rad=...)`), never below
    sail_helm_relief_min_rad.
    """
    start, release = params.sail_helm_relief_start, params.sail_helm_relief_release
    fraction = min(abs(helm_rad) / params.rudder_limit_rad, 1.0)
    if start < 1.0 and fraction > start:
        rate = params.sail_helm_relief_rate_rad_s * (fraction - start) / (1.0 - start)
    elif fraction < release:
        rate = -params.sail_helm_release_rate_rad_s * (release - fraction) / release
    else:
        rate = 0.0
    most = max(params.sail_max_rad - params.sail_helm_relief_min_rad, 0.0)
    return min(max(relief_rad + rate * dt_s, 0.0), most)
