"""The boat's battery: what the electronics and the two actuators draw, and what the battery monitor reports.

A small autonomous sailboat's power is its hotel load (the autopilot computer, GPS, radio, sensors), the
rudder servo and the sheet winch. The servo and the winch draw in proportion to how fast they move (the
model's first-order actuators, docs/boat-model.md: rudder delta, sheet gamma), so a helm that saws at the
rudder, or trims the sheet every few seconds, costs energy, as on the water. The battery is a LiFePO4 pack
whose open-circuit voltage falls linearly with the charge used (a simplification of its flat curve), less
the drop across its internal resistance. Pure functions of their inputs (the world carries the charge used).
"""

from __future__ import annotations

import dataclasses

from sailcommon.params import param, validate
from sailcommon.simlink import BatteryReading

__all__ = ["PowerParams", "load_w", "drain_ah", "battery_reading"]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PowerParams:
    capacity_ah: float = param(20.0, unit="Ah", doc="the battery's capacity (a 12.8 V LiFePO4 pack)", gt=0)
    full_v: float = param(13.6, unit="V", doc="open-circuit voltage when full", gt=0)
    empty_v: float = param(12.0, unit="V", doc="open-circuit voltage when empty", gt=0)
    internal_resistance_ohm: float = param(0.03, unit="ohm", doc="the pack's internal resistance", ge=0)
    hotel_w: float = param(3.0, unit="W", doc="the electronics' steady load (computer, GPS, radio, sensors)", ge=0)
    rudder_w_per_rad_s: float = param(
        100.0, unit="W/(rad/s)", doc="the rudder servo's draw per rad/s of rudder motion (10 W at its 6 deg/s)", ge=0
    )
    sheet_w_per_rad_s: float = param(
        100.0, unit="W/(rad/s)", doc="the sheet winch's draw per rad/s of sheet motion (31 W at its 18 deg/s)", ge=0
    )
    report_rate_hz: float = param(1.0, unit="Hz", doc="how often the battery monitor reports", gt=0)

    def __post_init__(self) -> None:
        validate(self)
        if self.empty_v >= self.full_v:
            raise ValueError(f"empty_v {self.empty_v:g} V must be below full_v {self.full_v:g} V")


def _open_circuit_v(used_ah: float, params: PowerParams) -> float:
    remaining = min(max(1.0 - used_ah / params.capacity_ah, 0.0), 1.0)
    return params.empty_v + remaining * (params.full_v - params.empty_v)


def _current_a(used_ah: float, power_w: float, params: PowerParams) -> float:
    return power_w / _open_circuit_v(used_ah, params)


def load_w(*, rudder_step_rad: float, sheet_step_rad: float, dt_s: float, params: PowerParams) -> float:
    """The mean power drawn over a step in which the rudder and the sheet moved by these angles."""
    if dt_s <= 0:
        return params.hotel_w
    return (
        params.hotel_w
        + params.rudder_w_per_rad_s * abs(rudder_step_rad) / dt_s
        + params.sheet_w_per_rad_s * abs(sheet_step_rad) / dt_s
    )


def drain_ah(used_ah: float, power_w: float, *, dt_s: float, params: PowerParams) -> float:
    """The charge used after drawing power_w for dt_s (never beyond the capacity: the pack is then flat)."""
    return min(used_ah + _current_a(used_ah, power_w, params) * dt_s / 3600.0, params.capacity_ah)


def battery_reading(used_ah: float, power_w: float, *, params: PowerParams) -> BatteryReading:
    """What the battery monitor reports: terminal voltage, current, charge used and left."""
    current = _current_a(used_ah, power_w, params)
    return BatteryReading(
        voltage_v=_open_circuit_v(used_ah, params) - current * params.internal_resistance_ohm,
        current_a=current,
        consumed_ah=used_ah,
        remaining=min(max(1.0 - used_ah / params.capacity_ah, 0.0), 1.0),
    )
