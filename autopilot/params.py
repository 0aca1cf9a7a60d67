"""The vehicle's tunables beyond the inner loop, and the parameter table the
ground station sees (PARAM_* protocol): one MAVLink name per field, units and
ranges from the dataclass declarations."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from autopilot.control.params import ControlParams
from autopilot.planner.kinds import PlannerKind
from sailcommon.mavlink_setup import float32, mavlink
from sailcommon.params import ParamsError, ParamSpec, load_toml, param, specs, validate

__all__ = [
    "VehicleParams",
    "ParameterTable",
    "ArmingCheck",
    "FenceAction",
    "GcsLossAction",
    "Planner",
    "load_vehicle_params",
]


class FenceAction:
    REPORT = 0
    RTL = 1
    HOLD = 2


Planner = PlannerKind
"""NAV_PLANNER's values (autopilot.planner.kinds, where the kinds are defined once)"""


class ArmingCheck:
    """ARMING_CHECK bits, ArduPilot's numbering (AP_Arming): 1 enables every check."""

    ALL = 1
    GPS = 8
    """GPS lock"""
    WIND = 512
    """the wind sensor (ArduPilot's airspeed-sensor bit: the boat's air-data sensor)"""
    FENCE = 8192
    """ArduPilot's "system" bit: a fence breach"""
    MISSION = 16384
    """AUTO needs a mission"""
    MAX = 2**20 - 1


class GcsLossAction:
    CONTINUE = 0
    RTL = 1
    HOLD = 2


class EnvelopeUse:
    """NAV_ENVELOPE: how the polar planner uses the helm envelope (autopilot.envelope)."""

    OFF = 0
    MADE_GOOD = 1
    HELD = 2


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class VehicleParams:
    nav_no_go_rad: float = param(
        math.radians(45.0),
        unit="rad",
        doc="half-angle of the no-go zone: closest true wind angle sailed",
        gt=0,
        lt=math.pi / 2,
    )
    nav_corridor_m: float = param(20.0, unit="m", doc="half-width of the tacking corridor around the track", gt=0)
    nav_min_tack_interval_s: float = param(15.0, unit="s", doc="shortest time between two tacks", ge=0)
    nav_acceptance_m: float = param(5.0, unit="m", doc="default waypoint acceptance radius", gt=0)
    nav_pass_m: float = param(
        0.0,
        unit="m",
        doc="a waypoint passed (past the line through it square to the leg, as ArduPilot Rover) within this "
        "distance counts as reached too, so the boat does not turn back for one it went by; 0 (default): the "
        "circle only, since a beating boat crosses that line at the layline, far from the mark",
        ge=0,
    )
    nav_lookahead_m: float = param(15.0, unit="m", doc="line-of-sight look-ahead along the track", gt=0)
    loiter_radius_m: float = param(20.0, unit="m", doc="LOITER: half-length of the reach sailed across the wind", gt=0)
    wind_filter_tau_s: float = param(
        10.0, unit="s", doc="time constant of the true-wind estimate (filtered on the circle)", gt=0
    )
    fs_gps_timeout_s: float = param(2.0, unit="s", doc="no GPS for this long (sensor time): failsafe", gt=0)
    fs_wind_timeout_s: float = param(5.0, unit="s", doc="no wind sensor for this long: not ready to arm", gt=0)
    fs_gcs_timeout_s: float = param(
        5.0,
        unit="s",
        doc="no ground-station heartbeat for this long (wall time), once one has been heard for twice this: GCS lost",
        gt=0,
    )
    fs_gcs_action: float = param(
        GcsLossAction.CONTINUE, unit="enum", doc="on GCS loss: 0 keep sailing, 1 RTL, 2 HOLD", ge=0, le=2, integer=True
    )
    fence_action: float = param(
        FenceAction.RTL, unit="enum", doc="on a fence breach: 0 report, 1 RTL, 2 HOLD", ge=0, le=2, integer=True
    )
    fence_margin_m: float = param(
        5.0,
        unit="m",
        doc="the safety layer keeps the baseline guidance's course (no plan) this far from fence walls and exclusions",
        ge=0,
        le=50,
    )
    fence_lookahead_s: float = param(
        15.0,
        unit="s",
        doc="the safety layer predicts the boat's path this far ahead for every commanded course",
        gt=0,
        le=120,
    )
    safe_margin_m: float = param(
        1.0,
        unit="m",
        doc="the safety layer keeps a planned course this far from fence walls and exclusions (plans keep 2 m)",
        ge=0,
        le=50,
    )
    safe_turn_radius_m: float = param(
        8.0,
        unit="m",
        doc="the turning circle the safety layer predicts (the reference boat: 2.5-4 m at best, 7-17 m typical)",
        ge=1,
        le=100,
    )
    nav_planner: float = param(
        float(PlannerKind.POLAR),
        unit="enum",
        doc=(
            "guidance: 0 baseline (line of sight with tacking), 1 the seed paper's planner, 2 the polar planner "
            "(bounded: a valid plan within milliseconds), 3 the multi-start IPOPT polar planner (for comparison)"
        ),
        ge=float(min(PlannerKind)),
        le=float(max(PlannerKind)),
        integer=True,
    )
    nav_replan_s: float = param(5.0, unit="s", doc="planner: time between re-plans (sensor time)", gt=0, le=120)
    nav_envelope: float = param(
        EnvelopeUse.OFF,
        unit="enum",
        doc="polar planner and the helm envelope (measured on the model, refreshed from the boat's own frames): "
        "0 plans on the whole polar; 1 with the speed the boat makes good on each course in this sea; 2 as 1, "
        "and leaves out the courses held worse than NAV_HOLD_RMS",
        ge=0,
        le=2,
        integer=True,
    )
    nav_hold_rms_rad: float = param(
        math.radians(10.0),
        unit="rad",
        doc="helm envelope (NAV_ENVELOPE 2): a course counts as held when its RMS course error is at most this",
        ge=math.radians(1.0),
        le=math.pi,
    )
    ais_timeout_s: float = param(
        240.0,
        unit="s",
        doc="traffic: a vessel unheard this long is dropped (class B reports every 3 min below 2 kn)",
        gt=0,
        le=1800,
    )
    ais_range_m: float = param(
        5000.0, unit="m", doc="traffic: vessels reported farther than this are not tracked", gt=0, le=100000
    )
    ais_cpa_m: float = param(
        50.0,
        unit="m",
        doc="traffic: risk of collision when a vessel's predicted closest approach is nearer than this within "
        "AIS_TCPA_S",
        ge=5,
        le=2000,
    )
    ais_pass_m: float = param(
        35.0,
        unit="m",
        doc="traffic: giving way, plans pass a vessel at least this far off (and astern of it)",
        ge=2,
        le=2000,
    )
    ais_tcpa_s: float = param(
        180.0, unit="s", doc="traffic: how far ahead a closest approach counts as a risk of collision", gt=0, le=1800
    )
    ais_close_m: float = param(
        25.0,
        unit="m",
        doc="traffic: the safety layer keeps every vessel at least this far off (at most AIS_PASS_M), and plans "
        "every vessel the vehicle has no encounter with; standing on, the vehicle acts once the predicted closest "
        "approach is nearer than this",
        ge=2,
        le=1000,
    )
    ais_standon_s: float = param(
        50.0,
        unit="s",
        doc="traffic: standing on (COLREG rule 17), the vehicle holds course until the give-way vessel's action "
        "is not enough (a closest approach nearer than AIS_CLOSE_M) this long before it (or AIS_STANDON_M)",
        gt=0,
        le=600,
    )
    ais_standon_m: float = param(
        80.0,
        unit="m",
        doc="traffic: standing on, the vehicle also acts once the vessel is this near and its action is not "
        "enough (a slow approach gives little time: by then it is near)",
        ge=0,
        le=5000,
    )
    ais_ahead_s: float = param(
        60.0,
        unit="s",
        doc="traffic: giving way, plans keep clear of this many seconds of the vessel's track ahead of it (so "
        "they pass astern)",
        ge=0,
        le=300,
    )
    ais_grow_m_s: float = param(
        0.1,
        unit="m/s",
        doc="traffic: the margin kept from a vessel grows this much for every second its track is predicted "
        "(from its last report)",
        ge=0,
        le=10,
    )
    ais_max_plan: float = param(
        12,
        unit="vessels",
        doc="traffic: the most vessels a plan keeps clear of (the nearest approaches first)",
        ge=1,
        le=32,
        integer=True,
    )
    arming_check: float = param(
        ArmingCheck.ALL,
        unit="bitmask",
        doc="pre-arm checks, as ArduPilot's ARMING_CHECK: 1 all; 0 none (arming always succeeds); otherwise the sum of "
        "8 GPS fix, 512 wind sensor, 8192 fence not breached, 16384 a mission for AUTO",
        ge=0,
        le=ArmingCheck.MAX,
        integer=True,
    )

    def __post_init__(self) -> None:
        validate(self)


def load_vehicle_params(path: str | Path) -> VehicleParams:
    return load_toml(VehicleParams, path, table="vehicle", partial=True)


# MAVLink parameter ids (16 characters at most) for every field.
_NAMES: dict[str, tuple[str, str]] = {
    "CTL_Q_HDG": ("control", "lqr_q_heading"),
    "CTL_Q_RATE": ("control", "lqr_q_yaw_rate"),
    "CTL_Q_INT": ("control", "lqr_q_integral"),
    "CTL_R": ("control", "lqr_r"),
    "CTL_RUDMAX_RAD": ("control", "rudder_limit_rad"),
    "CTL_MINSPD_M_S": ("control", "min_control_speed_m_s"),
    "CTL_PERIOD_S": ("control", "heading_period_s"),
    "SAIL_PERIOD_S": ("control", "sail_period_s"),
    "SAIL_AOA_RAD": ("control", "sail_max_angle_of_attack_rad"),
    "SAIL_DEPWR_M_S": ("control", "sail_depower_wind_speed_m_s"),
    "SAIL_MAX_RAD": ("control", "sail_max_rad"),
    "SAIL_SPD_GAIN": ("control", "sail_speed_gain"),
    "NAV_NOGO_RAD": ("vehicle", "nav_no_go_rad"),
    "NAV_CORRIDOR_M": ("vehicle", "nav_corridor_m"),
    "NAV_TACK_MIN_S": ("vehicle", "nav_min_tack_interval_s"),
    "NAV_ACCEPT_M": ("vehicle", "nav_acceptance_m"),
    "NAV_PASS_M": ("vehicle", "nav_pass_m"),
    "NAV_LOOKAHD_M": ("vehicle", "nav_lookahead_m"),
    "LOIT_RADIUS_M": ("vehicle", "loiter_radius_m"),
    "WIND_TAU_S": ("vehicle", "wind_filter_tau_s"),
    "FS_GPS_TOUT_S": ("vehicle", "fs_gps_timeout_s"),
    "FS_WIND_TOUT_S": ("vehicle", "fs_wind_timeout_s"),
    "FS_GCS_TOUT_S": ("vehicle", "fs_gcs_timeout_s"),
    "FS_GCS_ACTION": ("vehicle", "fs_gcs_action"),
    "FENCE_ACTION": ("vehicle", "fence_action"),
    "FENCE_MARGIN": ("vehicle", "fence_margin_m"),
    "FENCE_LOOK_S": ("vehicle", "fence_lookahead_s"),
    "SAFE_MARGIN_M": ("vehicle", "safe_margin_m"),
    "SAFE_TURN_R_M": ("vehicle", "safe_turn_radius_m"),
    "NAV_PLANNER": ("vehicle", "nav_planner"),
    "NAV_REPLAN_S": ("vehicle", "nav_replan_s"),
    "NAV_ENVELOPE": ("vehicle", "nav_envelope"),
    "NAV_HOLD_RMS": ("vehicle", "nav_hold_rms_rad"),
    "ARMING_CHECK": ("vehicle", "arming_check"),
    "AIS_TIMEOUT_S": ("vehicle", "ais_timeout_s"),
    "AIS_RANGE_M": ("vehicle", "ais_range_m"),
    "AIS_CPA_M": ("vehicle", "ais_cpa_m"),
    "AIS_PASS_M": ("vehicle", "ais_pass_m"),
    "AIS_TCPA_S": ("vehicle", "ais_tcpa_s"),
    "AIS_CLOSE_M": ("vehicle", "ais_close_m"),
    "AIS_STANDON_S": ("vehicle", "ais_standon_s"),
    "AIS_STANDON_M": ("vehicle", "ais_standon_m"),
    "AIS_AHEAD_S": ("vehicle", "ais_ahead_s"),
    "AIS_GROW_M_S": ("vehicle", "ais_grow_m_s"),
    "AIS_MAX_PLAN": ("vehicle", "ais_max_plan"),
}


@dataclasses.dataclass(frozen=True, slots=True)
class ParameterTable:
    """All ground-station-visible parameters: a control and a vehicle set, addressed by MAVLink name."""

    control: ControlParams = ControlParams()
    vehicle: VehicleParams = VehicleParams()

    @staticmethod
    def names() -> tuple[str, ...]:
        return tuple(_NAMES)

    @staticmethod
    def spec(name: str) -> ParamSpec:
        group, field = _NAMES[name]
        return specs(ControlParams if group == "control" else VehicleParams)[field]

    def get(self, name: str) -> float:
        group, field = _NAMES[name]
        return float(getattr(getattr(self, group), field))

    @staticmethod
    def mavlink_type(name: str) -> int:
        """MAV_PARAM_TYPE on the wire: INT32 for the whole-number parameters (enums, bitmasks), as ArduPilot
        reports its integer parameters (so MAVSDK's get_param_int and QGroundControl's editors take them),
        REAL32 for the rest. INT32 for every integer, not ArduPilot's per-declaration width (INT8 for an
        enum): each of these fits, and a client that insists on one integer type (MAVSDK's int accessors
        are int32) reads them all. Values are C-cast into the float field, as ArduPilot encodes them
        (AUTOPILOT_VERSION says so with MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST)."""
        return mavlink.MAV_PARAM_TYPE_INT32 if ParameterTable.spec(name).integer else mavlink.MAV_PARAM_TYPE_REAL32

    def with_value(self, name: str, value: float) -> ParameterTable:
        """A new table with one parameter changed; ParamsError names the rule when the value breaks it."""
        if name not in _NAMES:
            raise ParamsError(f"unknown parameter {name!r}")
        group, field = _NAMES[name]
        spec = self.spec(name)
        if float32(value) == float32(self.get(name)):
            return self  # the value as read over MAVLink (float32): writing it back changes nothing
        if not spec.admits(float(value)):
            raise ParamsError(f"{name} = {value!r} [{spec.unit}] breaks the rule: must be {spec.rule()}")
        changed = dataclasses.replace(getattr(self, group), **{field: float(value)})
        return dataclasses.replace(self, **{group: changed})

    def as_dict(self) -> dict[str, float]:
        return {name: self.get(name) for name in _NAMES}

    @staticmethod
    def from_dict(values: dict[str, Any], *, source: str) -> ParameterTable:
        table = ParameterTable()
        for name, value in values.items():
            if name not in _NAMES:
                raise ParamsError(f"{source}: unknown parameter {name!r}")
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParamsError(f"{source}: parameter {name} must be a number, got {value!r}")
            try:
                table = table.with_value(name, float(value))
            except OverflowError:  # an integer beyond any float (JSON integers are unbounded)
                raise ParamsError(
                    f"{source}: {name} = an integer of {len(str(abs(value)))} digits is beyond any float: "
                    f"must be {ParameterTable.spec(name).rule()}"
                ) from None
            except ParamsError as err:  # with_value names the parameter and the rule; the file is said here
                raise ParamsError(f"{source}: {err}") from None
        return table


assert all(len(name) <= 16 for name in _NAMES)
