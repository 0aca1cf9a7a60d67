"""Telemetry to the ground station: which messages, their default rates, and how
each is built from the vehicle state (NED, compass degrees and MAVLink units at
this boundary). Rates are wall-clock: a ground station is a real-time peer."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.core import Mode, StepOutput, VehicleState, prearm_failures
from autopilot.params import ParameterTable
from autopilot.planner.problem import Plan
from sailcommon.ais import encode_ais_vessel
from sailcommon.frames import (
    attitude_frd_from_flu,
    awa_cw_from_model,
    compass_rad,
    velocity_ned_from_enu,
    wind_from_compass,
    yaw_ned_from_enu,
)
from sailcommon.gcslink import AUTOPILOT_TYPE, VEHICLE_TYPE, PlanReport, encode_plan_report, first_sailed_seq
from sailcommon.mavlink_setup import AvailableModesMessage, ProtocolVersionMessage, mavlink
from sailcommon.simlink import AWA_NAME, AWS_NAME, BATTERY_CRITICAL, bounded_int, encode_battery

__all__ = [
    "DEFAULT_INTERVALS_S",
    "NO_SPEED_CAP",
    "SPEED_CAP_NAME",
    "build",
    "heartbeat",
    "gps_raw_int",
    "autopilot_version",
    "available_mode",
    "flight_information",
    "protocol_version",
    "home_position",
    "plan_corners",
    "plan_waypoints",
]

M = mavlink
SPEED_CAP_NAME = "SPDCAP_M_S"
"""NAMED_VALUE_FLOAT: the speed cap DO_CHANGE_SPEED set, m/s"""
NO_SPEED_CAP = -1.0
"""SPDCAP_M_S without a cap"""
DEFAULT_INTERVALS_S = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "GPS_RAW_INT": 1.0,  # with SYS_STATUS, as ArduPilot's EXTENDED_STATUS stream (SRn_EXT_STAT) carries them
    "GLOBAL_POSITION_INT": 0.2,
    "ATTITUDE": 0.1,
    "VFR_HUD": 0.25,
    "NAV_CONTROLLER_OUTPUT": 0.5,
    "MISSION_CURRENT": 1.0,
    "WIND": 1.0,
    "WIND_COV": 1.0,  # with WIND: PX4-style clients (MAVSDK's telemetry.wind) read this one
    "EXTENDED_SYS_STATE": 1.0,  # the rate QGroundControl asks an ArduPilot vehicle for
    "BATTERY_STATUS": 1.0,  # ArduPilot's EXTRA3 stream; QGroundControl's battery reads only this one
    "NAMED_VALUE_FLOAT": 1.0,
    "HOME_POSITION": 5.0,
    "TRAJECTORY_REPRESENTATION_WAYPOINTS": 1.0,
    "AIS_VESSEL": 2.0,  # every tracked vessel (the nearest MAX_AIS_FORWARDED), as ArduPilot's AP_AIS forwards
}
MESSAGE_IDS = {
    "HEARTBEAT": M.MAVLINK_MSG_ID_HEARTBEAT,
    "SYS_STATUS": M.MAVLINK_MSG_ID_SYS_STATUS,
    "GPS_RAW_INT": M.MAVLINK_MSG_ID_GPS_RAW_INT,
    "GLOBAL_POSITION_INT": M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    "ATTITUDE": M.MAVLINK_MSG_ID_ATTITUDE,
    "VFR_HUD": M.MAVLINK_MSG_ID_VFR_HUD,
    "NAV_CONTROLLER_OUTPUT": M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT,
    "MISSION_CURRENT": M.MAVLINK_MSG_ID_MISSION_CURRENT,
    "WIND": M.MAVLINK_MSG_ID_WIND,
    "WIND_COV": M.MAVLINK_MSG_ID_WIND_COV,
    "EXTENDED_SYS_STATE": M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    "BATTERY_STATUS": M.MAVLINK_MSG_ID_BATTERY_STATUS,
    "NAMED_VALUE_FLOAT": M.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
    "HOME_POSITION": M.MAVLINK_MSG_ID_HOME_POSITION,
    "TRAJECTORY_REPRESENTATION_WAYPOINTS": M.MAVLINK_MSG_ID_TRAJECTORY_REPRESENTATION_WAYPOINTS,
    "AIS_VESSEL": M.MAVLINK_MSG_ID_AIS_VESSEL,
}
MAX_AIS_FORWARDED = 50
"""vessels forwarded each AIS_VESSEL interval (the nearest): 25 messages a second at most at the default rate"""
STREAMS = {
    M.MAV_DATA_STREAM_EXTENDED_STATUS: ("SYS_STATUS", "GPS_RAW_INT", "MISSION_CURRENT", "NAV_CONTROLLER_OUTPUT"),
    M.MAV_DATA_STREAM_POSITION: ("GLOBAL_POSITION_INT",),
    M.MAV_DATA_STREAM_EXTRA1: ("ATTITUDE",),
    M.MAV_DATA_STREAM_EXTRA2: ("VFR_HUD",),
    M.MAV_DATA_STREAM_EXTRA3: ("WIND", "WIND_COV", "BATTERY_STATUS"),
}
"""REQUEST_DATA_STREAM's streams, as ArduPilot Rover fills them (GCS_Mavlink.cpp: EXTENDED_STATUS, POSITION,
EXTRA1, EXTRA2, EXTRA3); the other messages keep their own rates"""
assert all(name in DEFAULT_INTERVALS_S for members in STREAMS.values() for name in members)
assert DEFAULT_INTERVALS_S.keys() == MESSAGE_IDS.keys()
_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_GPS
    | M.MAV_SYS_STATUS_SENSOR_3D_GYRO
    | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_AHRS
)


def heartbeat(link: mavlink.MAVLink, state: VehicleState) -> mavlink.MAVLink_message:
    base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if state.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    if state.mode in (Mode.AUTO, Mode.RTL, Mode.GUIDED, Mode.LOITER):
        base |= M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
    # CRITICAL in any failsafe, the ground-station loss included (docs/protocol.md).
    in_failsafe = state.failsafe is not None or state.gcs_lost
    status = M.MAV_STATE_CRITICAL if in_failsafe else (M.MAV_STATE_ACTIVE if state.armed else M.MAV_STATE_STANDBY)
    return link.heartbeat_encode(VEHICLE_TYPE, AUTOPILOT_TYPE, base, int(state.mode), status)


_UNKNOWN_U16 = 65535
_UNKNOWN_SATELLITES = 255


def gps_raw_int(link: mavlink.MAVLink, state: VehicleState) -> mavlink.MAVLink_message:
    """The receiver's last fix as the GPS reports it (QGroundControl's GPS status, MAVSDK's gps_info and
    raw_gps read it): NO_FIX before the first fix and while the GPS failsafe holds, with the unknowns as
    MAVLink spells them (eph, epv, vel, cog 65535; satellites 255)."""
    fix = state.estimate.last_fix
    if fix is None or state.failsafe == "GPS lost" or int(fix.fix_type) < M.GPS_FIX_TYPE_2D_FIX:
        time_usec = 0 if fix is None else fix.time_usec
        return link.gps_raw_int_encode(
            time_usec,
            M.GPS_FIX_TYPE_NO_FIX,
            0,
            0,
            0,
            _UNKNOWN_U16,
            _UNKNOWN_U16,
            _UNKNOWN_U16,
            _UNKNOWN_U16,
            _UNKNOWN_SATELLITES,
        )
    # Over the simulator link the fix comes in integer units, so every field is finite and in range; a value
    # that is not (a fix made some other way) is sent as unknown, never raised: this runs on the process's timer.
    return link.gps_raw_int_encode(
        fix.time_usec,
        int(fix.fix_type),
        _scaled(fix.lat_deg, 1e7, 2**31 - 1, 0),
        _scaled(fix.lon_deg, 1e7, 2**31 - 1, 0),
        _scaled(fix.alt_m, 1000, 2**31 - 1, 0),
        _scaled(fix.hdop, 100, _UNKNOWN_U16 - 1, _UNKNOWN_U16, low=0),
        _scaled(fix.vdop, 100, _UNKNOWN_U16 - 1, _UNKNOWN_U16, low=0),
        _scaled(fix.ground_speed_m_s, 100, _UNKNOWN_U16 - 1, _UNKNOWN_U16, low=0),
        _scaled(math.degrees(math.atan2(fix.east_m_s, fix.north_m_s)) % 360.0, 100, 35999, _UNKNOWN_U16, low=0),
        min(max(int(fix.satellites), 0), _UNKNOWN_SATELLITES - 1),
    )


def _scaled(value: float, scale: float, high: int, unknown: int, *, low: int | None = None) -> int:
    """round(value * scale) within [low (default -high), high]; `unknown` when it is not finite."""
    return bounded_int(value * scale, -high if low is None else low, high, unknown)


def _time_ms(state: VehicleState) -> int:
    return int(round((state.last_frame_s or 0.0) * 1000)) & 0xFFFFFFFF


def build(
    name: str, link: mavlink.MAVLink, state: VehicleState, out: StepOutput | None, params: ParameterTable | None = None
) -> list:
    """The messages `name` stands for, from the vehicle state (none when there is nothing to say yet). params:
    the vehicle's, for SYS_STATUS's pre-arm bit (without them the bit is not reported)."""
    e = state.estimate
    if name == "HEARTBEAT":
        return [heartbeat(link, state)]
    if name == "SYS_STATUS":
        present = _SENSORS | (M.MAV_SYS_STATUS_GEOFENCE if not state.fence.empty else 0)
        health = present | M.MAV_SYS_STATUS_GEOFENCE  # ground stations read a clear geofence bit as a breach
        if params is not None:
            # As ArduPilot: present and enabled always, healthy while the pre-arm checks pass (armed: they
            # passed). MAVSDK's health.is_armable and QGroundControl's "Ready To Fly" read it.
            present |= M.MAV_SYS_STATUS_PREARM_CHECK
            if state.armed or not prearm_failures(state, params):
                health |= M.MAV_SYS_STATUS_PREARM_CHECK
        if state.failsafe:
            health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
        if state.fence_breach:
            health &= ~M.MAV_SYS_STATUS_GEOFENCE
        voltage_mv, current_ca, remaining_pct = 65535, -1, -1  # MAVLink's unknowns: no battery monitor heard
        if (battery := e.battery) is not None:
            present |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            if not battery.remaining <= BATTERY_CRITICAL:  # unhealthy once CRITICAL (NaN: not known, so not)
                health |= M.MAV_SYS_STATUS_SENSOR_BATTERY
            voltage_mv = _scaled(battery.voltage_v, 1000, 65534, 65535, low=0)
            current_ca = _scaled(battery.current_a, 100, 32767, -1, low=-1)
            remaining_pct = _scaled(battery.remaining, 100, 100, -1, low=0)
        return [
            link.sys_status_encode(present, present, health, 0, voltage_mv, current_ca, remaining_pct, 0, 0, 0, 0, 0, 0)
        ]
    if name == "BATTERY_STATUS":
        return [] if e.battery is None else [encode_battery(link, e.battery)]
    if name == "GPS_RAW_INT":
        return [gps_raw_int(link, state)]
    if name == "GLOBAL_POSITION_INT":
        fix = e.last_fix
        if fix is None:
            return []
        vn, ve, vd = velocity_ned_from_enu(*e.velocity_xy_m_s, 0.0)
        heading_cdeg = int(round(math.degrees(compass_rad(yaw_ned_from_enu(e.yaw_rad))) * 100)) % 36000
        return [
            link.global_position_int_encode(
                _time_ms(state),
                int(round(fix.lat_deg * 1e7)),
                int(round(fix.lon_deg * 1e7)),
                int(round(fix.alt_m * 1000)),
                0,
                int(round(vn * 100)),
                int(round(ve * 100)),
                int(round(vd * 100)),
                heading_cdeg,
            )
        ]
    if name == "ATTITUDE":
        roll, pitch, yaw = attitude_frd_from_flu(e.roll_rad, e.pitch_rad, e.yaw_rad)
        return [link.attitude_encode(_time_ms(state), roll, pitch, yaw, 0.0, 0.0, -e.yaw_rate_rad_s)]
    if name == "VFR_HUD":
        heading = int(round(math.degrees(compass_rad(yaw_ned_from_enu(e.yaw_rad))))) % 360
        # throttle: the sail's drive in per cent of the sail law's trim (below 100 only under a speed cap), as
        # a sailboat's throttle is its sheet in ArduPilot
        power = min(max(int(round(state.sail_power * 100)), 0), 100)
        return [link.vfr_hud_encode(e.speed_m_s, e.speed_m_s, heading, power, 0.0, 0.0)]
    if name == "NAV_CONTROLLER_OUTPUT":
        if state.course_ref_rad is None or out is None:
            return []
        nav = int(round(math.degrees(compass_rad(yaw_ned_from_enu(state.course_ref_rad))))) % 360
        target = int(round(math.degrees(compass_rad(yaw_ned_from_enu(out.bearing_rad))))) % 360
        if nav > 180:
            nav -= 360
        if target > 180:
            target -= 360
        return [
            link.nav_controller_output_encode(
                0.0, 0.0, nav, target, min(int(out.distance_m), 65535), 0.0, 0.0, out.cross_track_m
            )
        ]
    if name == "MISSION_CURRENT":
        total = max(0, len(state.mission) - 1)
        if not state.mission:
            mission_state = M.MISSION_STATE_NO_MISSION
        elif state.mission_complete:
            mission_state = M.MISSION_STATE_COMPLETE
        elif state.mode == Mode.AUTO and state.armed:
            mission_state = M.MISSION_STATE_ACTIVE
        else:
            started = state.current_seq > first_sailed_seq(state.mission)
            mission_state = M.MISSION_STATE_PAUSED if started else M.MISSION_STATE_NOT_STARTED
        return [
            link.mission_current_encode(state.current_seq, total, mission_state, 1 if state.mode == Mode.AUTO else 2)
        ]
    if name == "WIND":
        if e.true_wind_xy_m_s is None:
            return []
        speed, from_ned = wind_from_compass(e.true_wind_xy_m_s)
        return [link.wind_encode(math.degrees(from_ned), speed, 0.0)]
    if name == "NAMED_VALUE_FLOAT":
        ms = _time_ms(state)
        cap = link.named_value_float_encode(ms, SPEED_CAP_NAME.encode(), state.speed_cap_m_s or NO_SPEED_CAP)
        if e.wind_time_s is None:
            return [cap]
        return [
            link.named_value_float_encode(ms, AWA_NAME.encode(), awa_cw_from_model(e.apparent_wind_angle_rad)),
            link.named_value_float_encode(ms, AWS_NAME.encode(), e.apparent_wind_speed_m_s),
            cap,
        ]
    if name == "WIND_COV":
        if e.true_wind_xy_m_s is None:
            return []
        east, north = e.true_wind_xy_m_s
        time_us = int(round((state.last_frame_s or 0.0) * 1e6))
        # the air's velocity (where it blows toward), NED; the variability and the height unknown (NaN, MAVLink's
        # unknown), the accuracy unknown (0)
        return [link.wind_cov_encode(time_us, north, east, 0.0, math.nan, math.nan, math.nan, 0.0, 0.0)]
    if name == "EXTENDED_SYS_STATE":
        # Disarmed the boat lies idle, "on ground"; armed it is under way, "in air", as QGroundControl already
        # reads an armed ArduPilot vehicle whose heartbeat says ACTIVE. (ArduPilot Rover says UNDEFINED.)
        landed = M.MAV_LANDED_STATE_IN_AIR if state.armed else M.MAV_LANDED_STATE_ON_GROUND
        return [link.extended_sys_state_encode(M.MAV_VTOL_STATE_UNDEFINED, landed)]
    if name == "HOME_POSITION":
        return [home_position(link, state)] if e.origin is not None else []
    if name == "TRAJECTORY_REPRESENTATION_WAYPOINTS":
        return [trajectory] if (trajectory := plan_waypoints(link, state)) is not None else []
    if name == "AIS_VESSEL":
        return ais_vessels(link, state)
    raise KeyError(name)


def ais_vessels(link: mavlink.MAVLink, state: VehicleState) -> list:
    """Each tracked vessel's last report as heard, its age (tslc) counted to now: the nearest first."""
    now = state.last_frame_s or 0.0
    own = state.estimate.position_xy_m
    targets = sorted(state.traffic.targets, key=lambda t: math.dist(t.position_at(now), own))[:MAX_AIS_FORWARDED]
    return [
        encode_ais_vessel(link, dataclasses.replace(t.report, age_s=max(0.0, now - t.heard_s)))
        for t in targets
        if t.report is not None
    ]


CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
)
"""what the vehicle offers (no FTP, no rally points; integer parameters C-cast into the float, as ArduPilot)"""


def autopilot_version(link: mavlink.MAVLink, *, version: str) -> mavlink.MAVLink_message:
    """AUTOPILOT_VERSION: the capabilities (QGroundControl picks the mission and fence protocols by them) and
    the package version as (major, minor, patch, FIRMWARE_VERSION_TYPE) bytes."""
    parts = [int(p) if p.isdigit() else 0 for p in [*version.split("."), "0", "0", "0"][:3]]
    encoded = (min(parts[0], 255) << 24) | (min(parts[1], 255) << 16) | (min(parts[2], 255) << 8)
    encoded |= M.FIRMWARE_VERSION_TYPE_DEV if parts[0] == 0 else M.FIRMWARE_VERSION_TYPE_OFFICIAL
    return link.autopilot_version_encode(CAPABILITIES, encoded, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0)


MODES_OFFERED = (
    (Mode.HOLD, M.MAV_STANDARD_MODE_NON_STANDARD),
    (Mode.LOITER, M.MAV_STANDARD_MODE_POSITION_HOLD),
    (Mode.AUTO, M.MAV_STANDARD_MODE_MISSION),
    (Mode.RTL, M.MAV_STANDARD_MODE_SAFE_RECOVERY),
    (Mode.GUIDED, M.MAV_STANDARD_MODE_NON_STANDARD),
)
"""AVAILABLE_MODES, in index order from 1: the modes the vehicle takes, each with the MAVLink standard mode it
is (HOLD eases the sail and drifts, no standard mode; LOITER holds the boat near a point; RTL returns home)"""
assert {mode for mode, _ in MODES_OFFERED} == set(Mode)


def available_mode(index: int) -> mavlink.MAVLink_message:
    """AVAILABLE_MODES for the mode at `index` (1 to len(MODES_OFFERED)): QGroundControl lists these modes
    instead of every ArduPilot Rover mode when the vehicle answers."""
    mode, standard = MODES_OFFERED[index - 1]
    return AvailableModesMessage(len(MODES_OFFERED), index, standard, int(mode), 0, mode.name.encode())


MAVLINK_VERSION = 200
"""PROTOCOL_VERSION's version: MAVLink 2 (x 100), the only version the vehicle sends"""


def protocol_version() -> mavlink.MAVLink_message:
    """PROTOCOL_VERSION: MAVLink 2 only (every frame is MAVLink 2; signing needs it). The hashes of the
    definitions and of the library are not known here: zeros, as MAVLink allows for 'unknown'."""
    return ProtocolVersionMessage(MAVLINK_VERSION, MAVLINK_VERSION, MAVLINK_VERSION, [0] * 8, [0] * 8)


def flight_information(link: mavlink.MAVLink, state: VehicleState) -> mavlink.MAVLink_message:
    """FLIGHT_INFORMATION: time_boot_ms the sensor time; the arming and take-off times in UTC are 0
    (MAVLink's unknown: the simulated GPS has no UTC time); flight_uuid the number of arms since start-up."""
    return link.flight_information_encode(_time_ms(state), 0, 0, state.flights)


PLAN_POINTS = 5
"""TRAJECTORY_REPRESENTATION_WAYPOINTS holds five points"""
_CORNER_RAD = math.radians(2.0)


def plan_corners(plan: Plan, elapsed_s: float, *, points: int = PLAN_POINTS) -> list[int]:
    """Indices into plan.xy_m of what one message can carry: where the boat is on the plan now, then each
    corner (a course change: a tack, a turn round an obstacle) ahead, then the plan's end. A plan sails
    straight between its corners, so up to three corners it is carried exactly; with more, the nearest
    ones are kept and the rest (and then the end) is lost until the next message."""
    steps = len(plan.course_rad)
    now = int(np.clip(np.searchsorted(plan.t_s, elapsed_s, side="right") - 1, 0, steps - 1))
    turns = np.abs(np.remainder(np.diff(plan.course_rad) + math.pi, 2 * math.pi) - math.pi)
    corners = [int(k) + 1 for k in np.flatnonzero(turns > _CORNER_RAD) if k + 1 > now]
    return [now, *corners, steps][:points]


def plan_waypoints(link: mavlink.MAVLink, state: VehicleState) -> mavlink.MAVLink_message | None:
    """The plan being flown as TRAJECTORY_REPRESENTATION_WAYPOINTS (as PX4 sends its avoidance path):
    positions and velocities in the local NED frame of the origin (see HOME_POSITION x, y for home in
    it), pos_yaw the course leaving each point (compass rad), command NAV_WAYPOINT, time_usec the plan's
    start in sensor time; unused slots NaN with command UINT16_MAX. None when no plan flies."""
    plan, now_s = state.plan, state.last_frame_s
    if plan is None or now_s is None or not 0 <= now_s - state.plan_t_s <= plan.t_s[-1]:
        return None
    chosen = plan_corners(plan, now_s - state.plan_t_s)
    nan = [math.nan] * PLAN_POINTS
    north, east, vel_north, vel_east, yaw = list(nan), list(nan), list(nan), list(nan), list(nan)
    for slot, index in enumerate(chosen):
        leg = min(index, len(plan.course_rad) - 1)
        dt = float(plan.t_s[leg + 1] - plan.t_s[leg])
        step_east, step_north = plan.xy_m[leg + 1] - plan.xy_m[leg]
        east[slot], north[slot] = float(plan.xy_m[index][0]), float(plan.xy_m[index][1])
        vel_east[slot], vel_north[slot] = (float(step_east / dt), float(step_north / dt)) if dt > 0 else (0.0, 0.0)
        yaw[slot] = compass_rad(yaw_ned_from_enu(float(plan.course_rad[leg])))
    zeros = [0.0 if slot < len(chosen) else math.nan for slot in range(PLAN_POINTS)]
    commands = [M.MAV_CMD_NAV_WAYPOINT if slot < len(chosen) else 65535 for slot in range(PLAN_POINTS)]
    return link.trajectory_representation_waypoints_encode(
        int(round(state.plan_t_s * 1e6)),
        len(chosen),
        north,
        east,
        zeros,
        vel_north,
        vel_east,
        zeros,
        nan,
        nan,
        nan,
        yaw,
        nan,
        commands,
    )


def home_position(link: mavlink.MAVLink, state: VehicleState) -> mavlink.MAVLink_message:
    """HOME_POSITION: where the boat was armed (RTL's point), before arming the first GPS fix (the local
    origin). x, y, z: home in the local NED frame of that origin, m."""
    origin = state.estimate.origin
    assert origin is not None
    east, north = state.home_xy or (0.0, 0.0)
    lat, lon, alt = origin.to_geodetic(east, north, 0.0)
    return link.home_position_encode(
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        int(round(alt * 1000)),
        north,
        east,
        0.0,
        [1.0, 0.0, 0.0, 0.0],
        0.0,
        0.0,
        0.0,
        int(round((state.last_frame_s or 0.0) * 1e6)),
    )


def plan_report(link: mavlink.MAVLink, plan: Plan, *, t_s: float, first_of_leg: bool) -> mavlink.MAVLink_message:
    """Each finished re-plan, for evaluation tools (sailcommon.gcslink.PlanReport)."""
    return encode_plan_report(
        link, PlanReport(t_s=t_s, solve_ms=plan.solve_s * 1e3, first_of_leg=first_of_leg, success=plan.success)
    )
