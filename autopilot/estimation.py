"""State estimation from the boat's sensors: position, velocity, attitude, true wind.

Pure: `update_*` take the previous estimate and one reading and return the
new estimate. Inputs arrive in MAVLink frames (sailcommon.simlink readings);
everything is converted once, here, to the frames used inside (ENU world,
yaw counter-clockwise from East, apparent wind angle positive from port).

The true wind is the apparent wind (from the masthead sensor, turned into
the world frame with the heading) plus the boat's velocity over ground. It
is filtered as a vector — on the circle, not as an angle, so 359 deg and
1 deg average to 0 deg, not 180 — with an exponential filter of time
constant `wind_filter_tau_s` in sensor time.
"""

from __future__ import annotations

import dataclasses
import math

from sailcommon.frames import (
    LocalFrame,
    attitude_flu_from_frd,
    awa_model_from_cw,
    rates_flu_from_frd,
    velocity_enu_from_ned,
)
from sailcommon.records import replacer
from sailcommon.simlink import ApparentWind, Attitude, BatteryReading, GpsFix

__all__ = ["Estimate", "update_attitude", "update_gps", "update_wind"]


@dataclasses.dataclass(frozen=True, slots=True)
class Estimate:
    origin: LocalFrame | None = None
    """the local frame's origin: the first GPS fix (the EKF origin of a real autopilot)"""
    gps_time_s: float | None = None
    position_xy_m: tuple[float, float] = (0.0, 0.0)
    velocity_xy_m_s: tuple[float, float] = (0.0, 0.0)
    attitude_time_s: float | None = None
    roll_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0
    """heading, ENU: counter-clockwise from East"""
    yaw_rate_rad_s: float = 0.0
    """rate about the body z (up) axis, counter-clockwise positive"""
    wind_time_s: float | None = None
    apparent_wind_angle_rad: float = 0.0
    """where the apparent wind comes from, 0 head to wind, positive from port"""
    apparent_wind_speed_m_s: float = 0.0
    true_wind_xy_m_s: tuple[float, float] | None = None
    """filtered true wind vector (blowing toward), None before the first wind reading"""
    mean_velocity_xy_m_s: tuple[float, float] = (0.0, 0.0)
    """velocity over ground low-passed over MEAN_MOTION_TAU_S: the track through a seaway's orbital motion"""
    mean_heading_xy: tuple[float, float] = (0.0, 0.0)
    """the heading's unit vector low-passed the same way (its angle: the heading through the yawing in waves)"""
    last_fix: GpsFix | None = None
    battery: BatteryReading | None = None
    """the battery monitor's last report (None: no monitor heard)"""

    @property
    def speed_m_s(self) -> float:
        return math.hypot(*self.velocity_xy_m_s)

    @property
    def body_velocity_m_s(self) -> tuple[float, float]:
        """(surge, sway) from the velocity over ground and the heading (no current)."""
        vx, vy = self.velocity_xy_m_s
        cos_yaw, sin_yaw = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        return vx * cos_yaw + vy * sin_yaw, -vx * sin_yaw + vy * cos_yaw

    @property
    def drift_rad(self) -> float:
        """Leeway: the angle of the velocity through the water off the bow (0 when still)."""
        surge, sway = self.body_velocity_m_s
        return math.atan2(sway, surge) if (surge or sway) and self.speed_m_s > 0.05 else 0.0

    @property
    def mean_leeway_rad(self) -> float:
        """From the mean heading to the mean track (0 when the boat makes no way or has no heading yet)."""
        vx, vy = self.mean_velocity_xy_m_s
        if math.hypot(vx, vy) < 0.05 or self.mean_heading_xy == (0.0, 0.0):
            return 0.0
        return math.remainder(
            math.atan2(vy, vx) - math.atan2(self.mean_heading_xy[1], self.mean_heading_xy[0]), 2 * math.pi
        )

    @property
    def true_wind_speed_m_s(self) -> float:
        return math.hypot(*self.true_wind_xy_m_s) if self.true_wind_xy_m_s else 0.0

    @property
    def true_wind_toward_rad(self) -> float:
        return math.atan2(self.true_wind_xy_m_s[1], self.true_wind_xy_m_s[0]) if self.true_wind_xy_m_s else 0.0


_replace = replacer(Estimate)  # (sailcommon.records: each frame copies the estimate up to three times)


def update_gps(estimate: Estimate, fix: GpsFix) -> Estimate:
    """A fix without 3D (fix_type < 3) is not used for position."""
    if fix.fix_type < 3 or not all(math.isfinite(v) for v in (fix.lat_deg, fix.lon_deg, fix.north_m_s, fix.east_m_s)):
        return estimate
    origin = estimate.origin or LocalFrame(fix.lat_deg, fix.lon_deg, fix.alt_m)
    east, north, _ = origin.to_local(fix.lat_deg, fix.lon_deg, fix.alt_m)
    ve, vn, _ = velocity_enu_from_ned(fix.north_m_s, fix.east_m_s, fix.down_m_s)
    t_s = fix.time_usec * 1e-6
    return _replace(
        estimate,
        origin=origin,
        gps_time_s=t_s,
        position_xy_m=(east, north),
        velocity_xy_m_s=(ve, vn),
        mean_velocity_xy_m_s=_low_pass(estimate.mean_velocity_xy_m_s, (ve, vn), estimate.gps_time_s, t_s),
        last_fix=fix,
    )


MEAN_MOTION_TAU_S = 4.0
"""about a wave period (3.6 s for 20 m waves): the mean motion the safety layer predicts from"""


def _low_pass(
    old: tuple[float, float], new: tuple[float, float], old_time_s: float | None, time_s: float
) -> tuple[float, float]:
    if old_time_s is None:
        return new
    alpha = 1.0 - math.exp(-min(max(0.0, time_s - old_time_s), 60.0) / MEAN_MOTION_TAU_S)
    return (old[0] + alpha * (new[0] - old[0]), old[1] + alpha * (new[1] - old[1]))


def update_attitude(estimate: Estimate, attitude: Attitude) -> Estimate:
    values = (attitude.roll_rad, attitude.pitch_rad, attitude.yaw_ned_rad, attitude.yaw_rate_rad_s)
    if not all(math.isfinite(v) for v in values):
        return estimate
    roll, pitch, yaw = attitude_flu_from_frd(attitude.roll_rad, attitude.pitch_rad, attitude.yaw_ned_rad)
    _, _, yaw_rate = rates_flu_from_frd(attitude.roll_rate_rad_s, attitude.pitch_rate_rad_s, attitude.yaw_rate_rad_s)
    t_s = attitude.time_usec * 1e-6
    heading_xy = (math.cos(yaw), math.sin(yaw))
    return _replace(
        estimate,
        attitude_time_s=t_s,
        mean_heading_xy=_low_pass(estimate.mean_heading_xy, heading_xy, estimate.attitude_time_s, t_s),
        roll_rad=roll,
        pitch_rad=pitch,
        yaw_rad=yaw,
        yaw_rate_rad_s=yaw_rate,
    )


def update_wind(estimate: Estimate, reading: ApparentWind, *, tau_s: float) -> Estimate:
    if not (math.isfinite(reading.awa_cw_rad) and math.isfinite(reading.aws_m_s) and reading.aws_m_s >= 0):
        return estimate
    awa = awa_model_from_cw(reading.awa_cw_rad)
    # The apparent wind comes from `awa` off the bow: the air moves toward awa + pi (body), then world.
    toward = estimate.yaw_rad + awa + math.pi
    apparent = (reading.aws_m_s * math.cos(toward), reading.aws_m_s * math.sin(toward))
    vx, vy = estimate.velocity_xy_m_s
    measured = (apparent[0] + vx, apparent[1] + vy)
    t_s = reading.time_usec * 1e-6
    if estimate.true_wind_xy_m_s is None or estimate.wind_time_s is None:
        filtered = measured
    else:
        alpha = 1.0 - math.exp(-max(0.0, t_s - estimate.wind_time_s) / tau_s)
        old = estimate.true_wind_xy_m_s
        filtered = (old[0] + alpha * (measured[0] - old[0]), old[1] + alpha * (measured[1] - old[1]))
    return _replace(
        estimate,
        wind_time_s=t_s,
        apparent_wind_angle_rad=awa,
        apparent_wind_speed_m_s=reading.aws_m_s,
        true_wind_xy_m_s=filtered,
    )
