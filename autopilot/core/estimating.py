"""The pipeline's first stage: the frame's readings into the estimate, and the sea's motion and the courses
held into the helm envelope (only while it is used: it is 5 % of a frame's work)."""

from __future__ import annotations

import dataclasses
import math

from autopilot.core.state import SensorFrame, VehicleState
from autopilot.envelope import EnvelopeState, update_envelope
from autopilot.estimation import Estimate, update_attitude, update_gps, update_wind
from autopilot.params import EnvelopeUse, VehicleParams
from sailcommon.gcslink import Mode

__all__ = ["estimate_frame"]


def estimate_frame(state: VehicleState, frame: SensorFrame, vehicle: VehicleParams) -> tuple[Estimate, EnvelopeState]:
    """(the estimate with this frame's readings, the envelope with this frame's motion)."""
    estimate = update_attitude(state.estimate, frame.attitude)
    if frame.gps is not None:
        estimate = update_gps(estimate, frame.gps)
    if frame.wind is not None:
        estimate = update_wind(estimate, frame.wind, tau_s=vehicle.wind_filter_tau_s)
    if frame.battery is not None:
        estimate = dataclasses.replace(estimate, battery=frame.battery)
    envelope = state.envelope
    if int(vehicle.nav_envelope) != EnvelopeUse.OFF:
        envelope = update_envelope(
            envelope,
            t_s=frame.time_s,
            roll_rate_rad_s=frame.attitude.roll_rate_rad_s,
            pitch_rate_rad_s=frame.attitude.pitch_rate_rad_s,
            course_ref_rad=state.course_ref_rad if state.armed and state.mode != Mode.HOLD else None,
            course_rad=math.atan2(estimate.mean_heading_xy[1], estimate.mean_heading_xy[0]) + estimate.mean_leeway_rad,
            wind_from_rad=estimate.true_wind_toward_rad + math.pi if estimate.true_wind_xy_m_s else None,
            velocity_xy_m_s=estimate.mean_velocity_xy_m_s,
        )
    return estimate, envelope
