"""The inner loop closed around the 6-DoF model in one process: no sockets, no clock.

The model is stepped at the heading controller's interval; the controller
and sail law are the autopilot's own code (`autopilot.control`), fed from the
true state (heading, yaw rate, speed, heel, leeway, apparent wind) plus
optional seeded heading noise. Used by the polar tool and by tests; the
MAVLink processes wire the same pieces through sensors instead.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from autopilot.control.heading import (
    HeadingControllerState,
    HeadingGains,
    design_heading_gains,
    update_heading,
)
from autopilot.control.params import ControlParams
from autopilot.control.sail_law import update_sheet
from sailcommon import state as S
from sitl.dynamics import FLOAT_OPS, apparent_wind
from sitl.model import CALM_WATER, BoatModel, Wave

__all__ = ["LoopState", "Trajectory", "ClosedLoop", "start_state"]


def start_state(*, yaw_rad: float = 0.0, speed_m_s: float = 0.0, sail_rad: float = 0.0) -> np.ndarray:
    """A boat upright on the waterline, heading yaw_rad, moving forward at speed_m_s."""
    state = np.zeros(14)
    state[S.YAW] = yaw_rad
    state[S.SURGE] = speed_m_s
    state[S.SAIL] = sail_rad
    return state


@dataclasses.dataclass(frozen=True, slots=True)
class LoopState:
    t_s: float
    boat: np.ndarray
    boom_side: int | None
    next_step_s: float | None
    controller: HeadingControllerState
    sail_ref_rad: float
    next_sail_update_s: float


@dataclasses.dataclass(frozen=True, slots=True)
class Trajectory:
    """Samples at every control interval (the initial state first)."""

    t_s: np.ndarray
    states: np.ndarray  # (n, 14)
    heading_ref_rad: np.ndarray
    rudder_ref_rad: np.ndarray
    sail_ref_rad: np.ndarray
    boom_flip_times_s: tuple[float, ...]
    final: LoopState


class ClosedLoop:
    """Model + heading controller + sail law, for one boat, wind and sea."""

    def __init__(
        self,
        model: BoatModel,
        *,
        wind_xy_m_s: tuple[float, float],
        wave: Wave = CALM_WATER,
        control: ControlParams | None = None,
    ) -> None:
        self.model = model
        self.control = control if control is not None else ControlParams()
        self.gains: HeadingGains = design_heading_gains(model.params, self.control)
        self.wind_xy_m_s = (float(wind_xy_m_s[0]), float(wind_xy_m_s[1]))
        self.wave = wave

    def initial(self, boat_state: np.ndarray, *, t_s: float = 0.0) -> LoopState:
        return LoopState(
            t_s=t_s,
            boat=np.asarray(boat_state, dtype=float).copy(),
            boom_side=None,
            next_step_s=None,
            controller=HeadingControllerState(),
            sail_ref_rad=float(boat_state[S.SAIL]),
            next_sail_update_s=t_s,
        )

    def step(
        self, loop: LoopState, *, heading_ref_rad: float, heading_noise_rad: float = 0.0
    ) -> tuple[LoopState, tuple[float, ...], float]:
        """One control interval: measure, control, trim, advance the model.

        Returns the new loop state, the gybe times within the interval and the
        rudder reference commanded.
        """
        dt_s = self.control.heading_period_s
        x = loop.boat
        u, v = x[S.SURGE], x[S.SWAY]
        speed = math.hypot(u, v)
        drift = math.atan2(v, u) if speed > 0 else 0.0
        _, _, awa, aws = apparent_wind(
            FLOAT_OPS, yaw=x[S.YAW], vel_x=u, vel_y=v, wind_x=self.wind_xy_m_s[0], wind_y=self.wind_xy_m_s[1]
        )
        command = update_heading(
            loop.controller,
            heading_ref_rad=heading_ref_rad,
            heading_rad=x[S.YAW] + heading_noise_rad,
            yaw_rate_rad_s=x[S.YAW_RATE],
            speed_m_s=speed,
            roll_rad=x[S.ROLL],
            drift_rad=drift,
            dt_s=dt_s,
            gains=self.gains,
            params=self.control,
            apparent_wind_angle_rad=awa,
        )
        sheet = update_sheet(
            loop.sail_ref_rad,
            loop.next_sail_update_s,
            t_s=loop.t_s,
            apparent_wind_angle_rad=awa,
            apparent_wind_speed_m_s=aws,
            sail_stretching=self.model.params.sail_stretching,
            params=self.control,
            relief_rad=command.state.sail_relief_rad,
        )
        sail_ref, next_sail = sheet.sail_ref_rad, sheet.next_update_s
        result = self.model.advance(
            loop.t_s,
            x,
            dt_s,
            rudder_ref_rad=command.rudder_ref_rad,
            sail_ref_rad=sail_ref,
            wind_xy_m_s=self.wind_xy_m_s,
            wave=self.wave,
            boom_side=loop.boom_side,
            first_step_s=loop.next_step_s,
        )
        new = LoopState(
            t_s=loop.t_s + dt_s,
            boat=result.state,
            boom_side=result.boom_side,
            next_step_s=result.next_step_s,
            controller=command.state,
            sail_ref_rad=sail_ref,
            next_sail_update_s=next_sail,
        )
        return new, result.boom_flip_times_s, command.rudder_ref_rad

    def run(
        self,
        loop: LoopState,
        *,
        duration_s: float,
        heading_ref_rad: float | Callable[[float], float],
        heading_noise_std_rad: float = 0.0,
        seed: int | None = None,
    ) -> Trajectory:
        """Run for duration_s; heading_ref_rad may be a function of time. Seeded noise is reproducible."""
        rng = np.random.default_rng(seed)
        steps = int(round(duration_s / self.control.heading_period_s))
        reference = heading_ref_rad if callable(heading_ref_rad) else (lambda _t, value=heading_ref_rad: value)
        times = np.empty(steps + 1)
        states = np.empty((steps + 1, 14))
        refs = np.empty(steps + 1)
        rudders = np.empty(steps + 1)
        sails = np.empty(steps + 1)
        times[0], states[0] = loop.t_s, loop.boat
        gybes: list[float] = []
        for i in range(steps):
            ref = float(reference(loop.t_s))
            noise = float(rng.normal(0.0, heading_noise_std_rad)) if heading_noise_std_rad > 0 else 0.0
            loop, gybe_times, rudder = self.step(loop, heading_ref_rad=ref, heading_noise_rad=noise)
            gybes.extend(gybe_times)
            times[i + 1], states[i + 1] = loop.t_s, loop.boat
            refs[i], rudders[i], sails[i] = ref, rudder, loop.sail_ref_rad
        # The last sample starts no interval: it repeats the commands in force.
        refs[steps] = refs[steps - 1] if steps else float(reference(loop.t_s))
        rudders[steps] = rudders[steps - 1] if steps else loop.controller.rudder_ref_rad
        sails[steps] = loop.sail_ref_rad
        return Trajectory(
            t_s=times,
            states=states,
            heading_ref_rad=refs,
            rudder_ref_rad=rudders,
            sail_ref_rad=sails,
            boom_flip_times_s=tuple(gybes),
            final=loop,
        )
