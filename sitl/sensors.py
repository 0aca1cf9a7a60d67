"""What the boat's sensors report: GPS, AHRS and the masthead wind sensor, with noise.

Pure functions of the true state and of standard-normal draws supplied by
the caller. Defaults are those of a small-boat kit: a u-blox class GPS
(position error ~1 m that wanders over a minute, velocity 5 cm/s), a MEMS
AHRS (0.5 deg roll/pitch, 1 deg heading, 0.005 rad/s rates) and an
ultrasonic masthead wind sensor (3 deg, 0.2 m/s).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sailcommon import state as S
from sailcommon.angles import wrap_pi
from sailcommon.frames import (
    LocalFrame,
    attitude_frd_from_flu,
    awa_cw_from_model,
    rates_frd_from_flu,
    velocity_ned_from_enu,
)
from sailcommon.simlink import ApparentWind, Attitude, GpsFix
from sitl.dynamics import FLOAT_OPS, apparent_wind

__all__ = [
    "SensorParams",
    "GpsError",
    "NORMALS_PER_FRAME",
    "step_gps_error",
    "measure_gps",
    "measure_attitude",
    "measure_wind",
    "wind_sensor_reading",
    "world_velocity_enu",
]

# Standard-normal draws a frame consumes, always the same number whichever
# sensors are due, so a seed fixes the whole run: 2 gusts, 2 GPS error walk,
# 3 GPS velocity, 6 AHRS, 2 wind sensor.
NORMALS_PER_FRAME = 15


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class SensorParams:
    frame_rate_hz: float = 10.0
    gps_rate_hz: float = 5.0
    wind_rate_hz: float = 5.0
    gps_position_sigma_m: float = 1.0
    gps_position_tau_s: float = 60.0
    gps_velocity_sigma_m_s: float = 0.05
    attitude_sigma_rad: float = math.radians(0.5)
    heading_sigma_rad: float = math.radians(1.0)
    rate_sigma_rad_s: float = 0.005
    awa_sigma_rad: float = math.radians(3.0)
    aws_sigma_m_s: float = 0.2
    satellites: int = 12
    hdop: float = 0.9
    vdop: float = 1.4

    def __post_init__(self) -> None:
        period_us = 1e6 / self.frame_rate_hz if self.frame_rate_hz > 0 else math.nan
        if not (math.isfinite(period_us) and 1.0 <= self.frame_rate_hz <= 1000.0 and period_us % 1000 == 0):
            raise ValueError(
                f"frame rate must be 1-1000 Hz with a whole-millisecond period, got {self.frame_rate_hz!r} Hz"
            )
        for name in ("gps_rate_hz", "wind_rate_hz"):
            rate = getattr(self, name)
            if not (math.isfinite(rate) and 0 < rate <= self.frame_rate_hz):
                raise ValueError(f"{name} must be > 0 and <= the frame rate {self.frame_rate_hz:g} Hz, got {rate!r}")
        for name in (
            "gps_position_sigma_m",
            "gps_velocity_sigma_m_s",
            "attitude_sigma_rad",
            "heading_sigma_rad",
            "rate_sigma_rad_s",
            "awa_sigma_rad",
            "aws_sigma_m_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
        if not self.gps_position_tau_s > 0:
            raise ValueError(f"gps_position_tau_s must be > 0, got {self.gps_position_tau_s!r}")

    @property
    def frame_period_us(self) -> int:
        return int(round(1e6 / self.frame_rate_hz))

    def every_frames(self, rate_hz: float) -> int:
        """A sensor at rate_hz reports every this many frames (its rate rounded to the frame grid)."""
        return max(1, int(round(self.frame_rate_hz / rate_hz)))

    def scaled(self, factor: float) -> SensorParams:
        """All noise intensities times factor (0: perfect sensors)."""
        if not (math.isfinite(factor) and factor >= 0):
            raise ValueError(f"noise scale must be a finite number >= 0, got {factor!r}")
        return dataclasses.replace(
            self,
            gps_position_sigma_m=self.gps_position_sigma_m * factor,
            gps_velocity_sigma_m_s=self.gps_velocity_sigma_m_s * factor,
            attitude_sigma_rad=self.attitude_sigma_rad * factor,
            heading_sigma_rad=self.heading_sigma_rad * factor,
            rate_sigma_rad_s=self.rate_sigma_rad_s * factor,
            awa_sigma_rad=self.awa_sigma_rad * factor,
            aws_sigma_m_s=self.aws_sigma_m_s * factor,
        )


@dataclasses.dataclass(frozen=True, slots=True)
class GpsError:
    """The slowly wandering part of the GPS position error (first-order Gauss-Markov), metres."""

    east_m: float = 0.0
    north_m: float = 0.0


def step_gps_error(error: GpsError, params: SensorParams, *, dt_s: float, normals: np.ndarray) -> GpsError:
    decay = math.exp(-dt_s / params.gps_position_tau_s)
    spread = params.gps_position_sigma_m * math.sqrt(max(0.0, 1.0 - decay * decay))
    return GpsError(
        east_m=decay * error.east_m + spread * normals[0], north_m=decay * error.north_m + spread * normals[1]
    )


def world_velocity_enu(state: np.ndarray) -> tuple[float, float, float]:
    """(east, north, up) velocity of the boat from its body velocities (the model's kinematics)."""
    yaw, u, v, w = state[S.YAW], state[S.SURGE], state[S.SWAY], state[S.HEAVE]
    return u * math.cos(yaw) - v * math.sin(yaw), v * math.cos(yaw) + u * math.sin(yaw), w


def measure_gps(
    state: np.ndarray, *, time_usec: int, error: GpsError, frame: LocalFrame, params: SensorParams, normals: np.ndarray
) -> GpsFix:
    east, north, up = world_velocity_enu(state)
    lat, lon, alt = frame.to_geodetic(state[S.POS_X] + error.east_m, state[S.POS_Y] + error.north_m, state[S.POS_Z])
    vn, ve, vd = velocity_ned_from_enu(east, north, up)
    sigma = params.gps_velocity_sigma_m_s
    return GpsFix(
        time_usec=time_usec,
        lat_deg=lat,
        lon_deg=lon,
        alt_m=alt,
        north_m_s=vn + sigma * normals[0],
        east_m_s=ve + sigma * normals[1],
        down_m_s=vd + sigma * normals[2],
        fix_type=3,
        satellites=params.satellites,
        hdop=params.hdop,
        vdop=params.vdop,
    )


def measure_attitude(state: np.ndarray, *, time_usec: int, params: SensorParams, normals: np.ndarray) -> Attitude:
    roll, pitch, yaw_ned = attitude_frd_from_flu(state[S.ROLL], state[S.PITCH], state[S.YAW])
    p, q, r = rates_frd_from_flu(state[S.ROLL_RATE], state[S.PITCH_RATE], state[S.YAW_RATE])
    a, h, w = params.attitude_sigma_rad, params.heading_sigma_rad, params.rate_sigma_rad_s
    return Attitude(
        time_usec=time_usec,
        roll_rad=roll + a * normals[0],
        pitch_rad=pitch + a * normals[1],
        yaw_ned_rad=wrap_pi(yaw_ned + h * normals[2]),
        roll_rate_rad_s=p + w * normals[3],
        pitch_rate_rad_s=q + w * normals[4],
        yaw_rate_rad_s=r + w * normals[5],
    )


def measure_wind(
    state: np.ndarray, *, time_usec: int, wind_xy_m_s: tuple[float, float], params: SensorParams, normals: np.ndarray
) -> ApparentWind:
    awa_cw, aws = wind_sensor_reading(state, wind_xy_m_s, params, normals[0], normals[1])
    return ApparentWind(time_usec=time_usec, awa_cw_rad=awa_cw, aws_m_s=aws)


def wind_sensor_reading(
    state: np.ndarray, wind_xy_m_s: tuple[float, float], params: SensorParams, normal_angle: float, normal_speed: float
) -> tuple[float, float]:
    """What the masthead sensor reads: (apparent wind angle clockwise from the bow, where it comes from, rad;
    apparent wind speed, m/s), with noise."""
    _, _, awa_model, aws = apparent_wind(
        FLOAT_OPS,
        yaw=state[S.YAW],
        vel_x=state[S.SURGE],
        vel_y=state[S.SWAY],
        wind_x=wind_xy_m_s[0],
        wind_y=wind_xy_m_s[1],
    )
    awa_cw = wrap_pi(awa_cw_from_model(awa_model) + params.awa_sigma_rad * normal_angle)
    return awa_cw, max(0.0, aws + params.aws_sigma_m_s * normal_speed)
