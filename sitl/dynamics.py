"""The 14-state sailboat equations of motion, written once for two backends.

`boat_derivatives` is the model of docs/boat-model.md as straight-line
arithmetic over an `ops` namespace: with `CASADI_OPS` it builds the symbolic
expression that `sitl.model` compiles into fast CasADi functions (and whose
exact Jacobians the planner can reuse); with `FLOAT_OPS` it evaluates in plain
Python floats. The second backend is the oracle the first is tested against,
and the "careful scalar Python" the benchmark compares with.

Both branches of every `if_else` are evaluated (CasADi's SX has no
short-circuit), so every denominator is made safe before use.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import casadi as ca

from sailcommon.boat import BoatParams
from sailcommon.state import STATE_SIZE


def _float_sign(value: float) -> float:
    return 1.0 if value > 0 else (-1.0 if value < 0 else 0.0)


FLOAT_OPS = SimpleNamespace(
    sin=math.sin,
    cos=math.cos,
    sqrt=math.sqrt,
    exp=math.exp,
    tanh=math.tanh,
    atan=math.atan,
    atan2=math.atan2,
    fabs=math.fabs,
    sign=_float_sign,
    if_else=lambda condition, if_true, if_false: if_true if condition else if_false,
    fmin=min,
    fmax=max,
)

CASADI_OPS = SimpleNamespace(
    sin=ca.sin,
    cos=ca.cos,
    sqrt=ca.sqrt,
    exp=ca.exp,
    tanh=ca.tanh,
    atan=ca.atan,
    atan2=ca.atan2,
    fabs=ca.fabs,
    sign=ca.sign,
    if_else=ca.if_else,
    fmin=ca.fmin,
    fmax=ca.fmax,
)

_SEPARATION_SCALE_RAD = 25.0 * math.pi / 180.0

RUDDER_FLOW_SIGN_SCALE_M_S = 0.01
"""With the boat's `rudder_flow_sign` on, the rudder's force is multiplied by tanh(u / this): the sign of the
flow along the blade, smoothed over a centimetre a second so that the right-hand side stays smooth through
u = 0 (docs/boat-model.md). tanh(u / 0.01) is exactly +-1.0 in doubles for |u| >= 0.2 m/s."""


@dataclass(frozen=True, slots=True)
class DerivedConstants:
    """Constants of the model that depend only on the boat parameters."""

    h_x: float
    h_y: float
    damping_x: float
    damping_y: float
    damping_z: float
    damping_yaw: float
    damping_pitch: float
    damping_roll: float
    keel_separated_lever_m: float

    @staticmethod
    def of(p: BoatParams) -> DerivedConstants:
        m, g, rho_w = p.mass_kg, p.gravity_m_s2, p.water_density_kg_m3
        h_x = p.buoyancy_height_m + rho_w / m * p.geometric_moi_x_m4
        h_y = p.buoyancy_height_m + rho_w / m * p.geometric_moi_y_m4
        return DerivedConstants(
            h_x=h_x,
            h_y=h_y,
            damping_x=-m / p.damping_x_s,
            damping_y=-m / p.damping_y_s,
            damping_z=-0.5 * p.heave_damping_ratio * math.sqrt(rho_w * p.waterline_area_m2 * g * m),
            damping_yaw=-p.moi_z_kg_m2 / p.yaw_time_constant_s,
            damping_pitch=-2.0 * p.pitch_damping_ratio * math.sqrt(p.moi_y_kg_m2 * m * g * h_y),
            damping_roll=-2.0 * p.roll_damping_ratio * math.sqrt(p.moi_x_kg_m2 * m * g * h_x),
            keel_separated_lever_m=p.keel_lever_m - p.keel_separated_lever_offset_m,
        )


def apparent_wind(ops: Any, *, yaw: Any, vel_x: Any, vel_y: Any, wind_x: Any, wind_y: Any) -> tuple[Any, Any, Any, Any]:
    """Apparent wind in body axes: (a_x, a_y, AWA, AWS); AWA = 0 is head to wind."""
    t_x = wind_x * ops.cos(yaw) + wind_y * ops.sin(yaw)
    t_y = -wind_x * ops.sin(yaw) + wind_y * ops.cos(yaw)
    a_x = t_x - vel_x
    a_y = t_y - vel_y
    awa = ops.atan2(-a_y, -a_x)
    aws = ops.sqrt(a_x * a_x + a_y * a_y)
    return a_x, a_y, awa, aws


def boat_derivatives(
    ops: Any,
    p: BoatParams,
    c: DerivedConstants,
    *,
    t: Any,
    state: Sequence[Any],
    rudder_ref: Any,
    sail_ref: Any,
    wind_x: Any,
    wind_y: Any,
    wave_length: Any,
    wave_direction: Any,
    wave_amplitude: Any,
    boom_side: Any,
) -> list[Any]:
    """d(state)/dt of docs/boat-model.md.

    `boom_side` is +1 or -1 to hold the boom on that side (our gybe model),
    or 0 for the reference's rule, boom on the side given by sign(AWA).
    """
    pi = math.pi
    if_else, sign, fabs = ops.if_else, ops.sign, ops.fabs
    sin, cos, sqrt = ops.sin, ops.cos, ops.sqrt

    def wrap90(angle: Any) -> Any:
        return if_else(angle < -pi / 2, angle + pi, if_else(angle > pi / 2, angle - pi, angle))

    def wrap180(angle: Any) -> Any:
        return if_else(angle < -pi, angle + 2 * pi, if_else(angle > pi, angle - 2 * pi, angle))

    def separation(angle: Any) -> Any:
        ratio = fabs(angle) / _SEPARATION_SCALE_RAD
        return 1.0 - ops.exp(-(ratio * ratio))

    (pos_x, pos_y, pos_z, roll, pitch, yaw, u, v, w, roll_rate, pitch_rate, yaw_rate, rudder, sail) = state
    m, g = p.mass_kg, p.gravity_m_s2
    rho_w, rho_a = p.water_density_kg_m3, p.air_density_kg_m3

    speed = sqrt(u * u + v * v)
    speed_is_zero = speed == 0
    speed_safe = if_else(speed_is_zero, 1.0, speed)

    # Apparent wind and the side the boom is on.
    _, _, awa, aws = apparent_wind(ops, yaw=yaw, vel_x=u, vel_y=v, wind_x=wind_x, wind_y=wind_y)
    side = if_else(boom_side == 0, sign(awa), boom_side)
    sail_set = side * fabs(sail)

    # Sail force. alpha is wrapped so that a boom held across the stern sees
    # the true angle between wind and sail (a no-op in the reference's rule).
    alpha = wrap180(awa - sail_set)
    alpha = if_else(alpha * sail_set < 0, 0.0, alpha)
    alpha_e = wrap90(alpha)
    heel_factor = cos(roll * cos(sail_set))
    pressure_sail = rho_a / 2.0 * aws * aws * heel_factor * heel_factor
    aws_is_zero = aws == 0
    aws_safe = if_else(aws_is_zero, 1.0, aws)
    friction_sail = if_else(aws_is_zero, 0.0, 3.55 * sqrt(p.air_viscosity_m2_s / (aws_safe * p.sail_chord_m)))
    sep_sail = separation(alpha_e)
    drag_sail = friction_sail + 4.0 * pi * alpha_e * alpha_e * sep_sail / p.sail_stretching
    sin_awa, cos_awa = sin(awa), cos(awa)
    fx_att = (2.0 * pi * alpha_e * sin_awa - drag_sail * cos_awa) * p.sail_area_m2 * pressure_sail
    fy_att = (-2.0 * pi * alpha_e * cos_awa - drag_sail * sin_awa) * p.sail_area_m2 * pressure_sail
    sin_alpha = sin(alpha)
    fx_sep = sign(alpha) * pressure_sail * p.sail_area_m2 * sin_alpha * sin_alpha * sin(sail_set)
    fy_sep = -sign(alpha) * pressure_sail * p.sail_area_m2 * sin_alpha * sin_alpha * cos(sail_set)
    sail_x = (1.0 - sep_sail) * fx_att + sep_sail * fx_sep
    sail_y = (1.0 - sep_sail) * fy_att + sep_sail * fy_sep

    # Lateral (keel and hull) force.
    leeway = ops.atan2(v, u)
    leeway_e = wrap90(leeway)
    cos_roll = cos(roll)
    pressure_water = rho_w / 2.0 * speed * speed * cos_roll * cos_roll
    friction_keel = if_else(speed_is_zero, 0.0, 2.66 * sqrt(p.water_viscosity_m2_s / (speed_safe * p.keel_length_m)))
    sep_keel = separation(leeway_e)
    coeff = -(friction_keel + 4.0 * pi * leeway_e * leeway_e * sep_keel / p.keel_stretching)
    sin_leeway, cos_leeway = sin(leeway), cos(leeway)
    lateral_x = (
        (1.0 - sep_keel) * (coeff * cos_leeway + 2.0 * pi * leeway_e * sin_leeway) * pressure_water * p.lateral_area_m2
    )
    lateral_y = (1.0 - sep_keel) * (
        coeff * sin_leeway - 2.0 * pi * leeway_e * cos_leeway
    ) * pressure_water * p.lateral_area_m2 + sep_keel * (
        -sign(leeway) * pressure_water * p.sail_area_m2 * sin_leeway * sin_leeway
    )

    # Rudder force.
    pressure_rudder = rho_w / 2.0 * speed * speed
    rudder_x = -(4.0 * pi / p.rudder_stretching) * rudder * rudder * pressure_rudder * p.rudder_area_m2
    rudder_y = 2.0 * pi * pressure_rudder * p.rudder_area_m2 * rudder
    if p.rudder_flow_sign:
        # Our option (off in the reference boat): the water reaches the blade from astern when u < 0, so its
        # angle of attack against that flow is -rudder and both the lift and the drag reverse (the mirror
        # image of the flow from ahead). A smooth sign keeps the integrator's steps long through u = 0.
        flow_sign = ops.tanh(u / RUDDER_FLOW_SIGN_SCALE_M_S)
        rudder_x = flow_sign * rudder_x
        rudder_y = flow_sign * rudder_y

    # Wave resistance.
    speed_ratio = speed / p.hull_speed_m_s
    wave_resistance = -sign(u) * speed * speed * speed_ratio * speed_ratio * (rho_w / 2.0) * p.lateral_area_m2

    # Waves: one sinusoidal train. wave_length is validated > 0 by the caller.
    omega = sqrt(2.0 * pi * g / wave_length)
    k_x = 2.0 * pi / wave_length * cos(wave_direction)
    k_y = 2.0 * pi / wave_length * sin(wave_direction)
    phase = omega * t - k_x * pos_x - k_y * pos_y
    eta = wave_amplitude * sin(phase)
    slope_x = -k_x * wave_amplitude * cos(phase)
    slope_y = -k_y * wave_amplitude * cos(phase)
    cos_yaw, sin_yaw = cos(yaw), sin(yaw)
    slope_body_x = slope_x * cos_yaw + slope_y * sin_yaw
    slope_body_y = slope_y * cos_yaw - slope_x * sin_yaw

    # Hydrostatics.
    buoyancy = -rho_w * p.waterline_area_m2 * g * (pos_z - eta) + m * g
    buoyancy_x = buoyancy * slope_body_x
    buoyancy_y = buoyancy * slope_body_y
    pitch_lever = c.h_y * sin(pitch + ops.atan(slope_body_x))
    roll_lever = -c.h_x * sin(roll - ops.atan(slope_body_y))

    # Equations of motion.
    sin_roll = sin(roll)
    yaw_dot = yaw_rate * cos_roll + pitch_rate * sin_roll
    side_force = sail_y + lateral_y + rudder_y
    d_u = yaw_dot * v + (sail_x + lateral_x + rudder_x + c.damping_x * u + wave_resistance + buoyancy_x) / m
    d_v = -yaw_dot * u + (side_force * cos_roll + buoyancy_y + c.damping_y * v) / m
    d_w = (side_force * sin_roll + buoyancy - m * g + c.damping_z * w) / m
    h_s = p.sail_pressure_height_m
    d_p = (buoyancy * roll_lever - sail_y * h_s + c.damping_roll * roll_rate) / p.moi_x_kg_m2
    d_q = (
        sail_x * h_s
        - buoyancy * pitch_lever * cos_roll
        + c.damping_pitch * pitch_rate
        - (p.moi_x_kg_m2 - p.moi_z_kg_m2) * roll_rate * yaw_rate
    ) / p.moi_y_kg_m2
    d_r = (
        c.damping_yaw * yaw_rate
        - rudder_y * p.rudder_lever_m
        + sail_y * p.sail_lever_m
        + sail_x * sin(sail_set) * p.mast_sail_lever_m
        + lateral_y * (p.keel_lever_m * (1.0 - sep_keel) + c.keel_separated_lever_m * sep_keel)
    ) / p.moi_z_kg_m2

    rudder_rate = ops.fmin(
        ops.fmax(-p.rudder_gain_1_s * (rudder - rudder_ref), -p.rudder_rate_max_rad_s), p.rudder_rate_max_rad_s
    )
    sail_rate = ops.fmin(ops.fmax(-p.sail_gain_1_s * (sail - sail_ref), -p.sail_rate_max_rad_s), p.sail_rate_max_rad_s)

    return [
        u * cos_yaw - v * sin_yaw,
        v * cos_yaw + u * sin_yaw,
        w,
        roll_rate,
        pitch_rate * cos_roll - yaw_rate * sin_roll,
        yaw_dot,
        d_u,
        d_v,
        d_w,
        d_p,
        d_q,
        d_r,
        rudder_rate,
        sail_rate,
    ]


def symbolic_derivatives(p: BoatParams) -> tuple[ca.Function, Callable[..., Any]]:
    """A CasADi Function f(t, x[14], u[2], env[5], boom) -> xdot[14] of the model.

    u = (rudder_ref, sail_ref); env = (wind_x, wind_y, wave_length,
    wave_direction, wave_amplitude); boom = +1, -1 or 0 (see boat_derivatives).
    Also returns the SX builder, so integrators can inline the expression.
    """
    constants = DerivedConstants.of(p)

    def expression(t: Any, x: Any, u: Any, env: Any, boom: Any) -> Any:
        return ca.vertcat(
            *boat_derivatives(
                CASADI_OPS,
                p,
                constants,
                t=t,
                state=[x[i] for i in range(STATE_SIZE)],
                rudder_ref=u[0],
                sail_ref=u[1],
                wind_x=env[0],
                wind_y=env[1],
                wave_length=env[2],
                wave_direction=env[3],
                wave_amplitude=env[4],
                boom_side=boom,
            )
        )

    t = ca.SX.sym("t")
    x = ca.SX.sym("x", STATE_SIZE)
    u = ca.SX.sym("u", 2)
    env = ca.SX.sym("env", 5)
    boom = ca.SX.sym("boom")
    function = ca.Function(
        "boat_derivatives",
        [t, x, u, env, boom],
        [expression(t, x, u, env, boom)],
        ["t", "x", "u", "env", "boom"],
        ["xdot"],
    )
    return function, expression
