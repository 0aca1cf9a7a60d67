"""The sail law: apparent wind -> sheet (sail) reference (the seed's Eq. 1 with the reference's limits)."""

from __future__ import annotations

import math

from autopilot.control.params import ControlParams

__all__ = ["sail_reference_rad"]


def sail_reference_rad(
    *,
    apparent_wind_angle_rad: float,
    apparent_wind_speed_m_s: float,
    sail_stretching: float,
    params: ControlParams,
    relief_rad: float = 0.0,
) -> float:
    """The sail angle to command, >= 0 (the boom goes to leeward by itself).

    apparent_wind_angle_rad: where the apparent wind comes from relative to
    the bow, 0 = head to wind, positive = from port. Returns NaN for
    non-finite inputs so the caller's validity check sees it (a sheet
    command is never invented). relief_rad (the heading controller's helm
    relief, HeadingControllerState.sail_relief_rad) holds an eased sail that
    much further in, never below sail_helm_relief_min_rad.
    """
    awa = apparent_wind_angle_rad
    aws = apparent_wind_speed_m_s
    if not (math.isfinite(awa) and math.isfinite(aws)):
        return math.nan
    limit = params.sail_max_angle_of_attack_rad
    cos_awa = math.cos(awa)
    denominator = cos_awa + 0.4 * cos_awa * cos_awa
    if denominator == 0.0:
        # At AWA = +-90 deg the law diverges; its limit is the clipped value.
        angle_of_attack = math.copysign(limit, awa) if awa != 0.0 else 0.0
    else:
        angle_of_attack = math.sin(awa) / denominator * sail_stretching / 4.0
    if abs(angle_of_attack) > limit:
        angle_of_attack = _sign(awa) * limit
    if aws > params.sail_depower_wind_speed_m_s:
        angle_of_attack *= (params.sail_depower_wind_speed_m_s / aws) ** 2
    sail = abs(min(max(awa - angle_of_attack, -math.pi / 2), math.pi / 2))
    sail = min(sail, params.sail_max_rad)
    if relief_rad > 0.0 and sail > params.sail_helm_relief_min_rad:
        sail = max(sail - relief_rad, params.sail_helm_relief_min_rad)
    return sail


def _sign(value: float) -> float:
    return 1.0 if value > 0 else (-1.0 if value < 0 else 0.0)
