"""The 6-DoF sailboat model: derivatives and an adaptive stepper, pure functions.

    from sitl.model import BoatModel, Wave
    model = BoatModel()                      # reference boat; BoatModel(params) for another
    xdot = model.derivatives(t_s, state, rudder_ref_rad=..., sail_ref_rad=...,
                             wind_xy_m_s=(wx, wy), wave=Wave(length_m=..., direction_rad=..., amplitude_m=...))
    state = model.step(t_s, state, dt_s, rudder_ref_rad=..., sail_ref_rad=..., wind_xy_m_s=(wx, wy))

The equations are those of docs/boat-model.md (sitl/dynamics.py), compiled
once per BoatModel into CasADi functions. A BoatModel holds no simulation
state: every call is a function of its arguments (the preallocated buffers it
reuses are scratch space, so one BoatModel must not be shared between threads).

The boom (the sign of the sail angle actually set) is the one piece of
memory the physics has beyond the 14 states: `advance` takes and returns it,
`step` infers it from the state at the start of the interval.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
from collections.abc import MutableSequence, Sequence
from typing import Literal, NamedTuple

import casadi as ca
import numpy as np

from sailcommon import state as S
from sailcommon.boat import BoatParams, reference_boat_params
from sailcommon.casadi_buffers import CasadiBuffers
from sailcommon.state import STATE_NAMES, STATE_SIZE
from sitl.dormand_prince import ERROR_EXPONENT, build_step_function
from sitl.dynamics import symbolic_derivatives
from sitl.jit_cache import compiled_function

__all__ = ["BoatModel", "Wave", "CALM_WATER", "StepResult", "IntegrationError", "STATE_NAMES", "STATE_SIZE"]

Backend = Literal["auto", "jit", "vm"]

_TWO_PI = 2.0 * math.pi
_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0


class IntegrationError(RuntimeError):
    """The stepper could not advance (step size underflow or non-finite state)."""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Wave:
    """One sinusoidal wave train. direction_rad: where the waves travel toward
    (world frame, counter-clockwise from +x). amplitude_m = 0 is flat water."""

    length_m: float = 50.0
    direction_rad: float = 0.0
    amplitude_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.length_m) and self.length_m > 0):
            raise ValueError(f"Wave.length_m must be a finite number > 0 m, got {self.length_m!r}")
        if not math.isfinite(self.direction_rad):
            raise ValueError(f"Wave.direction_rad must be finite, got {self.direction_rad!r}")
        if not (math.isfinite(self.amplitude_m) and self.amplitude_m >= 0):
            raise ValueError(f"Wave.amplitude_m must be a finite number >= 0 m, got {self.amplitude_m!r}")


CALM_WATER = Wave()


class StepResult(NamedTuple):  # (a tuple: made every 0.1 s step, at a third of a frozen dataclass's cost)
    state: np.ndarray
    """The state at t_s + dt_s, shape (14,)."""
    boom_side: int
    """+1 or -1: the side the boom is on at the end (carry it into the next call)."""
    next_step_s: float
    """The integrator's proposal for its next sub-step (pass as first_step_s)."""
    boom_flip_times_s: tuple[float, ...]
    """Times at which the boom crossed to the other side (tacks and gybes) during the interval."""
    substeps: int
    rejected: int


def _find_c_compiler() -> str | None:
    requested = os.environ.get("CC")
    for name in ([requested] if requested else []) + ["gcc", "cc", "clang"]:
        path = shutil.which(name)
        if path:
            return path
    return None


def _compile(function: ca.Function, backend: Backend) -> tuple[ca.Function, Backend]:
    """Compile `function` to native code through the system C compiler when asked or available.

    The interpreted CasADi virtual machine is ~5x slower for the step function
    but needs nothing; "auto" falls back to it when there is no compiler (or
    the compiler fails). The library is cached on disk by a hash of its source
    (sitl.jit_cache), so only the first start on a machine pays the compiler.
    """
    if backend not in ("auto", "jit", "vm"):
        raise ValueError(f"backend must be 'auto', 'jit' or 'vm', got {backend!r}")
    if backend == "vm":
        return function, "vm"
    compiler = _find_c_compiler()
    if compiler is None:
        if backend == "jit":
            raise RuntimeError("backend='jit' needs a C compiler: put gcc, cc or clang on PATH or set $CC")
        return function, "vm"
    try:
        return compiled_function(function, compiler=compiler), "jit"
    except RuntimeError:
        if backend == "jit":
            raise
        return function, "vm"


class BoatModel:
    """The reference sailboat (or the boat of `params`) as pure functions of their inputs."""

    def __init__(
        self,
        params: BoatParams | None = None,
        *,
        rtol: float = 1e-6,
        atol: float = 1e-8,
        max_step_s: float = 0.5,
        backend: Backend = "auto",
    ) -> None:
        if not (0 < rtol < 1 and atol > 0 and max_step_s > 0):
            raise ValueError(f"need 0 < rtol < 1, atol > 0, max_step_s > 0; got {rtol}, {atol}, {max_step_s}")
        self.params = params if params is not None else reference_boat_params()
        self.rtol, self.atol, self.max_step_s = float(rtol), float(atol), float(max_step_s)
        derivative_function, expression = symbolic_derivatives(self.params)
        derivative_function, self.backend = _compile(derivative_function, backend)
        step_function, _ = _compile(build_step_function(expression), self.backend)
        self._derivative = CasadiBuffers(derivative_function)
        self._step = CasadiBuffers(step_function)
        self._step.args[6][0] = self.rtol
        self._step.args[6][1] = self.atol
        self._hysteresis_rad = self.params.gybe_hysteresis_rad

    # -- derivatives --------------------------------------------------------

    def derivatives(
        self,
        t_s: float,
        state: Sequence[float] | np.ndarray,
        *,
        rudder_ref_rad: float,
        sail_ref_rad: float,
        wind_xy_m_s: Sequence[float],
        wave: Wave = CALM_WATER,
        boom_side: int | None = None,
    ) -> np.ndarray:
        """d(state)/dt, shape (14,). boom_side None: the reference's rule (boom
        to leeward of the apparent wind); +1/-1: the boom held on that side."""
        t_arg, _, u_arg, env_arg, boom_arg = self._derivative.args
        x_arg = self._derivative.arg_arrays[1]
        x_arg[:] = _as_state(state)
        t_arg[0] = t_s
        u_arg[0], u_arg[1] = rudder_ref_rad, sail_ref_rad
        _set_environment(env_arg, wind_xy_m_s, wave)
        boom_arg[0] = 0.0 if boom_side is None else _check_boom_side(boom_side)
        _check_scalars(t_s, x_arg, rudder_ref_rad, sail_ref_rad, env_arg, dt_s=0.0)
        self._derivative.call()
        xdot = self._derivative.result_arrays[0].copy()
        if not np.all(np.isfinite(xdot)):
            _check_inputs(t_s, x_arg, rudder_ref_rad, sail_ref_rad, env_arg, dt_s=0.0)
        return xdot

    def boom_side_for(self, state: Sequence[float] | np.ndarray, *, wind_xy_m_s: Sequence[float]) -> int:
        """The side the wind puts the boom on for this state: +1 or -1 (head to wind: +1)."""
        x = _as_state(state)
        yaw, u, v = x[S.YAW], x[S.SURGE], x[S.SWAY]
        wind_x, wind_y = float(wind_xy_m_s[0]), float(wind_xy_m_s[1])
        t_x = wind_x * math.cos(yaw) + wind_y * math.sin(yaw)
        t_y = -wind_x * math.sin(yaw) + wind_y * math.cos(yaw)
        awa = math.atan2(-(t_y - v), -(t_x - u))
        return -1 if awa < 0 else 1

    # -- integration --------------------------------------------------------

    def step(
        self,
        t_s: float,
        state: Sequence[float] | np.ndarray,
        dt_s: float,
        *,
        rudder_ref_rad: float,
        sail_ref_rad: float,
        wind_xy_m_s: Sequence[float],
        wave: Wave = CALM_WATER,
    ) -> np.ndarray:
        """The state after dt_s with the references held, shape (14,).

        The boom starts on the side the wind puts it at t_s; use `advance` to
        carry the boom (and the step size) from one interval to the next.
        """
        return self.advance(
            t_s,
            state,
            dt_s,
            rudder_ref_rad=rudder_ref_rad,
            sail_ref_rad=sail_ref_rad,
            wind_xy_m_s=wind_xy_m_s,
            wave=wave,
        ).state

    def advance(
        self,
        t_s: float,
        state: Sequence[float] | np.ndarray,
        dt_s: float,
        *,
        rudder_ref_rad: float,
        sail_ref_rad: float,
        wind_xy_m_s: Sequence[float],
        wave: Wave = CALM_WATER,
        boom_side: int | None = None,
        first_step_s: float | None = None,
    ) -> StepResult:
        """Integrate over [t_s, t_s + dt_s] with adaptive Dormand-Prince 5(4).

        The boom is an event: it stays on `boom_side` until the apparent wind
        has crossed to the other side by more than the boat's
        gybe_hysteresis_rad beyond dead astern (crossing head to wind, a tack,
        flips it at once), then it flips between two sub-steps. Each sub-step
        thus integrates smooth dynamics, which is what keeps a dead run fast.
        """
        if not (math.isfinite(dt_s) and dt_s >= 0):
            raise ValueError(f"dt_s must be a finite number >= 0 s, got {dt_s!r}")
        t_arg, h_arg, _, u_arg, env_arg, boom_arg, _ = self._step.args
        _, err_out, awa_out = self._step.results
        x = self._step.arg_arrays[2]
        # array.array to array.array: a sub-step's copy at a third of numpy's cost (the same memory as x)
        x_buffer, x_new_buffer = self._step.args[2], self._step.results[0]
        x[:] = _as_state(state)
        u_arg[0], u_arg[1] = rudder_ref_rad, sail_ref_rad
        _set_environment(env_arg, wind_xy_m_s, wave)
        if boom_side is None:
            boom = self.boom_side_for(x, wind_xy_m_s=wind_xy_m_s)
        else:
            boom = boom_side if type(boom_side) is int and boom_side in (1, -1) else _check_boom_side(boom_side)
        boom_arg[0] = boom
        _check_scalars(t_s, x, rudder_ref_rad, sail_ref_rad, env_arg, dt_s=dt_s)

        t = float(t_s)
        t_end = t + dt_s
        h = self.max_step_s if first_step_s is None else min(float(first_step_s), self.max_step_s)
        if not h > 0:
            raise ValueError(f"first_step_s must be > 0, got {first_step_s!r}")
        proposal = h
        min_step = 1e-10 * max(1.0, dt_s)
        gybes: list[float] = []
        substeps = rejected = 0
        limit_band = math.pi - self._hysteresis_rad
        while True:
            remaining = t_end - t
            if remaining <= 1e-12 * max(1.0, abs(t_end)):
                break
            last = h >= remaining
            step_h = remaining if last else h
            t_arg[0] = t
            h_arg[0] = step_h
            self._step.call()
            err = err_out[0]
            if err <= 1.0:
                substeps += 1
                t = t_end if last else t + step_h
                x_buffer[:] = x_new_buffer
                factor = _MAX_FACTOR if err == 0.0 else min(_MAX_FACTOR, _SAFETY * err**ERROR_EXPONENT)
                proposal = min(step_h * factor, self.max_step_s)
                if not last:
                    h = proposal
                awa = awa_out[0]
                if (awa < 0) != (boom < 0) and abs(awa) < limit_band and awa != 0.0:
                    boom = -boom
                    boom_arg[0] = boom
                    gybes.append(float(t))
            else:
                # err > 1, or NaN: a trial step too long for a stiff moment can
                # overflow; only non-finite inputs make that fatal.
                if not err > 1.0:
                    _check_inputs(t_s, x, rudder_ref_rad, sail_ref_rad, env_arg, dt_s=dt_s)
                rejected += 1
                factor = _SAFETY * err**ERROR_EXPONENT if err > 1.0 else _MIN_FACTOR
                h = step_h * max(_MIN_FACTOR, factor)
                if h < min_step:
                    raise IntegrationError(
                        f"step size underflow at t = {t:.6f} s (h = {h:.3g} s) from state {x.tolist()}"
                    )
        result = x.copy()
        # The reference keeps yaw in (-2 pi, 2 pi); so do we, so states compare.
        result[S.YAW] = math.fmod(result[S.YAW], _TWO_PI)
        return StepResult(result, boom, proposal, tuple(gybes), substeps, rejected)


def _as_state(state: Sequence[float] | np.ndarray) -> np.ndarray:
    array = np.asarray(state, dtype=float)
    if array.shape != (STATE_SIZE,):
        raise ValueError(
            f"state must have shape ({STATE_SIZE},) in the order {', '.join(STATE_NAMES)}; got shape {array.shape}"
        )
    return array


def _check_boom_side(boom_side: int) -> int:
    if boom_side not in (1, -1):
        raise ValueError(f"boom_side must be +1 or -1, got {boom_side!r}")
    return int(boom_side)


def _set_environment(env: MutableSequence[float], wind_xy_m_s: Sequence[float], wave: Wave) -> None:
    if len(wind_xy_m_s) != 2:
        raise ValueError(f"wind_xy_m_s must be (wind_x, wind_y) in m/s, got {wind_xy_m_s!r}")
    env[0], env[1] = wind_xy_m_s
    env[2], env[3], env[4] = wave.length_m, wave.direction_rad, wave.amplitude_m


def _check_scalars(
    t_s: float, x: np.ndarray, rudder_ref: float, sail_ref: float, env: Sequence[float], *, dt_s: float
) -> None:
    # The clipped actuator law turns a NaN reference into a finite rate, so
    # references must be checked up front; one sum keeps the hot path cheap.
    if not math.isfinite(t_s + rudder_ref + sail_ref + env[0] + env[1]):
        _check_inputs(t_s, x, rudder_ref, sail_ref, env, dt_s=dt_s)


def _check_inputs(
    t_s: float, x: np.ndarray, rudder_ref: float, sail_ref: float, env: Sequence[float], *, dt_s: float
) -> None:
    """Raise ValueError naming the first non-finite input (called only on failure)."""
    named = {
        "t_s": t_s,
        "dt_s": dt_s,
        "rudder_ref_rad": rudder_ref,
        "sail_ref_rad": sail_ref,
        "wind_xy_m_s[0]": env[0],
        "wind_xy_m_s[1]": env[1],
    }
    named.update({f"state[{i}] ({name})": x[i] for i, name in enumerate(STATE_NAMES)})
    for name, value in named.items():
        if not math.isfinite(value):
            raise ValueError(f"{name} must be finite, got {value!r}")
