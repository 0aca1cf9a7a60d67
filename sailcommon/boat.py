"""The boat's physical parameters: one frozen dataclass, loaded from TOML.

The simulator's model uses all of them; the autopilot uses a few (the yaw
controller's plant gain needs the rudder lever and area and the yaw inertia),
which is why they live here and not in `sitl`.

The reference boat (Buehler, Heinz and Kohaut 2018, about 4 m long) ships as
`sailcommon/data/reference_boat.toml`; `load_boat_params(path)` reads a
user's own file of the same layout.
"""

from __future__ import annotations

import dataclasses
import math
from importlib import resources
from pathlib import Path

from sailcommon.params import ParamsError, load_toml, loads_toml, param, validate

__all__ = ["BoatParams", "ParamsError", "load_boat_params", "reference_boat_params"]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class BoatParams:
    # Hull
    length_m: float = param(unit="m", doc="overall hull length", gt=0)
    mass_kg: float = param(unit="kg", doc="displacement mass m", gt=0)
    hull_speed_m_s: float = param(unit="m/s", doc="hull speed, scale of the wave resistance", gt=0)
    lateral_area_m2: float = param(unit="m^2", doc="lateral (keel and hull) area A_lat", gt=0)
    waterline_area_m2: float = param(unit="m^2", doc="waterline area A_wl", gt=0)
    buoyancy_height_m: float = param(unit="m", doc="height of the centre of buoyancy h_b", ge=0)
    geometric_moi_x_m4: float = param(unit="m^4", doc="waterplane second moment about x, J_x", ge=0)
    geometric_moi_y_m4: float = param(unit="m^4", doc="waterplane second moment about y, J_y", ge=0)
    moi_x_kg_m2: float = param(unit="kg m^2", doc="roll moment of inertia I_x", gt=0)
    moi_y_kg_m2: float = param(unit="kg m^2", doc="pitch moment of inertia I_y", gt=0)
    moi_z_kg_m2: float = param(unit="kg m^2", doc="yaw moment of inertia I_z", gt=0)
    # Levers
    rudder_lever_m: float = param(unit="m", doc="distance centre of gravity - rudder d_r", ge=0)
    sail_lever_m: float = param(unit="m", doc="distance centre of gravity - sail pressure point d_s")
    keel_lever_m: float = param(unit="m", doc="distance centre of gravity - keel pressure point d_k")
    keel_separated_lever_offset_m: float = param(
        unit="m", doc="shift of the keel lever when its flow separates (d_km = d_k - offset)"
    )
    mast_sail_lever_m: float = param(unit="m", doc="distance mast - sail pressure point d_m", ge=0)
    # Sail
    sail_chord_m: float = param(unit="m", doc="sail length (chord) l_s", gt=0)
    sail_height_m: float = param(unit="m", doc="sail height", gt=0)
    sail_area_m2: float = param(unit="m^2", doc="sail area A_s", gt=0)
    sail_stretching: float = param(unit="1", doc="sail stretching (aspect) s_s", gt=0)
    sail_pressure_height_m: float = param(unit="m", doc="height of the sail pressure point h_s", ge=0)
    # Keel
    keel_length_m: float = param(unit="m", doc="keel length l_k", gt=0)
    keel_height_m: float = param(unit="m", doc="keel height", gt=0)
    keel_stretching: float = param(unit="1", doc="keel stretching s_k", gt=0)
    # Rudder
    rudder_area_m2: float = param(unit="m^2", doc="rudder blade area A_r", gt=0)
    rudder_stretching: float = param(unit="1", doc="rudder stretching s_r", gt=0)
    # Damping
    damping_x_s: float = param(unit="s", doc="along-track damping time c_x (D_x = -m / c_x)", gt=0)
    damping_y_s: float = param(unit="s", doc="transverse damping time c_y (D_y = -m / c_y)", gt=0)
    heave_damping_ratio: float = param(unit="1", doc="heave damping ratio zeta_z", ge=0)
    yaw_time_constant_s: float = param(unit="s", doc="yaw damping time constant T_yaw", gt=0)
    pitch_damping_ratio: float = param(unit="1", doc="pitch damping ratio zeta_q", ge=0)
    roll_damping_ratio: float = param(unit="1", doc="roll damping ratio zeta_p", ge=0)
    # Actuators (first order with a rate limit)
    rudder_gain_1_s: float = param(unit="1/s", doc="rudder servo gain (delta' = -k (delta - delta_ref))", gt=0)
    rudder_rate_max_rad_s: float = param(unit="rad/s", doc="rudder slew-rate limit", gt=0)
    sail_gain_1_s: float = param(unit="1/s", doc="sheet winch gain (gamma' = -k (gamma - gamma_ref))", gt=0)
    sail_rate_max_rad_s: float = param(unit="rad/s", doc="sheet slew-rate limit", gt=0)
    rudder_max_angle_rad: float = param(
        unit="rad",
        doc="mechanical rudder stop: commands beyond +-this are clipped (HIL_ACTUATOR_CONTROLS +-1)",
        gt=0,
        le=math.pi / 2,
    )
    sail_max_angle_rad: float = param(
        unit="rad",
        doc="largest sheet (sail) angle the sheet allows (HIL_ACTUATOR_CONTROLS 1)",
        gt=0,
        le=math.pi / 2,
    )
    gybe_hysteresis_rad: float = param(
        unit="rad",
        doc="how far the apparent wind must cross the stern before the boom gybes (0 = the reference's instant flip)",
        ge=0,
        lt=math.pi / 2,
    )
    rudder_flow_sign: float = param(
        unit="1",
        doc="1: the rudder's force follows the sign of the flow over it, so it reverses going astern; "
        "0 = the reference's, always as if the water came from ahead",
        ge=0,
        le=1,
        integer=True,
    )
    # Environment
    water_density_kg_m3: float = param(unit="kg/m^3", doc="water density rho_w", gt=0)
    air_density_kg_m3: float = param(unit="kg/m^3", doc="air density rho_a", gt=0)
    water_viscosity_m2_s: float = param(
        unit="m^2/s", doc="water kinematic viscosity nu_w (as the reference uses it)", gt=0
    )
    air_viscosity_m2_s: float = param(unit="m^2/s", doc="air kinematic viscosity nu_a (as the reference uses it)", gt=0)
    gravity_m_s2: float = param(unit="m/s^2", doc="gravitational acceleration g", gt=0)

    def __post_init__(self) -> None:
        validate(self)

    def replace(self, **changes: float) -> BoatParams:
        """A copy with some fields changed, validated like a loaded file."""
        return dataclasses.replace(self, **changes)


_REFERENCE_FILE = "reference_boat.toml"
_TABLE = "boat"


def load_boat_params(path: str | Path) -> BoatParams:
    """Read a boat file (same layout as the shipped reference boat); raises ParamsError."""
    return load_toml(BoatParams, path, table=_TABLE)


def reference_boat_params() -> BoatParams:
    """The reference boat shipped inside the package."""
    text = resources.files("sailcommon.data").joinpath(_REFERENCE_FILE).read_text(encoding="utf-8")
    return loads_toml(BoatParams, text, source=f"sailcommon/data/{_REFERENCE_FILE}", table=_TABLE)
