"""The vehicle's helm for the environments' heading and plan levels: its own estimator, heading controller and
sail law (autopilot.core: estimating, inner_loop), and for a plan the safety layer (autopilot.safety), on the
frames the world gives, as the vehicle steers in AUTO."""

from __future__ import annotations

import math

import numpy as np

from autopilot.control.heading import HeadingGains, design_heading_gains
from autopilot.control.params import ControlParams
from autopilot.core.arbitration import mean_motion
from autopilot.core.estimating import estimate_frame
from autopilot.core.inner_loop import inner_loop
from autopilot.core.state import VehicleState, replace_state
from autopilot.mission import fence_from_items
from autopilot.safety import SAMPLE_S, SafetyLimits, Zones, check_course

__all__ = ["Helm"]

_GAINS: dict[tuple[int, ControlParams], HeadingGains] = {}


class Helm:
    def __init__(self, sim) -> None:
        self.sim = sim
        self.params = sim.params  # the vehicle's, as the scenario sets them
        key = (id(sim.boat), self.params.control)
        if key not in _GAINS:  # (an LQR design a boat and a tuning: the same for every episode)
            _GAINS[key] = design_heading_gains(sim.boat, self.params.control)
        self.gains = _GAINS[key]
        self.state = VehicleState()
        self.fence = fence_from_items(sim.scenario.plan.fence)
        self.zones: Zones | None = None
        self._held: float | None = None

    def steer(
        self, course_rad: float, *, schedule_rad: np.ndarray | None = None, schedule_step_s: float = 0.0
    ) -> tuple[float, float]:
        """(rudder rad, sail rad) for this frame toward the course (checked by the safety layer when a
        schedule is given, each of its courses held schedule_step_s)."""
        frame = self.sim.frame
        vehicle, control = self.params.vehicle, self.params.control
        t = frame.time_s
        dt = 0.0 if self.state.last_frame_s is None else max(0.0, t - self.state.last_frame_s)
        estimate, envelope = estimate_frame(self.state, frame, vehicle)
        state = replace_state(self.state, estimate=estimate, last_frame_s=t, envelope=envelope)
        if self.zones is None and estimate.origin is not None:  # the vehicle's local frame: its first fix
            local = self.fence.localized(estimate.origin)
            self.zones = Zones.of(circles=local.circles, polygons=local.polygons)
        if schedule_rad is not None and self.zones is not None and len(self.zones):
            course_rad = self._checked(state, course_rad, schedule_rad, schedule_step_s, self.zones)
        loop = inner_loop(state, course_rad, t=t, dt=dt, gains=self.gains, control=control, boat=self.sim.boat)
        self.state = replace_state(
            state,
            controller=loop.command.state,
            heading_updated_s=loop.heading_updated_s,
            sail_ref_rad=loop.sail_ref_rad,
            next_sail_update_s=loop.next_sail_update_s,
            sail_power=loop.sail_power,
            course_ref_rad=course_rad,
        )
        return loop.command.rudder_ref_rad, loop.sail_ref_rad

    def _checked(
        self, state: VehicleState, course_rad: float, schedule: np.ndarray, leg_s: float, zones: Zones
    ) -> float:
        e, vehicle = state.estimate, self.params.vehicle
        per_leg = max(1, int(round(leg_s / SAMPLE_S)))
        samples = np.repeat(np.asarray(schedule, dtype=float), per_leg)
        wind_from = e.true_wind_toward_rad + math.pi if e.true_wind_xy_m_s is not None else 0.0
        verdict = check_course(
            motion=mean_motion(e),
            course_rad=course_rad,
            schedule_rad=samples,
            zones=zones,
            wind_from_rad=wind_from,
            no_go_rad=vehicle.nav_no_go_rad if e.true_wind_xy_m_s is not None else 0.0,
            limits=SafetyLimits(
                margin_m=vehicle.fence_margin_m,
                horizon_s=len(samples) * SAMPLE_S,
                turn_radius_m=vehicle.safe_turn_radius_m,
            ),
            held_course_rad=self._held,
        )
        self._held = verdict.course_rad if verdict.changed else None
        return verdict.course_rad
