"""The sail law: apparent wind -> sheet (sail) reference (the seed's Eq. 1 with the reference's limits)."""

from __future__ import annotations

import dataclasses
import math

from autopilot.control.params import ControlParams

__all__ = ["SheetCommand", "depowered_sail_rad", "sail_power_fraction", "sail_reference_rad", "update_sheet"]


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


def depowered_sail_rad(trim_rad: float, *, apparent_wind_angle_rad: float, power: float, sail_max_rad: float) -> float:
    """The sheet eased from the sail law's trim toward no drive at all, as a speed cap asks (power 1: the
    trim itself, bit for bit; 0: the sail as near the wind's line as the sheet allows).

    A sailboat cannot choose its speed, but it can shed power, as ArduPilot's sailboat code depowers the
    mainsail to follow its speed target. The sail carries no load when it lies along the apparent wind
    (angle of attack 0 or pi). Up to a broad reach that is a sail eased out to |AWA| (or to sail_max_rad,
    the furthest the sheet goes); near a run the sail is stalled however far it is eased, and the least
    drive is the sail sheeted in to the centreline, edge-on to a wind from astern. The nearer of the two
    lines is the one eased toward; in between, the sail angle moves linearly with the power fraction."""
    if power >= 1.0 or not math.isfinite(trim_rad):
        return trim_rad
    awa = abs(apparent_wind_angle_rad)
    if not math.isfinite(awa):
        return trim_rad
    eased = min(awa, sail_max_rad)
    # |sin(angle of attack)|: the sail's drive falls with it either way round
    luff = eased if abs(math.sin(awa - eased)) <= abs(math.sin(awa)) else 0.0
    return luff + max(power, 0.0) * (trim_rad - luff)


def sail_power_fraction(power: float, *, speed_m_s: float, cap_m_s: float | None, dt_s: float, gain: float) -> float:
    """The sail's power fraction under a speed cap, in [0, 1]: an integral of the speed error (over the cap:
    ease; under: sheet in), clamped so it never winds up. 1 without a cap; a speed that is not finite (no
    estimate yet) holds it."""
    if cap_m_s is None:
        return 1.0
    if not (math.isfinite(speed_m_s) and math.isfinite(dt_s)):
        return power
    return min(max(power + gain * (cap_m_s - speed_m_s) * dt_s, 0.0), 1.0)


def _sign(value: float) -> float:
    return 1.0 if value > 0 else (-1.0 if value < 0 else 0.0)


@dataclasses.dataclass(frozen=True, slots=True)
class SheetCommand:
    sail_ref_rad: float
    next_update_s: float
    """when the sail law trims next (every CTL_SAIL_PERIOD_S: the winch is slow)"""


def update_sheet(
    sail_ref_rad: float,
    next_update_s: float,
    *,
    t_s: float,
    apparent_wind_angle_rad: float,
    apparent_wind_speed_m_s: float,
    sail_stretching: float,
    params: ControlParams,
    relief_rad: float = 0.0,
    power: float = 1.0,
) -> SheetCommand:
    """The sheet for this frame: the sail law every sail_period_s (the winch is slow), in between the last
    trim; a non-finite trim keeps the previous one. The vehicle and the closed loop both trim through this.
    power: the fraction of the trim's drive a speed cap leaves (depowered_sail_rad; 1: the trim).

    A tack's sheet set at once for the course to come was tried (benchmarks/helm.py: a calm tack from 45 deg
    TWA settles in 16 s instead of 24) and left out: the boat comes out of the tack with the sheet eased and
    loses way, and the time lost against sailing on, judged by the progress made to windward
    (runner.optimal_route.manoeuvre_loss), doubled from 4.2 to 9.3 s; the paper's beat took 175 s instead
    of 160. Easing for the course to come before a bear-away was tried too: the sail luffs and the rudder
    loses the speed it needs (45 -> 150 deg TWA: 13 s -> 20 s).
    """
    if t_s < next_update_s - 1e-9:
        return SheetCommand(sail_ref_rad, next_update_s)
    trim = sail_reference_rad(
        apparent_wind_angle_rad=apparent_wind_angle_rad,
        apparent_wind_speed_m_s=apparent_wind_speed_m_s,
        sail_stretching=sail_stretching,
        params=params,
        relief_rad=relief_rad,
    )
    trim = depowered_sail_rad(
        trim, apparent_wind_angle_rad=apparent_wind_angle_rad, power=power, sail_max_rad=params.sail_max_rad
    )
    return SheetCommand(trim if math.isfinite(trim) else sail_ref_rad, t_s + params.sail_period_s)
