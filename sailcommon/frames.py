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
  - latitude/longitude around a home point (WGS84: pymap3d's arithmetic, with the home's terms cached).

For ZYX Euler angles, FLU-in-ENU (roll, pitch, yaw) and FRD-in-NED
(roll', pitch', yaw') describe the same attitude with roll' = roll,
pitch' = -pitch, yaw' = pi/2 - yaw (tested against rotation matrices).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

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


_WGS84_A_M = 6378137.0
_WGS84_B_M = 6356752.31424518
_WGS84_E_M = np.sqrt(_WGS84_A_M**2 - _WGS84_B_M**2)  # np.float64, as pymap3d's
_B_OVER_A_SQ = (_WGS84_B_M / _WGS84_A_M) ** 2
_POLE_RAD = math.pi / 2 - float(np.finfo(np.float64).eps)


@dataclasses.dataclass(frozen=True, slots=True)
class LocalFrame:
    """The local ENU frame with its origin at a home point (WGS84, altitude above the ellipsoid).

    The conversions are pymap3d's (enu2geodetic, geodetic2enu: ECEF, and You (2000) back to geodetic),
    operation for operation with the same numpy functions, so they agree with it to the last bit
    (tests/test_frames.py checks 20,000 random points each way); what is new is that the home's ECEF
    position and rotation are computed once, not at every fix (a GPS fix cost about 0.3 ms)."""

    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float = 0.0
    _home: tuple[float, ...] = dataclasses.field(init=False, repr=False, compare=False)
    """(x0, y0, z0, cos lat0, sin lat0, cos lon0, sin lon0)"""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.home_lat_deg) and -90.0 < self.home_lat_deg < 90.0):
            raise ValueError(f"home latitude must be in (-90, 90) degrees, got {self.home_lat_deg!r}")
        if not (math.isfinite(self.home_lon_deg) and -180.0 <= self.home_lon_deg <= 180.0):
            raise ValueError(f"home longitude must be in [-180, 180] degrees, got {self.home_lon_deg!r}")
        if not math.isfinite(self.home_alt_m):
            raise ValueError(f"home altitude must be finite, got {self.home_alt_m!r}")
        lat0, lon0 = np.radians(self.home_lat_deg), np.radians(self.home_lon_deg)
        x0, y0, z0 = _geodetic_to_ecef(lat0, lon0, self.home_alt_m)
        home = (x0, y0, z0, np.cos(lat0), np.sin(lat0), np.cos(lon0), np.sin(lon0))
        object.__setattr__(self, "_home", home)

    def to_geodetic(self, east_m: float, north_m: float, up_m: float = 0.0) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m) of a local point."""
        x0, y0, z0, cos_lat0, sin_lat0, cos_lon0, sin_lon0 = self._home
        t = cos_lat0 * up_m - sin_lat0 * north_m
        w = sin_lat0 * up_m + cos_lat0 * north_m
        u = cos_lon0 * t - sin_lon0 * east_m
        v = sin_lon0 * t + cos_lon0 * east_m
        lat, lon, alt = _ecef_to_geodetic_deg(x0 + u, y0 + v, z0 + w)
        return float(lat), float(lon), float(alt)

    def to_local(self, lat_deg: float, lon_deg: float, alt_m: float = 0.0) -> tuple[float, float, float]:
        """(east_m, north_m, up_m) of a geodetic point."""
        x0, y0, z0, cos_lat0, sin_lat0, cos_lon0, sin_lon0 = self._home
        x1, y1, z1 = _geodetic_to_ecef(np.radians(lat_deg), np.radians(lon_deg), alt_m)
        u, v, w = x1 - x0, y1 - y0, z1 - z0
        t = cos_lon0 * u + sin_lon0 * v
        east = -sin_lon0 * u + cos_lon0 * v
        up = cos_lat0 * t + sin_lat0 * w
        north = -sin_lat0 * t + cos_lat0 * w
        return float(east), float(north), float(up)


def _geodetic_to_ecef(lat_rad, lon_rad, alt_m):
    """pymap3d.geodetic2ecef (WGS84, radians), the same operations."""
    cos_lat, sin_lat = np.cos(lat_rad), np.sin(lat_rad)
    n = _WGS84_A_M**2 / np.hypot(_WGS84_A_M * cos_lat, _WGS84_B_M * sin_lat)
    return (
        (n + alt_m) * cos_lat * np.cos(lon_rad),
        (n + alt_m) * cos_lat * np.sin(lon_rad),
        (n * _B_OVER_A_SQ + alt_m) * sin_lat,
    )


def _ecef_to_geodetic_deg(x, y, z):
    """pymap3d.ecef2geodetic (WGS84, degrees out: You 2000 with its one correction), the same numpy
    operations on the same shapes (0-d arrays, and the 1-element arrays its masks make: numpy's power and
    trigonometric loops differ from the scalar ones in the last bit now and then); what goes is the
    ellipsoid's lookup, isclose and the masks' bookkeeping. At the poles and the earth's centre (which no
    boat's GPS reports) its special cases likewise."""
    a, b, e = _WGS84_A_M, _WGS84_B_M, _WGS84_E_M
    x, y, z = np.asarray(x), np.asarray(y), np.asarray(z)
    r = np.sqrt(x**2 + y**2 + z**2)
    u = np.sqrt(0.5 * (r**2 - e**2) + 0.5 * np.hypot(r**2 - e**2, 2 * e * z))
    hxy = np.hypot(x, y)
    hue = np.hypot(u, e)
    if abs(float(u)) <= 1e-8 or abs(float(hxy)) <= 1e-8:  # numpy.isclose(v, 0): |v| <= its atol
        beta = np.asarray(0.0 if abs(float(z)) <= 1e-8 else (math.pi / 2 if z > 0 else -math.pi / 2))
    else:
        u1, hue1, z1, hxy1 = u.reshape(1), hue.reshape(1), z.reshape(1), hxy.reshape(1)
        beta1 = np.arctan(hue1 / u1 * z1 / hxy1)
        beta1 += ((b * u1 - a * hue1 + e**2) * np.sin(beta1)) / (a * hue1 * 1 / np.cos(beta1) - e**2 * np.cos(beta1))
        beta = beta1.reshape(())
    lat = np.arctan(a / b * np.tan(beta))
    polar = beta >= _POLE_RAD or beta <= -_POLE_RAD
    if polar:
        lat = np.asarray(math.copysign(math.pi / 2, float(beta)))
    lon = np.arctan2(y, x)
    cos_beta = np.asarray(0.0) if polar else np.cos(beta)
    alt = np.hypot(z - b * np.sin(beta), hxy - a * cos_beta)
    if x**2 / a**2 + y**2 / a**2 + z**2 / b**2 < 1:
        alt = -alt
    return np.degrees(lat), np.degrees(lon), alt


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
