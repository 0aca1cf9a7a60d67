"""The traffic stage: the frame's AIS reports into the tracks, the tracks aged out, and the encounters the
rules of the road make of them (autopilot.traffic, autopilot.colregs)."""

from __future__ import annotations

import math

from autopilot.colregs import OwnShip, update_encounters
from autopilot.core.state import Event, SensorFrame, VehicleState, replace_state
from autopilot.params import VehicleParams
from autopilot.traffic import age_out, take_reports
from sailcommon.gcslink import Mode

__all__ = ["own_ship", "update_traffic"]


def own_ship(state: VehicleState) -> OwnShip:
    estimate = state.estimate
    return OwnShip(
        xy_m=estimate.position_xy_m,
        velocity_xy_m_s=estimate.mean_velocity_xy_m_s,
        heading_rad=estimate.yaw_rad,
        wind_from_rad=estimate.true_wind_toward_rad + math.pi if estimate.true_wind_xy_m_s is not None else None,
        course_rad=state.course_ref_rad,
    )


def update_traffic(state: VehicleState, frame: SensorFrame, vehicle: VehicleParams) -> tuple[VehicleState, list[Event]]:
    """Reports are taken whatever the mode (the ground station sees the traffic disarmed too); encounters are
    judged only while the vehicle sails a course of its own (armed, not HOLD), and end when it stops."""
    t = frame.time_s
    traffic = state.traffic
    events: list[Event] = []
    if frame.ais:
        traffic = take_reports(
            traffic,
            frame.ais,
            t_s=t,
            origin=state.estimate.origin,
            own_xy_m=state.estimate.position_xy_m,
            range_m=vehicle.ais_range_m,
        )
    if traffic.targets:
        traffic, _ = age_out(traffic, t_s=t, timeout_s=vehicle.ais_timeout_s)
    encounters = state.encounters
    if state.armed and state.mode != Mode.HOLD and state.failsafe is None:
        if traffic.targets or encounters:
            encounters, said = update_encounters(encounters, traffic, own_ship(state), t_s=t, vehicle=vehicle)
            events = [Event(severity, text) for severity, text in said]
    else:
        encounters = ()
    if traffic is state.traffic and encounters == state.encounters:
        return state, events
    changed = [e.mmsi for e in encounters] != [e.mmsi for e in state.encounters] or any(
        a.acting != b.acting for a, b in zip(encounters, state.encounters, strict=False)
    )
    state = replace_state(state, traffic=traffic, encounters=encounters)
    if changed:  # a vessel to plan round (or no longer): the next plan is due now
        state = replace_state(state, plan_requested_s=None)
    return state, events
