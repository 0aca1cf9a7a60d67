"""The two ways a wind direction is written, converted and labelled in one place.

The project's own form (the seed paper's, `sitl --wind`, scenario `wind`): SPEED@DIR with DIR where the wind
blows TOWARD, degrees counter-clockwise from East. The marine form (sailors, meteorology, MAVLink's WIND, every
output a person reads): compass degrees clockwise from North where the wind comes FROM (`sitl --wind-from`,
scenario `wind_from`). 5@-135 toward is 5 m/s from 045. Every printed direction says which it is.
"""

from __future__ import annotations

import math

__all__ = ["from_compass_deg", "toward_ccw_east_deg", "wind_from_text", "wind_toward_text", "wind_both_text"]


def from_compass_deg(toward_ccw_east_deg: float) -> float:
    """Where a wind blowing toward this angle (CCW from East) comes from, compass degrees in [0, 360)."""
    return (90.0 - toward_ccw_east_deg + 180.0) % 360.0


def toward_ccw_east_deg(from_compass_deg: float) -> float:
    """Where a wind from this compass direction blows toward, degrees CCW from East in (-180, 180]."""
    toward = (90.0 - (from_compass_deg + 180.0)) % 360.0
    return toward - 360.0 if toward > 180.0 else toward


def wind_from_text(speed_m_s: float, from_deg: float) -> str:
    """'5.0 m/s from 045 (compass)': the marine form, as every output gives it."""
    return f"{speed_m_s:.1f} m/s from {round(from_deg) % 360:03d} (compass)"


def wind_toward_text(speed_m_s: float, toward_deg: float) -> str:
    """'5 m/s toward -135 deg (CCW from East)': the project's input form, labelled."""
    return f"{speed_m_s:g} m/s toward {toward_deg:g} deg (CCW from East)"


def wind_both_text(speed_m_s: float, toward_deg: float) -> str:
    """The marine form first, then the toward form the input used: '5.0 m/s from 045 (compass) = 5 m/s toward
    -135 deg (CCW from East)'."""
    return f"{wind_from_text(speed_m_s, from_compass_deg(toward_deg))} = {wind_toward_text(speed_m_s, toward_deg)}"


assert math.isclose(toward_ccw_east_deg(45.0), -135.0) and math.isclose(from_compass_deg(-135.0), 45.0)
