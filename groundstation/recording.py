"""`groundstation watch --rerun SINK`: the same map and plots as the vehicle's own recording
(`sailcommon.recording`), drawn from what any MAVLink vehicle reports. Metres are from the vehicle's
home (HOME_POSITION); the timeline is the vehicle's boot time (GLOBAL_POSITION_INT.time_boot_ms),
which for our vehicle is the sensor time, so its recording and this one line up."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from groundstation.client import GroundStation
from groundstation.status import Status
from sailcommon.frames import LocalFrame, wind_vector_from_compass
from sailcommon.gcslink import FENCE_CIRCLE_COMMANDS, FENCE_POLYGON_COMMANDS, MissionItem, sailed_items
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.recording import Recorder

__all__ = ["GroundStationRecording"]


class GroundStationRecording:
    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._last_time_ms: int | None = None
        self._last_plan: tuple[tuple[float, float], ...] | None = None
        self._previous_plan: np.ndarray | None = None

    def plans(
        self, *, mission: list[MissionItem], fence: list[MissionItem], home: LocalFrame, default_radius_m: float
    ) -> None:
        """The mission and fence as downloaded, placed around home (static)."""
        waypoints = []
        for item in sailed_items(mission):
            if item.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_UNLIM):
                x, y, _ = home.to_local(item.lat_deg, item.lon_deg, 0.0)
                radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else default_radius_m
                waypoints.append((x, y, radius))
        self.recorder.mission(waypoints)
        circles, polygons = [], []
        index = 0
        while index < len(fence):
            item = fence[index]
            if item.command in FENCE_CIRCLE_COMMANDS:
                x, y, _ = home.to_local(item.lat_deg, item.lon_deg, 0.0)
                circles.append((x, y, item.param1, item.command == M.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION))
            elif item.command in FENCE_POLYGON_COMMANDS and math.isfinite(item.param1) and item.param1 >= 3:
                run = fence[index : index + int(item.param1)]
                vertices = [home.to_local(v.lat_deg, v.lon_deg, 0.0)[:2] for v in run]
                polygons.append((vertices, item.command == M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION))
                index += len(run)
                continue
            index += 1
        self.recorder.fence(circles=circles, polygons=polygons)

    def update(self, gcs: GroundStation, status: Status) -> None:
        """One sample per new GLOBAL_POSITION_INT (the vehicle's position report)."""
        position: Any = gcs.last.get("GLOBAL_POSITION_INT")
        if position is None or status.x_m is None or status.y_m is None or status.heading_deg is None:
            return
        time_ms = int(position.time_boot_ms)
        if time_ms == self._last_time_ms:
            return
        self._last_time_ms = time_ms
        t_s = time_ms * 1e-3
        true_wind = None
        if status.true_wind_speed_m_s is not None and status.true_wind_from_deg is not None:
            true_wind = wind_vector_from_compass(status.true_wind_speed_m_s, math.radians(status.true_wind_from_deg))
        apparent = None
        if status.apparent_wind_speed_m_s is not None and status.apparent_wind_angle_deg is not None:
            from_rad = math.radians(status.heading_deg + status.apparent_wind_angle_deg)
            apparent = wind_vector_from_compass(status.apparent_wind_speed_m_s, from_rad)
        yaw_enu = math.pi / 2 - math.radians(status.heading_deg)
        self.recorder.sample(
            t_s,
            x_m=status.x_m,
            y_m=status.y_m,
            yaw_rad=yaw_enu,
            true_wind_xy_m_s=true_wind,
            apparent_wind_xy_m_s=apparent,
            series={
                "heading_deg": status.heading_deg,
                "course_over_ground_deg": status.course_deg,
                "speed_m_s": status.speed_m_s,
                "heel_deg": status.heel_deg,
                "cross_track_m": status.cross_track_m,
                "true_wind_speed_m_s": status.true_wind_speed_m_s,
                "true_wind_from_deg": status.true_wind_from_deg,
            },
        )
        # The first point is where the boat is on the plan: a new plan is new corners.
        if status.plan_xy_m and status.plan_xy_m[1:] != (self._last_plan or ())[1:]:
            plan = np.array(status.plan_xy_m)
            self.recorder.plan(t_s, plan, previous=self._previous_plan)
            self._last_plan, self._previous_plan = status.plan_xy_m, plan

    def text(self, gcs: GroundStation, text: str, *, warning: bool) -> None:
        position: Any = gcs.last.get("GLOBAL_POSITION_INT")
        self.recorder.text(
            position.time_boot_ms * 1e-3 if position is not None else 0.0, text, level="WARN" if warning else "INFO"
        )

    def close(self) -> None:
        self.recorder.close()
