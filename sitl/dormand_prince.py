"""One Dormand-Prince 5(4) step of the boat model as a single CasADi Function.

The seven stages, the fifth-order solution, the embedded error estimate and
its weighted RMS norm are one straight-line expression, so a trial step costs
one call into compiled code; the step-size control around it is a few lines
of Python in `sitl.model`. No FSAL: the references change at every control
interval, and one extra stage is cheaper than passing k7 back and forth.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import casadi as ca

from sailcommon.state import STATE_SIZE
from sitl.dynamics import CASADI_OPS, apparent_wind

# Dormand & Prince (1980), the tableau of scipy's RK45 and MATLAB's ode45.
_A = (
    (),
    (1 / 5,),
    (3 / 40, 9 / 40),
    (44 / 45, -56 / 15, 32 / 9),
    (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
    (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
    (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84),
)
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_B4 = (5179 / 57600, 0.0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40)
_E = tuple(b5 - b4 for b5, b4 in zip(_B5, _B4, strict=True))

ERROR_EXPONENT = -1.0 / 5.0  # step-size law h_new = h * (safety * err^(-1/5))


def build_step_function(expression: Callable[..., Any]) -> ca.Function:
    """f(t, h, x, u, env, boom, tol) -> (x_new, err_norm, awa_new).

    tol = (rtol, atol). err_norm <= 1 means the step is accepted (the norm of
    scipy's solve_ivp). awa_new is the apparent wind angle at x_new, for the
    boom's gybe test without a second call.
    """
    t = ca.SX.sym("t")
    h = ca.SX.sym("h")
    x = ca.SX.sym("x", STATE_SIZE)
    u = ca.SX.sym("u", 2)
    env = ca.SX.sym("env", 5)
    boom = ca.SX.sym("boom")
    tol = ca.SX.sym("tol", 2)

    stages: list[Any] = []
    for a_row, c in zip(_A, _C, strict=True):
        x_stage = x
        for a, k in zip(a_row, stages, strict=True):  # stage i has i coefficients
            if a != 0.0:
                x_stage = x_stage + (h * a) * k
        stages.append(expression(t + c * h, x_stage, u, env, boom))
    x_new = x
    error = 0
    for b, e, k in zip(_B5, _E, stages, strict=True):
        if b != 0.0:
            x_new = x_new + (h * b) * k
        if e != 0.0:
            error = error + (h * e) * k
    scale = tol[1] + tol[0] * ca.fmax(ca.fabs(x), ca.fabs(x_new))
    err_norm = ca.sqrt(ca.sumsqr(error / scale) / STATE_SIZE)
    _, _, awa_new, _ = apparent_wind(
        CASADI_OPS, yaw=x_new[5], vel_x=x_new[6], vel_y=x_new[7], wind_x=env[0], wind_y=env[1]
    )
    return ca.Function(
        "boat_dp45_step",
        [t, h, x, u, env, boom, tol],
        [x_new, err_norm, awa_new],
        ["t", "h", "x", "u", "env", "boom", "tol"],
        ["x_new", "err_norm", "awa_new"],
    )
