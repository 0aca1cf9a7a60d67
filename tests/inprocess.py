"""The vehicle core and the simulated world in one process: no sockets, sensor
time only. The same pieces as `sitl` + `autopilot --udp`, minus MAVLink."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.control.heading import design_heading_gains
from autopilot.core import (
    Mode,
    SensorFrame,
    VehicleState,
    previous_plan,
    request_arm,
    request_mode,
    set_fence,
    set_mission,
    set_plan,
    step,
)
from autopilot.mission import Fence, MissionItem, Polygon
from autopilot.params import ParameterTable
from autopilot.planner.paper import PaperPlanner
from autopilot.planner.polar_planner import PolarPlanner
from autopilot.polar import reference_polar
from sailcommon.frames import LocalFrame, yaw_enu_from_ned
from sailcommon.mavlink_setup import mavlink
from sitl.environment import WindParams
from sitl.model import BoatModel, Wave
from sitl.sensors import NORMALS_PER_FRAME, SensorParams
from sitl.world import advance, initial_world, sense

HOME = LocalFrame(47.2667, 8.6667, 0.0)


def waypoint(seq: int, east_m: float, north_m: float, **params) -> MissionItem:
    lat, lon, _ = HOME.to_geodetic(east_m, north_m, 0.0)
    return MissionItem(
        seq=seq,
        frame=mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        command=mavlink.MAV_CMD_NAV_WAYPOINT,
        x=int(round(lat * 1e7)),
        y=int(round(lon * 1e7)),
        **params,
    )


def polygon(corners_east_north_m, *, inclusion: bool) -> Polygon:
    return Polygon(tuple(HOME.to_geodetic(e, n, 0.0)[:2] for e, n in corners_east_north_m), inclusion)


def mission_through(points: list[tuple[float, float]]) -> tuple[MissionItem, ...]:
    return (waypoint(0, 0.0, 0.0), *(waypoint(i + 1, e, n) for i, (e, n) in enumerate(points)))


@dataclasses.dataclass
class Run:
    reached: list[tuple[float, int]]
    events: list[tuple[float, str]]
    track: np.ndarray
    vehicle: VehicleState
    time_s: float


def sail_mission(
    model: BoatModel,
    *,
    points,
    wind_speed_m_s=5.0,
    wind_toward_deg=-135.0,
    duration_s=900.0,
    seed=1,
    noise=1.0,
    heading_compass_deg=90.0,
    params: ParameterTable | None = None,
    wave: Wave = Wave(),
    fence: Fence | None = None,
) -> Run:
    params = params or ParameterTable()
    gains = design_heading_gains(model.params, params.control)
    planner = _planner(int(params.vehicle.nav_planner))
    wind = WindParams(speed_m_s=wind_speed_m_s, toward_rad=math.radians(wind_toward_deg))
    sensors = SensorParams().scaled(noise)
    rng = np.random.default_rng(seed)
    boat = np.zeros(14)
    boat[5] = yaw_enu_from_ned(math.radians(heading_compass_deg))
    world = initial_world(boat_state=boat)
    vehicle = set_mission(VehicleState(), mission_through(points))
    if fence is not None:
        vehicle = set_fence(vehicle, fence)
    rudder = 0.0
    sail = math.pi / 2
    reached, events, track = [], [], []
    armed = False
    target_seq = len(points)
    while world.time_s < duration_s:
        normals = rng.standard_normal(NORMALS_PER_FRAME)
        readings = sense(world, wind=wind, sensors=sensors, frame=HOME, normals=normals)
        frame = SensorFrame(attitude=readings.attitude, gps=readings.gps, wind=readings.wind)
        vehicle, out = step(vehicle, frame, params=params, gains=gains, boat=model.params)
        if out.plan_request is not None and planner is not None:
            previous = previous_plan(vehicle, out.plan_request.goal_xy_m)
            plan = planner.plan(out.plan_request, t_s=world.time_s, previous=previous)
            vehicle, plan_events = set_plan(vehicle, plan, t_s=world.time_s, target_xy=out.plan_request.goal_xy_m)
            events.extend((world.time_s, e.text) for e in plan_events)
        if not armed and world.time_s >= 1.0:
            vehicle, _, _ = request_mode(vehicle, Mode.AUTO, params)
            vehicle, result, text = request_arm(vehicle, arm=True, force=False, params=params)
            assert result == mavlink.MAV_RESULT_ACCEPTED, text
            armed = True
        rudder, sail = out.rudder_rad, out.sail_rad
        reached.extend((world.time_s, seq) for seq in out.reached_seq)
        events.extend((world.time_s, e.text) for e in out.events)
        track.append(world.boat[:2].copy())
        if any(seq == target_seq for _, seq in reached):
            break
        world = advance(
            world,
            model=model,
            wind=wind,
            wave=wave,
            sensors=sensors,
            rudder_rad=max(-model.params.rudder_max_angle_rad, min(model.params.rudder_max_angle_rad, rudder)),
            sail_rad=max(0.0, min(model.params.sail_max_angle_rad, sail)),
            normals=normals,
        )
    return Run(reached=reached, events=events, track=np.array(track), vehicle=vehicle, time_s=world.time_s)


_PLANNERS: dict[int, object] = {}


def _planner(kind: int):
    """Planners are built once per test session (their solvers take a moment)."""
    if kind == 0:
        return None
    if kind not in _PLANNERS:
        _PLANNERS[kind] = PaperPlanner() if kind == 1 else PolarPlanner(reference_polar())
    return _PLANNERS[kind]
