"""One frame of the core: a short pipeline of the stages, each a module with a typed result.

    estimating -> failsafes -> traffic -> navigator -> arbitration (guidance, plan, safety) -> manoeuvres
    -> inner loop

Any stage may end the frame in the safe state (disarmed, HOLD, a failsafe, nowhere to go, no safe course).
The vehicle's state is copied once for the frame's estimate and once for its results (sailcommon.records:
3-5 us a copy, 12 us with dataclasses.replace); a stage copies it only for what changes rarely (a mode, a
leg, a plan asked).
"""

from __future__ import annotations

from autopilot.control.heading import HeadingGains
from autopilot.control.params import ControlParams
from autopilot.core.arbitration import arbitrate
from autopilot.core.estimating import estimate_frame
from autopilot.core.failsafes import check_failsafes
from autopilot.core.inner_loop import inner_loop
from autopilot.core.manoeuvres import announced_manoeuvre
from autopilot.core.navigator import navigate
from autopilot.core.state import Event, SensorFrame, StepOutput, VehicleState, replace_state
from autopilot.core.traffic_picture import update_traffic
from autopilot.params import ParameterTable
from sailcommon.boat import BoatParams
from sailcommon.gcslink import Mode
from sailcommon.mavlink_setup import mavlink as M

__all__ = ["step"]


def step(
    state: VehicleState,
    frame: SensorFrame,
    *,
    params: ParameterTable,
    gains: HeadingGains,
    boat: BoatParams,
    gcs_lost: bool = False,
) -> tuple[VehicleState, StepOutput]:
    vehicle, control = params.vehicle, params.control
    t = frame.time_s
    dt = 0.0 if state.last_frame_s is None else max(0.0, t - state.last_frame_s)

    estimate, envelope = estimate_frame(state, frame, vehicle)
    state = replace_state(state, estimate=estimate, last_frame_s=t, envelope=envelope)
    state, events = check_failsafes(state, t, gcs_lost=gcs_lost, vehicle=vehicle)
    if frame.ais or state.traffic.targets or state.encounters:
        state, traffic_events = update_traffic(state, frame, vehicle)
        events.extend(traffic_events)
    if not state.armed or state.mode == Mode.HOLD or state.failsafe:
        return _safe_state(state, control, events, [])

    navigation = navigate(state, t, params)
    state = navigation.state
    events.extend(navigation.events)
    target, start = navigation.target_xy, navigation.start_xy
    if target is None or start is None:  # (a target always comes with its leg's start)
        return _safe_state(state, control, events, navigation.reached)

    course = arbitrate(state, target, start, t, vehicle)
    state = course.state
    events.extend(course.events)
    if course.stopped:
        return _safe_state(state, control, events, navigation.reached)

    sides = announced_manoeuvre(state, course.course_rad, estimate)
    if sides.manoeuvre is not None:
        events.append(Event(M.MAV_SEVERITY_INFO, sides.manoeuvre))

    loop = inner_loop(state, course.course_rad, t=t, dt=dt, gains=gains, control=control, boat=boat)
    state = replace_state(
        state,
        controller=loop.command.state,
        heading_updated_s=loop.heading_updated_s,
        guidance=course.guidance_state,
        sail_ref_rad=loop.sail_ref_rad,
        next_sail_update_s=loop.next_sail_update_s,
        sail_power=loop.sail_power,
        course_ref_rad=course.course_rad,
        target_xy=target,
        course_side=sides.course_side,
        committed_course_rad=sides.committed_course_rad,
    )
    guidance = course.guidance
    return state, StepOutput(
        rudder_rad=loop.command.rudder_ref_rad,
        sail_rad=loop.sail_ref_rad,
        events=tuple(events),
        reached_seq=tuple(navigation.reached),
        distance_m=guidance.distance_m,
        bearing_rad=guidance.bearing_rad,
        cross_track_m=guidance.cross_track_m,
        plan_request=course.plan_request,
    )


def _safe_state(
    state: VehicleState, control: ControlParams, events: list[Event], reached: list[int]
) -> tuple[VehicleState, StepOutput]:
    """The safe state: sail eased, rudder centred, no course commanded."""
    return (
        replace_state(state, course_ref_rad=None, target_xy=None, course_side=0),
        StepOutput(rudder_rad=0.0, sail_rad=control.sail_max_rad, events=tuple(events), reached_seq=tuple(reached)),
    )
