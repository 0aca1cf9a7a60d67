"""The vehicle's side of a Rerun recording (`autopilot --rerun SINK`): what of its state goes where
in the shared layout (`sailcommon.recording`). Called by the process once per sensor frame, per
plan and per STATUSTEXT; it reads only the state it is given."""

from __future__ import annotations

import math
from typing import Any

from autopilot.core import StepOutput, VehicleState
from autopilot.mission import POSITIONLESS_COMMANDS
from autopilot.params import ParameterTable
from autopilot.planner.problem import Plan
from sailcommon.frames import compass_rad, wind_from_compass, yaw_ned_from_enu
from sailcommon.gcslink import sailed_items
from sailcommon.recording import Recorder

__all__ = ["VehicleRecording", "RECORDING_APPLICATION_ID"]

RECORDING_APPLICATION_ID = "sailsitl"
"""one application for every recording of a run: the vehicle's, the simulator truth's, the ground station's"""


def _compass_deg(angle_enu_rad: float | None) -> float | None:
    return None if angle_enu_rad is None else math.degrees(compass_rad(yaw_ned_from_enu(angle_enu_rad)))


class VehicleRecording:
    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._logged_plans: tuple[Any, Any] | None = None
        self._last_plan: Plan | None = None
        self._traffic_logged_s = -math.inf

    def frame(self, state: VehicleState, output: StepOutput | None, params: ParameterTable) -> None:
        e, t = state.estimate, state.last_frame_s
        if t is None or e.origin is None:
            return  # no position yet: nothing to draw
        if self._logged_plans != (state.mission, state.fence_local):
            self._log_plans(state, params)
        x, y = e.position_xy_m
        true_wind = e.true_wind_xy_m_s
        apparent = None
        if e.wind_time_s is not None and math.isfinite(e.apparent_wind_angle_rad):
            toward = e.yaw_rad + e.apparent_wind_angle_rad + math.pi  # it comes from yaw + AWA (from port +)
            apparent = (e.apparent_wind_speed_m_s * math.cos(toward), e.apparent_wind_speed_m_s * math.sin(toward))
        vx, vy = e.velocity_xy_m_s
        tws, twd = wind_from_compass(true_wind) if true_wind is not None else (None, None)
        series = {
            "heading_deg": _compass_deg(e.yaw_rad),
            "heading_ref_deg": _compass_deg(state.course_ref_rad),
            "course_over_ground_deg": _compass_deg(math.atan2(vy, vx)) if math.hypot(vx, vy) > 0.05 else None,
            "rudder_deg": math.degrees(output.rudder_rad) if output else None,
            "sail_deg": math.degrees(output.sail_rad) if output else None,
            "speed_m_s": e.speed_m_s,
            "heel_deg": math.degrees(e.roll_rad),
            "cross_track_m": output.cross_track_m if output and state.course_ref_rad is not None else None,
            "true_wind_speed_m_s": tws,
            "true_wind_from_deg": math.degrees(twd) if twd is not None else None,
        }
        self.recorder.sample(
            t, x_m=x, y_m=y, yaw_rad=e.yaw_rad, series=series, true_wind_xy_m_s=true_wind, apparent_wind_xy_m_s=apparent
        )
        if (state.traffic.targets or self._traffic_logged_s > -math.inf) and t - self._traffic_logged_s >= 1.0:
            parts = {encounter.mmsi: encounter.role.value for encounter in state.encounters}
            self.recorder.traffic(
                t,
                [
                    (target.mmsi, *target.position_at(t), *target.velocity_xy_m_s, parts.get(target.mmsi, ""))
                    for target in state.traffic.targets
                ],
            )
            self._traffic_logged_s = t

    def plan(self, t_s: float, plan: Plan) -> None:
        self.recorder.plan(t_s, plan.xy_m, previous=self._last_plan.xy_m if self._last_plan is not None else None)
        self.recorder.sample_value(t_s, "planner_solve_ms", plan.solve_s * 1e3)
        if not plan.success:
            self.recorder.text(t_s, f"Planner: {plan.status}", level="WARN")
        self._last_plan = plan

    def text(self, t_s: float | None, text: str, *, warning: bool) -> None:
        self.recorder.text(t_s or 0.0, text, level="WARN" if warning else "INFO")

    def close(self) -> None:
        self.recorder.close()

    def _log_plans(self, state: VehicleState, params: ParameterTable) -> None:
        origin = state.estimate.origin
        assert origin is not None
        waypoints = []
        for item in sailed_items(state.mission):
            if item.command in POSITIONLESS_COMMANDS:
                continue
            x, y, _ = origin.to_local(item.lat_deg, item.lon_deg, 0.0)
            radius = item.param2 if math.isfinite(item.param2) and item.param2 > 0 else params.vehicle.nav_acceptance_m
            waypoints.append((x, y, radius))
        self.recorder.mission(waypoints)
        fence = state.fence_local
        self.recorder.fence(circles=fence.circles if fence else (), polygons=fence.polygons if fence else ())
        self._logged_plans = (state.mission, state.fence_local)
