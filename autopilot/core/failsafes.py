"""The failsafes: GPS lost and back, the ground station lost and back, the fence breached and cleared.
Each acts once, on the change, and says so."""

from __future__ import annotations

import dataclasses

from autopilot.core.requests import enter_mode
from autopilot.core.state import Event, VehicleState
from autopilot.params import FenceAction, GcsLossAction, VehicleParams
from sailcommon.gcslink import Mode
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["check_failsafes"]


def check_failsafes(
    state: VehicleState, t_s: float, *, gcs_lost: bool, vehicle: VehicleParams
) -> tuple[VehicleState, list[Event]]:
    """The state after the failsafes' actions (the same object when none acts), and what they said."""
    events: list[Event] = []
    estimate = state.estimate
    gps_ok = estimate.gps_time_s is not None and t_s - estimate.gps_time_s <= vehicle.fs_gps_timeout_s
    if not gps_ok and state.failsafe is None and state.armed:
        state = dataclasses.replace(state, failsafe="GPS lost")
        events.append(Event(M.MAV_SEVERITY_CRITICAL, "Failsafe: GPS lost, holding (sail eased, rudder centred)"))
    elif gps_ok and state.failsafe == "GPS lost":
        state = dataclasses.replace(state, failsafe=None, leg_start_xy=None)
        events.append(Event(M.MAV_SEVERITY_INFO, f"GPS back: resuming {state.mode.name}"))
    if gcs_lost != state.gcs_lost:
        state = dataclasses.replace(state, gcs_lost=gcs_lost)
        if gcs_lost:
            action = int(vehicle.fs_gcs_action)
            text = {GcsLossAction.CONTINUE: "continuing", GcsLossAction.RTL: "RTL", GcsLossAction.HOLD: "HOLD"}[action]
            events.append(Event(M.MAV_SEVERITY_WARNING, f"Failsafe: ground station lost, {text}"))
            if state.armed and action == GcsLossAction.RTL:
                state = enter_mode(state, Mode.RTL)
            elif state.armed and action == GcsLossAction.HOLD:
                state = enter_mode(state, Mode.HOLD)
        else:
            events.append(Event(M.MAV_SEVERITY_INFO, "Ground station back"))
    if gps_ok and estimate.origin is not None and not state.fence.empty:
        state = _check_fence(state, vehicle, events)
    return state, events


def _check_fence(state: VehicleState, vehicle: VehicleParams, events: list[Event]) -> VehicleState:
    origin = state.estimate.origin
    assert origin is not None  # (checked by the caller)
    fence_local = state.fence_local
    if fence_local is None:
        fence_local = state.fence.localized(origin)
        state = dataclasses.replace(state, fence_local=fence_local)
    breach = fence_local.breached_by_xy(*state.estimate.position_xy_m)
    if breach and not state.fence_breach:
        action = int(vehicle.fence_action)
        events.append(
            Event(
                M.MAV_SEVERITY_CRITICAL,
                f"Fence breach: {breach}"
                + {FenceAction.REPORT: "", FenceAction.RTL: ", RTL", FenceAction.HOLD: ", HOLD"}[action],
            )
        )
        state = dataclasses.replace(state, fence_breach=breach)
        if state.armed and action == FenceAction.RTL and state.mode != Mode.RTL:
            state = enter_mode(state, Mode.RTL)
        elif state.armed and action == FenceAction.HOLD:
            state = enter_mode(state, Mode.HOLD)
    elif not breach and state.fence_breach:
        state = dataclasses.replace(state, fence_breach=None)
        events.append(Event(M.MAV_SEVERITY_INFO, "Fence: back inside"))
    return state
