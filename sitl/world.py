"""The simulated world as a pure transition: boat, wind, sea, sensor errors, clock.

`advance(world, ...)` moves everything one frame period on under held
actuator angles; `sense(world, ...)` says what the sensors report at the
world's time. Time is an integer count of microseconds, so frame times are
exact and match the time stamps on the wire.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from sailcommon import state as S
from sailcommon.frames import LocalFrame
from sailcommon.simlink import ApparentWind, Attitude, BatteryReading, GpsFix
from sitl.environment import GustState, WindParams, step_gusts, true_wind_xy
from sitl.model import CALM_WATER, BoatModel, Wave
from sitl.power import PowerParams, battery_reading, drain_ah, load_w
from sitl.sensors import (
    GpsError,
    SensorParams,
    measure_attitude,
    measure_gps,
    measure_wind,
    step_gps_error,
)

__all__ = ["WorldState", "Readings", "initial_world", "advance", "sense"]

DEFAULT_POWER = PowerParams()


@dataclasses.dataclass(frozen=True, slots=True)
class WorldState:
    time_us: int
    boat: np.ndarray
    boom_side: int | None
    next_step_s: float | None
    gusts: GustState
    gps_error: GpsError
    frame_index: int
    battery_used_ah: float = 0.0
    """charge drawn from the battery so far (sitl.power)"""
    load_w: float = 0.0
    """the mean power drawn over the last frame"""

    @property
    def time_s(self) -> float:
        return self.time_us * 1e-6


@dataclasses.dataclass(frozen=True, slots=True)
class Readings:
    attitude: Attitude
    gps: GpsFix | None
    wind: ApparentWind | None
    wind_xy_m_s: tuple[float, float]
    """the true wind at the boat (truth only, never sent to the autopilot's link)"""
    battery: BatteryReading | None = None


def initial_world(*, boat_state: np.ndarray) -> WorldState:
    return WorldState(
        time_us=0,
        boat=np.asarray(boat_state, dtype=float).copy(),
        boom_side=None,
        next_step_s=None,
        gusts=GustState(),
        gps_error=GpsError(),
        frame_index=0,
    )


def advance(
    world: WorldState,
    *,
    model: BoatModel,
    wind: WindParams,
    wave: Wave = CALM_WATER,
    sensors: SensorParams,
    rudder_rad: float,
    sail_rad: float,
    normals: np.ndarray,
    moored: bool = False,
    power: PowerParams = DEFAULT_POWER,
) -> WorldState:
    """One frame period on. normals: the frame's standard-normal draws (sitl.sensors.NORMALS_PER_FRAME).
    moored: the boat is held in its state (at the start, before the run begins) while wind, gusts and
    sensor errors go on."""
    dt_us = sensors.frame_period_us
    dt_s = dt_us * 1e-6
    t_s = world.time_s
    boat, boom_side, next_step_s = world.boat, world.boom_side, world.next_step_s
    if not moored:
        result = model.advance(
            t_s,
            world.boat,
            dt_s,
            rudder_ref_rad=rudder_rad,
            sail_ref_rad=sail_rad,
            wind_xy_m_s=true_wind_xy(wind, world.gusts, t_s),
            wave=wave,
            boom_side=world.boom_side,
            first_step_s=world.next_step_s,
        )
        boat, boom_side, next_step_s = result.state, result.boom_side, result.next_step_s
    load = load_w(
        rudder_step_rad=float(boat[S.RUDDER] - world.boat[S.RUDDER]),
        sheet_step_rad=float(boat[S.SAIL] - world.boat[S.SAIL]),
        dt_s=dt_s,
        params=power,
    )
    return WorldState(
        time_us=world.time_us + dt_us,
        boat=boat,
        boom_side=boom_side,
        next_step_s=next_step_s,
        gusts=step_gusts(world.gusts, wind, dt_s=dt_s, normal_speed=normals[0], normal_direction=normals[1]),
        gps_error=step_gps_error(world.gps_error, sensors, dt_s=dt_s, normals=normals[2:4]),
        frame_index=world.frame_index + 1,
        battery_used_ah=drain_ah(world.battery_used_ah, load, dt_s=dt_s, params=power),
        load_w=load,
    )


def sense(
    world: WorldState,
    *,
    wind: WindParams,
    sensors: SensorParams,
    frame: LocalFrame,
    normals: np.ndarray,
    power: PowerParams = DEFAULT_POWER,
) -> Readings:
    """The sensors due in this frame: the AHRS always, GPS, wind and the battery monitor at their rates."""
    index = world.frame_index
    gps = wind_reading = battery = None
    if index % sensors.every_frames(power.report_rate_hz) == 0:
        battery = battery_reading(world.battery_used_ah, world.load_w or power.hotel_w, params=power)
    if index % sensors.every_frames(sensors.gps_rate_hz) == 0:
        gps = measure_gps(
            world.boat,
            time_usec=world.time_us,
            error=world.gps_error,
            frame=frame,
            params=sensors,
            normals=normals[4:7],
        )
    wind_xy = true_wind_xy(wind, world.gusts, world.time_s)
    if index % sensors.every_frames(sensors.wind_rate_hz) == 0:
        wind_reading = measure_wind(
            world.boat, time_usec=world.time_us, wind_xy_m_s=wind_xy, params=sensors, normals=normals[13:15]
        )
    attitude = measure_attitude(world.boat, time_usec=world.time_us, params=sensors, normals=normals[7:13])
    return Readings(attitude=attitude, gps=gps, wind=wind_reading, wind_xy_m_s=wind_xy, battery=battery)
