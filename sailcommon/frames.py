"""Frames and direction conventions: the one place where they are converted.

Inside (the model, the controller, the planner):
  - world ENU: x East, y North, z up; angles counter-clockwise from East
    ("yaw_enu"; the model's yaw, 0 = East, pi/2 = North);
  - body FLU: x bow, y port, z up;
  - wind as a vector: where it blows *toward* ("wind_xy_m_s");
  - apparent wind angle "awa_model": where it comes from, 0 = head to wind,
    positive from port (counter-clockwise).

At the MAVLink and user boundary:
  - world NED and body FRD; yaw clockwise from North ("yaw_ned", compass);
  - wind direction "coming from", clockwise from North (WIND message,
    meteorology);
  - apparent wind angle "awa_cw": where it comes from relative to the bow,
    clockwise positive (from starboard), as ArduPilot's wind vane reports it;
  - latitude/longitude around a home point (pymap3d, WGS84).

For ZYX Euler angles, FLU-in-ENU (roll, pitch, yaw) and FRD-in-NED
(roll', pitch', yaw') describe the same attitude with roll' = roll,
pitch' = -pitch, yaw' = pi/2 - yaw (tested against rotation matrices).
"""

from __future__ import annotations

import dataclasses
import math

import pymap3d

from sailcommon.angles import wrap_pi

_TWO_PI = 2.0 * math.pi
_HALF_PI = 0.5 * math.pi

__all__ = [
    "yaw_ned_from_enu",
    "yaw_enu_from_ned",
    "compass_rad",
    "attitude_frd_from_flu",
    "attitude_flu_from_frd",
    "rates_frd_from_flu",
    "rates_flu_from_frd",
    "velocity_ned_from_enu",
    "velocity_enu_from_ned",
    "wind_from_compass",
    "wind_vector_from_compass",
    "wind_vector_toward_enu",
    "wind_toward_enu_rad",
    "awa_cw_from_model",
    "awa_model_from_cw",
    "course_over_ground_ned_rad",
    "LocalFrame",
    "quaternion_from_euler",
]


# -- headings -----------------------------------------------------------------


def yaw_ned_from_enu(yaw_enu_rad: float) -> float:
    """Heading clockwise from North in [-pi, pi] from yaw counter-clockwise from East."""
    return wrap_pi(_HALF_PI - yaw_enu_rad)


def yaw_enu_from_ned(yaw_ned_rad: float) -> float:
    return wrap_pi(_HALF_PI - yaw_ned_rad)


def compass_rad(angle_ned_rad: float) -> float:
    """The same clockwise-from-North direction in [0, 2 pi)."""
    value = math.fmod(angle_ned_rad, _TWO_PI)
    if value < 0.0:
        value += _TWO_PI
    return 0.0 if value >= _TWO_PI else value


# -- attitude, rates, velocities ----------------------------------------------


def attitude_frd_from_flu(roll_rad: float, pitch_rad: float, yaw_enu_rad: float) -> tuple[float, float, float]:
    """(roll, pitch, yaw_ned) of the FRD body in NED from the model's FLU-in-ENU angles."""
    return roll_rad, -pitch_rad, yaw_ned_from_enu(yaw_enu_rad)


def attitude_flu_from_frd(roll_rad: float, pitch_rad: float, yaw_ned_rad: float) -> tuple[float, float, float]:
    return roll_rad, -pitch_rad, yaw_enu_from_ned(yaw_ned_rad)


def rates_frd_from_flu(p_rad_s: float, q_rad_s: float, r_rad_s: float) -> tuple[float, float, float]:
    """Body rates about FRD axes from rates about FLU axes (y and z flip)."""
    return p_rad_s, -q_rad_s, -r_rad_s


def rates_flu_from_frd(p_rad_s: float, q_rad_s: float, r_rad_s: float) -> tuple[float, float, float]:
    return p_rad_s, -q_rad_s, -r_rad_s


def velocity_ned_from_enu(east_m_s: float, north_m_s: float, up_m_s: float) -> tuple[float, float, float]:
    return north_m_s, east_m_s, -up_m_s


def velocity_enu_from_ned(north_m_s: float, east_m_s: float, down_m_s: float) -> tuple[float, float, float]:
    return east_m_s, north_m_s, -down_m_s


def course_over_ground_ned_rad(north_m_s: float, east_m_s: float) -> float:
    """Course over ground, clockwise from North in [0, 2 pi) (0 when not moving)."""
    return compass_rad(math.atan2(east_m_s, north_m_s))


# -- wind -----------------------------------------------------------------------


def wind_from_compass(wind_xy_m_s: tuple[float, float]) -> tuple[float, float]:
    """(speed_m_s, direction it comes from, clockwise from North in [0, 2 pi)) of a wind vector."""
    wind_x, wind_y = wind_xy_m_s
    speed = math.hypot(wind_x, wind_y)
    # The "from" direction points against the vector: bearing of (-east, -north).
    return speed, compass_rad(math.atan2(-wind_x, -wind_y)) if speed > 0 else 0.0


def wind_vector_from_compass(speed_m_s: float, from_ned_rad: float) -> tuple[float, float]:
    """Wind vector (ENU, blowing toward) of a wind coming from a compass direction."""
    return -speed_m_s * math.sin(from_ned_rad), -speed_m_s * math.cos(from_ned_rad)


def wind_vector_toward_enu(speed_m_s: float, toward_enu_rad: float) -> tuple[float, float]:
    """Wind vector of a wind blowing toward an ENU angle (the seed paper's and the CLI's convention)."""
    return speed_m_s * math.cos(toward_enu_rad), speed_m_s * math.sin(toward_enu_rad)


def wind_toward_enu_rad(wind_xy_m_s: tuple[float, float]) -> float:
    return math.atan2(wind_xy_m_s[1], wind_xy_m_s[0])


def awa_cw_from_model(awa_model_rad: float) -> float:
    """Apparent wind angle, clockwise positive (from starboard), from the model's (from port positive)."""
    return wrap_pi(-awa_model_rad)


def awa_model_from_cw(awa_cw_rad: float) -> float:
    return wrap_pi(-awa_cw_rad)


# -- local tangent plane <-> WGS84 ------------------------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class LocalFrame:
    """The local ENU frame with its origin at a home point (WGS84, altitude above the ellipsoid)."""

    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.home_lat_deg) and -90.0 < self.home_lat_deg < 90.0):
            raise ValueError(f"home latitude must be in (-90, 90) degrees, got {self.home_lat_deg!r}")
        if not (math.isfinite(self.home_lon_deg) and -180.0 <= self.home_lon_deg <= 180.0):
            raise ValueError(f"home longitude must be in [-180, 180] degrees, got {self.home_lon_deg!r}")
        if not math.isfinite(self.home_alt_m):
            raise ValueError(f"home altitude must be finite, got {self.home_alt_m!r}")

    def to_geodetic(self, east_m: float, north_m: float, up_m: float = 0.0) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m) of a local point."""
        lat, lon, alt = pymap3d.enu2geodetic(
            east_m, north_m, up_m, self.home_lat_deg, self.home_lon_deg, self.home_alt_m
        )
        return float(lat), float(lon), float(alt)

    def to_local(self, lat_deg: float, lon_deg: float, alt_m: float = 0.0) -> tuple[float, float, float]:
        """(east_m, north_m, up_m) of a geodetic point."""
        east, north, up = pymap3d.geodetic2enu(
            lat_deg, lon_deg, alt_m, self.home_lat_deg, self.home_lon_deg, self.home_alt_m
        )
        return float(east), float(north), float(up)


def quaternion_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of the ZYX Euler rotation (as MAVLink's attitude quaternions)."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )
