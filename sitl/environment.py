"""The world's wind and sea: mean wind with scheduled shifts, seeded gusts, waves.

Pure: the gust state is an explicit value and the random draws are inputs,
so the process that owns the random generator decides reproducibility.

Gusts are two Ornstein-Uhlenbeck processes (speed and direction) with a
common time constant, discretised exactly: x' = a x + sigma sqrt(1 - a^2) n,
a = exp(-dt / tau), n ~ N(0, 1). Their stationary standard deviations are
the given intensities.
"""

from __future__ import annotations

import dataclasses
import math

from sailcommon.angles import wrap_pi
from sailcommon.frames import wind_vector_toward_enu

__all__ = ["WindShift", "WindParams", "GustState", "mean_wind", "step_gusts", "true_wind_xy"]


@dataclasses.dataclass(frozen=True, slots=True)
class WindShift:
    """From at_s on, the mean wind turns to speed_m_s blowing toward toward_rad, linearly over ramp_s."""

    at_s: float
    speed_m_s: float
    toward_rad: float
    ramp_s: float = 10.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.at_s) and self.at_s >= 0):
            raise ValueError(f"wind shift time must be >= 0 s, got {self.at_s!r}")
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s >= 0):
            raise ValueError(f"wind shift speed must be >= 0 m/s, got {self.speed_m_s!r}")
        if not math.isfinite(self.toward_rad):
            raise ValueError(f"wind shift direction must be finite, got {self.toward_rad!r}")
        if not (math.isfinite(self.ramp_s) and self.ramp_s >= 0):
            raise ValueError(f"wind shift ramp must be >= 0 s, got {self.ramp_s!r}")


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class WindParams:
    speed_m_s: float
    toward_rad: float
    gust_sigma_m_s: float = 0.0
    gust_direction_sigma_rad: float = 0.0
    gust_tau_s: float = 10.0
    shifts: tuple[WindShift, ...] = ()

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_m_s) and self.speed_m_s >= 0):
            raise ValueError(f"wind speed must be a finite number >= 0 m/s, got {self.speed_m_s!r}")
        if not math.isfinite(self.toward_rad):
            raise ValueError(f"wind direction must be finite, got {self.toward_rad!r}")
        if not (math.isfinite(self.gust_sigma_m_s) and self.gust_sigma_m_s >= 0):
            raise ValueError(f"gust intensity must be >= 0 m/s, got {self.gust_sigma_m_s!r}")
        if not (math.isfinite(self.gust_direction_sigma_rad) and 0 <= self.gust_direction_sigma_rad <= math.pi / 2):
            raise ValueError(
                f"gust direction intensity must be in [0, 90] deg, got {self.gust_direction_sigma_rad!r} rad"
            )
        if not (math.isfinite(self.gust_tau_s) and self.gust_tau_s > 0):
            raise ValueError(f"gust time constant must be > 0 s, got {self.gust_tau_s!r}")
        times = [shift.at_s for shift in self.shifts]
        if times != sorted(times):
            raise ValueError("wind shifts must be given in time order")


@dataclasses.dataclass(frozen=True, slots=True)
class GustState:
    speed_m_s: float = 0.0
    direction_rad: float = 0.0


def mean_wind(params: WindParams, t_s: float) -> tuple[float, float]:
    """(speed_m_s, toward_rad) of the mean wind at t_s, shifts applied."""
    speed, toward = params.speed_m_s, params.toward_rad
    for shift in params.shifts:
        if t_s < shift.at_s:
            break
        fraction = 1.0 if shift.ramp_s == 0 else min(1.0, (t_s - shift.at_s) / shift.ramp_s)
        speed = speed + fraction * (shift.speed_m_s - speed)
        toward = toward + fraction * wrap_pi(shift.toward_rad - toward)  # the short way round
    return speed, wrap_pi(toward)


def step_gusts(
    state: GustState, params: WindParams, *, dt_s: float, normal_speed: float, normal_direction: float
) -> GustState:
    decay = math.exp(-dt_s / params.gust_tau_s)
    spread = math.sqrt(max(0.0, 1.0 - decay * decay))
    return GustState(
        speed_m_s=decay * state.speed_m_s + params.gust_sigma_m_s * spread * normal_speed,
        direction_rad=decay * state.direction_rad + params.gust_direction_sigma_rad * spread * normal_direction,
    )


def true_wind_xy(params: WindParams, gusts: GustState, t_s: float) -> tuple[float, float]:
    """The true wind vector (blowing toward) at t_s: mean plus gusts, never negative speed."""
    speed, toward = mean_wind(params, t_s)
    return wind_vector_toward_enu(max(0.0, speed + gusts.speed_m_s), toward + gusts.direction_rad)
