"""The simulator link: the MAVLink contract between `sitl` and an autopilot, defined once.

docs/protocol.md describes it for people; this module is it for code. The
simulator encodes sensor readings with the `encode_*` functions and decodes
actuator commands with `decode_actuators`; an autopilot does the reverse.
Everything on the wire is in MAVLink units and frames (NED, FRD, compass);
the dataclasses here carry SI values in those same frames, and
`sailcommon.frames` converts to the model's frames.

A *frame* is what the simulator sends for one simulation time: HIL_GPS and
the apparent wind when they are due, then always ATTITUDE, which closes the
frame. In lockstep the autopilot answers every frame with one
HIL_ACTUATOR_CONTROLS whose time_usec equals the frame's time.
"""

from __future__ import annotations

import dataclasses
import math

from sailcommon.mavlink_setup import float32, mavlink
from sailcommon.state import STATE_NAMES

__all__ = [
    "SIM_SYSTEM_ID",
    "SIM_PORT",
    "SIM_COMPONENT_ID",
    "AUTOPILOT_COMPONENT_ID",
    "AWA_NAME",
    "AWS_NAME",
    "TRUTH_NAME",
    "decode_truth",
    "TRUTH_FIELDS",
    "GpsFix",
    "Attitude",
    "ApparentWind",
    "ActuatorCommand",
    "BatteryReading",
    "BATTERY_LOW",
    "bounded_int",
    "BATTERY_CRITICAL",
    "encode_battery",
    "decode_battery",
    "received_battery",
    "SimLinkError",
    "encode_gps",
    "decode_gps",
    "encode_attitude",
    "decode_attitude",
    "encode_apparent_wind",
    "decode_named_value",
    "encode_actuators",
    "decode_actuators",
    "received_gps",
    "received_attitude",
    "received_wind",
    "received_actuators",
    "encode_truth",
    "encode_truth_state",
    "encode_heartbeat",
    "rudder_angle_from_norm",
    "sail_angle_from_norm",
    "rudder_norm_from_angle",
    "sail_norm_from_angle",
]

SIM_SYSTEM_ID = 1
SIM_PORT = 4560
"""the UDP port sitl listens on for its autopilot unless told otherwise (as ArduPilot's and PX4's SITL)"""
SIM_COMPONENT_ID = mavlink.MAV_COMP_ID_PERIPHERAL
AUTOPILOT_COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
AWA_NAME = "AWA_RAD"
AWS_NAME = "AWS_M_S"
TRUTH_NAME = "TRUTH"
TRUTH_FIELDS = (
    *STATE_NAMES,
    "wind_x",
    "wind_y",
    "rudder_cmd",
    "sail_cmd",
    "boom_side",
)

_UINT16_MAX = 65535


class SimLinkError(ValueError):
    """A message on the simulator link breaks the contract; the text says how."""


# -- sensor messages, simulator -> autopilot ------------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class GpsFix:
    time_usec: int
    lat_deg: float
    lon_deg: float
    alt_m: float
    north_m_s: float
    east_m_s: float
    down_m_s: float
    fix_type: int = 3
    satellites: int = 12
    hdop: float = 0.9
    vdop: float = 1.4

    @property
    def ground_speed_m_s(self) -> float:
        return math.hypot(self.north_m_s, self.east_m_s)


def encode_gps(link: mavlink.MAVLink, fix: GpsFix) -> mavlink.MAVLink_message:
    """HIL_GPS: lat/lon degE7, alt mm, velocities cm/s NED, cog cdeg (65535 when not moving)."""
    speed_cm_s = fix.ground_speed_m_s * 100.0
    if speed_cm_s >= 1.0:
        cog_cdeg = int(round(math.degrees(math.atan2(fix.east_m_s, fix.north_m_s)) * 100.0)) % 36000
    else:
        cog_cdeg = _UINT16_MAX
    return link.hil_gps_encode(
        fix.time_usec,
        fix.fix_type,
        int(round(fix.lat_deg * 1e7)),
        int(round(fix.lon_deg * 1e7)),
        int(round(fix.alt_m * 1000.0)),
        int(round(fix.hdop * 100.0)),
        int(round(fix.vdop * 100.0)),
        min(int(round(speed_cm_s)), _UINT16_MAX - 1),
        _cm(fix.north_m_s),
        _cm(fix.east_m_s),
        _cm(fix.down_m_s),
        cog_cdeg,
        fix.satellites,
    )


def decode_gps(message: mavlink.MAVLink_message) -> GpsFix:
    return GpsFix(
        time_usec=int(message.time_usec),
        lat_deg=message.lat * 1e-7,
        lon_deg=message.lon * 1e-7,
        alt_m=message.alt * 1e-3,
        north_m_s=message.vn * 0.01,
        east_m_s=message.ve * 0.01,
        down_m_s=message.vd * 0.01,
        fix_type=int(message.fix_type),
        satellites=int(message.satellites_visible),
        hdop=message.eph * 0.01,
        vdop=message.epv * 0.01,
    )


@dataclasses.dataclass(frozen=True, slots=True)
class Attitude:
    """AHRS output: FRD body in NED, rates about FRD axes."""

    time_usec: int
    roll_rad: float
    pitch_rad: float
    yaw_ned_rad: float
    roll_rate_rad_s: float
    pitch_rate_rad_s: float
    yaw_rate_rad_s: float


def encode_attitude(link: mavlink.MAVLink, attitude: Attitude) -> mavlink.MAVLink_message:
    """ATTITUDE (time_boot_ms = simulation time in ms). It closes every frame."""
    return link.attitude_encode(
        _ms(attitude.time_usec),
        attitude.roll_rad,
        attitude.pitch_rad,
        attitude.yaw_ned_rad,
        attitude.roll_rate_rad_s,
        attitude.pitch_rate_rad_s,
        attitude.yaw_rate_rad_s,
    )


def decode_attitude(message: mavlink.MAVLink_message) -> Attitude:
    return Attitude(
        time_usec=int(message.time_boot_ms) * 1000,
        roll_rad=message.roll,
        pitch_rad=message.pitch,
        yaw_ned_rad=message.yaw,
        roll_rate_rad_s=message.rollspeed,
        pitch_rate_rad_s=message.pitchspeed,
        yaw_rate_rad_s=message.yawspeed,
    )


@dataclasses.dataclass(frozen=True, slots=True)
class ApparentWind:
    """Masthead wind sensor: where the apparent wind comes from relative to the bow,
    clockwise positive (from starboard) in [-pi, pi], and its speed."""

    time_usec: int
    awa_cw_rad: float
    aws_m_s: float


def encode_apparent_wind(link: mavlink.MAVLink, wind: ApparentWind) -> tuple[mavlink.MAVLink_message, ...]:
    """Two NAMED_VALUE_FLOAT: AWA_RAD and AWS_M_S, stamped with the simulation time in ms."""
    ms = _ms(wind.time_usec)
    return (
        link.named_value_float_encode(ms, AWA_NAME.encode(), wind.awa_cw_rad),
        link.named_value_float_encode(ms, AWS_NAME.encode(), wind.aws_m_s),
    )


def decode_named_value(message: mavlink.MAVLink_message) -> tuple[str, int, float]:
    """(name, time_usec, value) of a NAMED_VALUE_FLOAT."""
    name = message.name
    if isinstance(name, bytes):
        name = name.decode("ascii", errors="replace")
    return name.rstrip("\x00"), int(message.time_boot_ms) * 1000, float(message.value)


@dataclasses.dataclass(frozen=True, slots=True)
class BatteryReading:
    """The battery monitor (sitl.power): NaN where the monitor does not know."""

    voltage_v: float
    current_a: float
    consumed_ah: float
    remaining: float
    """charge left, 0-1"""


_UNKNOWN_VOLTAGE_MV = 65535
BATTERY_LOW, BATTERY_CRITICAL = 0.2, 0.1
"""the charge left (fraction) at which BATTERY_STATUS says LOW and CRITICAL"""


def encode_battery(link: mavlink.MAVLink, battery: BatteryReading) -> mavlink.MAVLink_message:
    """BATTERY_STATUS as a battery monitor sends it: the pack's voltage in voltages[0] mV (cells unknown),
    current cA, consumed mAh, remaining %, temperature and energy unknown; charge_state OK, LOW (20 % left)
    or CRITICAL (10 %)."""
    remaining = battery.remaining
    charge = (
        mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL
        if remaining <= BATTERY_CRITICAL
        else mavlink.MAV_BATTERY_CHARGE_STATE_LOW
        if remaining <= BATTERY_LOW
        else mavlink.MAV_BATTERY_CHARGE_STATE_OK
    )
    return link.battery_status_encode(
        0,
        mavlink.MAV_BATTERY_FUNCTION_ALL,
        mavlink.MAV_BATTERY_TYPE_LIFE,
        32767,
        [bounded_int(battery.voltage_v * 1000.0, 0, _UNKNOWN_VOLTAGE_MV - 1, _UNKNOWN_VOLTAGE_MV)]
        + [_UNKNOWN_VOLTAGE_MV] * 9,
        bounded_int(battery.current_a * 100.0, -1, 32767, -1),
        bounded_int(battery.consumed_ah * 1000.0, -1, 2**31 - 1, -1),
        -1,
        bounded_int(remaining * 100.0, -1, 100, -1),
        0,
        charge,
    )


def decode_battery(message: mavlink.MAVLink_message) -> BatteryReading:
    millivolts, centiamps = int(message.voltages[0]), int(message.current_battery)
    consumed, remaining = int(message.current_consumed), int(message.battery_remaining)
    return BatteryReading(
        voltage_v=math.nan if millivolts == _UNKNOWN_VOLTAGE_MV else millivolts * 1e-3,
        current_a=math.nan if centiamps == -1 else centiamps * 0.01,
        consumed_ah=math.nan if consumed == -1 else consumed * 1e-3,
        remaining=math.nan if remaining == -1 else remaining * 0.01,
    )


def bounded_int(value: float, low: int, high: int, unknown: int) -> int:
    """round(value) within [low, high]; `unknown` for NaN or inf (MAVLink's "not known")."""
    if not math.isfinite(value):
        return unknown
    return min(max(int(round(value)), low), high)


def encode_heartbeat(link: mavlink.MAVLink) -> mavlink.MAVLink_message:
    """The simulator's own heartbeat (1 Hz of simulation time): not a vehicle, a peripheral."""
    return link.heartbeat_encode(
        mavlink.MAV_TYPE_GENERIC, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE
    )


# -- actuator commands, autopilot -> simulator ----------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class ActuatorCommand:
    """Normalised commands: rudder -1..1 (+1 = full starboard helm, the boat turns
    clockwise), sail 0..1 (0 = sheeted in, 1 = eased to the sail stop)."""

    time_usec: int
    rudder_norm: float
    sail_norm: float
    lockstep: bool = False
    armed: bool = False


def encode_actuators(link: mavlink.MAVLink, command: ActuatorCommand) -> mavlink.MAVLink_message:
    controls = [0.0] * 16
    controls[0] = command.rudder_norm
    controls[1] = command.sail_norm
    mode = mavlink.MAV_MODE_FLAG_SAFETY_ARMED if command.armed else 0
    flags = mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP if command.lockstep else 0
    return link.hil_actuator_controls_encode(command.time_usec, controls, mode, flags)


def decode_actuators(message: mavlink.MAVLink_message) -> tuple[ActuatorCommand, tuple[str, ...]]:
    """The command and the list of what was clipped; raises SimLinkError for a command that cannot be used."""
    controls = list(message.controls)
    return _checked_actuators(
        float(controls[0]),
        float(controls[1]),
        time_usec=int(message.time_usec),
        lockstep=bool(message.flags & mavlink.HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
        armed=bool(message.mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED),
    )


def _checked_actuators(
    rudder: float, sail: float, *, time_usec: int, lockstep: bool, armed: bool
) -> tuple[ActuatorCommand, tuple[str, ...]]:
    if not (math.isfinite(rudder) and math.isfinite(sail)):
        raise SimLinkError(f"HIL_ACTUATOR_CONTROLS with non-finite controls: rudder {rudder!r}, sail {sail!r}")
    clipped = []
    if abs(rudder) > 1.0:
        clipped.append(f"rudder {rudder:g} outside [-1, 1]")
        rudder = math.copysign(1.0, rudder)
    if not 0.0 <= sail <= 1.0:
        clipped.append(f"sail {sail:g} outside [0, 1]")
        sail = min(max(sail, 0.0), 1.0)
    command = ActuatorCommand(time_usec=time_usec, rudder_norm=rudder, sail_norm=sail, lockstep=lockstep, armed=armed)
    return command, tuple(clipped)


# -- what the other end receives, without the wire --------------------------------
# The in-process backend (runner.in_process) runs the world and the vehicle in one loop. What each side
# gets is what it would decode from the other's message: the fields rounded as the wire rounds them (ints
# of their units, float32), so both backends sail the same race. tests/test_sim_link.py holds each of these
# equal, bit for bit, to decoding the encoded message.


def received_gps(fix: GpsFix) -> GpsFix:
    """decode_gps(encode_gps(fix)), as the vehicle reads it (the fields it decodes)."""
    return GpsFix(
        time_usec=int(fix.time_usec),
        lat_deg=int(round(fix.lat_deg * 1e7)) * 1e-7,
        lon_deg=int(round(fix.lon_deg * 1e7)) * 1e-7,
        alt_m=int(round(fix.alt_m * 1000.0)) * 1e-3,
        north_m_s=_cm(fix.north_m_s) * 0.01,
        east_m_s=_cm(fix.east_m_s) * 0.01,
        down_m_s=_cm(fix.down_m_s) * 0.01,
        fix_type=int(fix.fix_type),
        satellites=int(fix.satellites),
        hdop=int(round(fix.hdop * 100.0)) * 0.01,
        vdop=int(round(fix.vdop * 100.0)) * 0.01,
    )


def received_attitude(attitude: Attitude) -> Attitude:
    """decode_attitude(encode_attitude(attitude)): milliseconds, float32 angles and rates."""
    return Attitude(
        time_usec=_ms(attitude.time_usec) * 1000,
        roll_rad=float32(attitude.roll_rad),
        pitch_rad=float32(attitude.pitch_rad),
        yaw_ned_rad=float32(attitude.yaw_ned_rad),
        roll_rate_rad_s=float32(attitude.roll_rate_rad_s),
        pitch_rate_rad_s=float32(attitude.pitch_rate_rad_s),
        yaw_rate_rad_s=float32(attitude.yaw_rate_rad_s),
    )


def received_wind(wind: ApparentWind) -> ApparentWind:
    """The reading the vehicle's frame assembler makes of encode_apparent_wind's two NAMED_VALUE_FLOATs."""
    return ApparentWind(
        time_usec=_ms(wind.time_usec) * 1000, awa_cw_rad=float32(wind.awa_cw_rad), aws_m_s=float32(wind.aws_m_s)
    )


_OFFLINE = mavlink.MAVLink(None)  # builds messages only (encode_battery needs an encoder; nothing is sent)


def received_battery(battery: BatteryReading) -> BatteryReading:
    """decode_battery(encode_battery(battery)): mV, cA, mAh and whole per cent."""
    return decode_battery(encode_battery(_OFFLINE, battery))


def received_actuators(command: ActuatorCommand) -> tuple[ActuatorCommand, tuple[str, ...]]:
    """decode_actuators(encode_actuators(command)), as the simulator takes it (raises SimLinkError likewise)."""
    return _checked_actuators(
        float32(command.rudder_norm),
        float32(command.sail_norm),
        time_usec=int(command.time_usec),
        lockstep=bool(command.lockstep),
        armed=bool(command.armed),
    )


def rudder_angle_from_norm(rudder_norm: float, *, rudder_max_angle_rad: float) -> float:
    return min(max(rudder_norm, -1.0), 1.0) * rudder_max_angle_rad


def sail_angle_from_norm(sail_norm: float, *, sail_max_angle_rad: float) -> float:
    return min(max(sail_norm, 0.0), 1.0) * sail_max_angle_rad


def rudder_norm_from_angle(rudder_rad: float, *, rudder_max_angle_rad: float) -> float:
    return min(max(rudder_rad / rudder_max_angle_rad, -1.0), 1.0)


def sail_norm_from_angle(sail_rad: float, *, sail_max_angle_rad: float) -> float:
    return min(max(sail_rad / sail_max_angle_rad, 0.0), 1.0)


# -- truth, simulator -> evaluation tools only ------------------------------------


def encode_truth(link: mavlink.MAVLink, *, time_usec: int, values: tuple[float, ...]) -> mavlink.MAVLink_message:
    """DEBUG_FLOAT_ARRAY "TRUTH": the model's full state and inputs, model frames (see TRUTH_FIELDS)."""
    if len(values) != len(TRUTH_FIELDS):
        raise ValueError(f"truth has {len(TRUTH_FIELDS)} values, got {len(values)}")
    data = list(values) + [0.0] * (58 - len(values))
    return link.debug_float_array_encode(time_usec, TRUTH_NAME.encode(), 0, data)


def decode_truth(message: mavlink.MAVLink_message) -> tuple[int, tuple[float, ...]] | None:
    """(time_usec, values in TRUTH_FIELDS order) of a DEBUG_FLOAT_ARRAY "TRUTH", or None for another message."""
    if message.get_type() != "DEBUG_FLOAT_ARRAY" or str(message.name).rstrip("\x00") != TRUTH_NAME:
        return None
    return int(message.time_usec), tuple(float(v) for v in message.data[: len(TRUTH_FIELDS)])


def encode_truth_state(
    link: mavlink.MAVLink,
    *,
    time_usec: int,
    lat_deg: float,
    lon_deg: float,
    alt_m: float,
    quaternion: tuple[float, float, float, float],
    rates_frd_rad_s: tuple[float, float, float],
    velocity_ned_m_s: tuple[float, float, float],
) -> mavlink.MAVLink_message:
    """HIL_STATE_QUATERNION: the true state in the form PX4's simulators publish ground truth."""
    speed_cm_s = int(round(math.hypot(velocity_ned_m_s[0], velocity_ned_m_s[1]) * 100.0))
    return link.hil_state_quaternion_encode(
        time_usec,
        list(quaternion),
        *rates_frd_rad_s,
        int(round(lat_deg * 1e7)),
        int(round(lon_deg * 1e7)),
        int(round(alt_m * 1000.0)),
        *(_cm(v) for v in velocity_ned_m_s),
        min(speed_cm_s, _UINT16_MAX),
        min(speed_cm_s, _UINT16_MAX),
        0,
        0,
        0,
    )


def _cm(value_m_s: float) -> int:
    return max(-32767, min(32767, int(round(value_m_s * 100.0))))


def _ms(time_usec: int) -> int:
    return (time_usec // 1000) & 0xFFFFFFFF
