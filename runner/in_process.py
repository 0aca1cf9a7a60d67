"""The in-process backend: the simulated world and the vehicle in one loop, no sockets and no clock, for
speed. It is the lockstep run of `sitl` + `autopilot --lockstep` + the ground station, step for step: the
world comes from the same `sitl` arguments (parsed by sitl's own parser); the vehicle is the process's own
tick (autopilot.vehicle.Vehicle, planning in the frame as `--lockstep` does); every frame and every answer
is rounded as the MAVLink encoding rounds it (sailcommon.simlink.received_*: ints of their units, float32;
tests hold them equal to the wire bit for bit); the ground station's set-up (parameters, fence, mission,
AUTO, arm) lands at the same held frame. The test `test_scenarios.py` holds the two backends to the same
result."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from typing import NamedTuple

import numpy as np

from autopilot import telemetry
from autopilot.control.heading import design_heading_gains
from autopilot.core import Mode, SensorFrame, StepOutput, VehicleState
from autopilot.params import ParameterTable
from autopilot.planner import build_planner
from autopilot.polar import reference_polar
from autopilot.sim_io import actuator_command
from autopilot.vehicle import InFramePlanning, Vehicle
from runner.record import RunRecord, planned_path
from runner.scenario import Scenario
from runner.setup import HOLD_S, vehicle_parameters, world_config
from sailcommon import state as S
from sailcommon.ais import AisReport, received_report
from sailcommon.boat import reference_boat_params
from sailcommon.frames import yaw_enu_from_ned
from sailcommon.gcslink import (
    GCS_SYSTEM_ID,
    VEHICLE_SYSTEM_ID,
    decode_plan_report,
    item_to_message,
)
from sailcommon.mavlink_setup import float32, mavlink, new_link, pack
from sailcommon.simlink import (
    AUTOPILOT_COMPONENT_ID,
    SimLinkError,
    received_actuators,
    received_attitude,
    received_battery,
    received_gps,
    received_wind,
    rudder_angle_from_norm,
    sail_angle_from_norm,
)
from sailcommon.threads import one_blas_thread
from sitl.model import BoatModel, IntegrationError
from sitl.sensors import NORMALS_PER_FRAME, world_velocity_enu
from sitl.server import truth_values
from sitl.traffic import TRAFFIC_SEED_SALT, advance_traffic, due_reports, initial_traffic, traffic_wind_xy
from sitl.world import advance, initial_world, sense

__all__ = ["PlannerCache", "run_in_process", "SetupRefused", "received_frame", "start_state"]

M = mavlink
Progress = Callable[[float, float, float], None]
"""(simulated s since release, x_m, y_m) after each frame"""


class SetupRefused(RuntimeError):
    """The vehicle refused a parameter, the mission, the fence, AUTO or the arm."""


class PlannerCache:
    """Planners by NAV_PLANNER, built once (CasADi set-up takes a second or two) and reused across runs."""

    def __init__(self) -> None:
        self._planners: dict[int, object] = {}

    def get(self, kind: int):
        if kind not in self._planners:
            self._planners[kind] = build_planner(kind, reference_polar())
        return self._planners[kind]


class _Wire:
    """MAVLink encode-and-decode for what is still carried whole in process (the set-up's items, the plan
    reports and paths), so those values are the ones the processes see; frames and answers are rounded
    without it (sailcommon.simlink.received_*)."""

    def __init__(self) -> None:
        self.gcs = new_link(system_id=GCS_SYSTEM_ID, component_id=M.MAV_COMP_ID_MISSIONPLANNER)
        self.vehicle = new_link(system_id=VEHICLE_SYSTEM_ID, component_id=AUTOPILOT_COMPONENT_ID)
        # One reader for every datagram, made once: each datagram holds whole messages, so no state carries over.
        self.reader = new_link(system_id=0, component_id=0)

    def carry(self, link, message):
        return self.read(pack(link, message))[0]

    def read(self, data: bytes) -> list:
        return self.reader.parse_buffer(data) or []


def run_in_process(
    scenario: Scenario,
    *,
    planners: PlannerCache | None = None,
    progress: Progress | None = None,
    recording=None,
) -> RunRecord:
    """recording: an autopilot.recording.VehicleRecording to fill, or None."""
    with one_blas_thread():  # as the autopilot process plans (sailcommon.threads)
        return _run(scenario, planners=planners, progress=progress, recording=recording)


def _run(scenario: Scenario, *, planners: PlannerCache | None, progress: Progress | None, recording) -> RunRecord:
    wall_start = time.perf_counter()
    planners = planners or PlannerCache()
    config = world_config(scenario)
    boat = reference_boat_params()
    model = BoatModel(boat)
    rng = np.random.default_rng(config.seed)
    wire = _Wire()
    world = initial_world(boat_state=start_state(config))
    # The vessels as sitl.server moves and hears them: their own generator, the same order of draws.
    traffic = traffic_rng = polar = None
    if scenario.vessels:
        polar = reference_polar()
        traffic = initial_traffic(scenario.vessels, wind_xy_m_s=traffic_wind_xy(config.wind, 0.0), polar=polar)
        traffic_rng = np.random.default_rng(None if config.seed is None else (config.seed, TRAFFIC_SEED_SALT))
    vessel_rows: list[tuple[float, ...]] = []

    params = ParameterTable()
    # The vehicle's tick, as the autopilot process drives it (autopilot.vehicle), planning in the frame.
    vehicle = Vehicle(
        params=params,
        gains=design_heading_gains(boat, params.control),
        boat=boat,
        planner_for=planners.get,
        planning=InFramePlanning(),
        link=wire.vehicle,
        recording=recording,
    )
    output: StepOutput | None = None
    rudder_rad = sail_rad = 0.0
    released, armed_seen = False, False
    hold_us = round(HOLD_S * 1e6)
    duration_us = round(float(config.duration_s or 0.0) * 1e6)
    record = RunRecord(backend="in-process", release_s=HOLD_S)
    truth_rows: list[tuple[float, ...]] = []
    plan_times: set[int] = set()
    target = scenario.target_seq

    while world.time_us < duration_us:
        normals = rng.standard_normal(NORMALS_PER_FRAME)
        readings = sense(world, wind=config.wind, sensors=config.sensors, frame=config.home, normals=normals)
        truth_rows.append((world.time_s, *truth_values(world, readings, rudder_rad=rudder_rad, sail_rad=sail_rad)))
        heard: tuple[AisReport | str, ...] = ()
        if traffic is not None and traffic_rng is not None:
            traffic, reports = due_reports(
                traffic, t_s=world.time_s, frame=config.home, uniforms=traffic_rng.random(len(traffic.specs))
            )
            heard = tuple(received_report(report) for _, report in reports)
            vessel_rows.extend(
                (world.time_s, index, v.x_m, v.y_m, v.course_rad, v.speed_m_s)
                for index, v in enumerate(traffic.vessels)
            )
        frame = received_frame(readings, ais=heard)
        # -- the vehicle: its tick, then what the process would send (autopilot.process._complete_frame) --
        tick = vehicle.frame(frame)
        output = tick.output
        for plan_taken in tick.plans:
            report = wire.carry(
                wire.vehicle,
                telemetry.plan_report(
                    wire.vehicle, plan_taken.plan, t_s=plan_taken.t_s, first_of_leg=plan_taken.first_of_leg
                ),
            )
            decoded = decode_plan_report(report)
            assert decoded is not None
            record.plan_reports.append(decoded)
            _keep_plan(record, vehicle.state, wire, plan_times, scenario)
        _said(record, recording, frame.time_s, ((e.severity, e.text) for e in (*tick.events, *output.events)))
        record.reached.extend((frame.time_s, seq) for seq in output.reached_seq)

        taken = _answer(wire, output, vehicle, time_usec=frame.attitude.time_usec)
        if taken is not None:
            rudder_rad, sail_rad, armed = taken
            armed_seen = armed_seen or armed
        if any(seq == target for _, seq in record.reached):
            break
        if not released and world.time_us >= hold_us:
            if not armed_seen:
                # -- the ground station, at the held frame (runner.processes does the same over MAVLink) --
                try:
                    _said(record, recording, frame.time_s, _set_up(scenario, vehicle, wire))
                except SetupRefused as err:
                    record.error = str(err)
                    break
                # sitl re-sends the held frame; the vehicle answers with the same command, now armed
                taken = _answer(wire, output, vehicle, time_usec=frame.attitude.time_usec)
                if taken is not None:
                    rudder_rad, sail_rad, armed = taken
                    armed_seen = armed_seen or armed
            released = True
        before = world
        try:
            world = advance(
                world,
                model=model,
                wind=config.wind,
                wave=config.wave,
                sensors=config.sensors,
                rudder_rad=rudder_rad,
                sail_rad=sail_rad,
                normals=normals,
                moored=not released,
            )
        except IntegrationError as err:
            record.error = f"the simulation failed at t={world.time_s:.1f} s: {err}"
            break
        if traffic is not None and polar is not None:  # sitl.server.Simulator._advance_traffic
            east, north, _ = world_velocity_enu(before.boat)
            traffic = advance_traffic(
                traffic,
                dt_s=config.sensors.frame_period_us * 1e-6,
                wind_xy_m_s=traffic_wind_xy(config.wind, before.time_s),
                own_xy_m=(float(before.boat[S.POS_X]), float(before.boat[S.POS_Y])),
                own_velocity_xy_m_s=(east, north),
                own_length_m=boat.length_m,
                polar=polar,
            )
        if progress is not None and released:
            progress(world.time_s - HOLD_S, float(world.boat[S.POS_X]), float(world.boat[S.POS_Y]))

    record.truth = np.array(truth_rows, dtype=float)
    if vessel_rows:
        record.vessel_truth = np.array(vessel_rows, dtype=float)
    origin = vehicle.state.estimate.origin
    if origin is not None:
        east, north, _ = scenario.home.to_local(origin.home_lat_deg, origin.home_lon_deg, origin.home_alt_m)
        record.vehicle_origin_xy_m = (east, north)
    record.end_s = float(record.truth[-1, 0]) if len(truth_rows) else 0.0
    record.wall_time_s = time.perf_counter() - wall_start
    return record


def start_state(config) -> np.ndarray:
    """The boat at rest at the world's start (sitl's own start: its --start and --heading)."""
    initial = np.zeros(14)
    initial[S.POS_X], initial[S.POS_Y] = config.start_xy_m
    initial[S.YAW] = yaw_enu_from_ned(config.heading_ned_rad)
    return initial


def received_frame(readings, *, ais: tuple[AisReport | str, ...] = ()) -> SensorFrame:
    """What the vehicle would decode from sitl's frame of these readings (sitl.server.frame_bytes), rounded as
    the wire rounds it."""
    return SensorFrame(
        attitude=received_attitude(readings.attitude),
        gps=None if readings.gps is None else received_gps(readings.gps),
        wind=None if readings.wind is None else received_wind(readings.wind),
        battery=None if readings.battery is None else received_battery(readings.battery),
        ais=ais,
    )


def _answer(wire: _Wire, output: StepOutput, vehicle: Vehicle, *, time_usec: int) -> tuple[float, float, bool] | None:
    """The vehicle's answer to a frame as the simulator takes it: (rudder rad, sail rad, armed), or None
    for a command the simulator rejects (it keeps the last one)."""
    boat = vehicle.boat
    command = actuator_command(
        output,
        time_usec=time_usec,
        boat=boat,
        idle_sail_rad=vehicle.params.control.sail_max_rad,
        lockstep=True,
        armed=vehicle.state.armed,
    )
    try:  # sitl.server.Simulator._handle, on what it would decode
        decoded, _clipped = received_actuators(command)
    except SimLinkError:
        return None
    return (
        rudder_angle_from_norm(decoded.rudder_norm, rudder_max_angle_rad=boat.rudder_max_angle_rad),
        sail_angle_from_norm(decoded.sail_norm, sail_max_angle_rad=boat.sail_max_angle_rad),
        decoded.armed,
    )


def _said(record: RunRecord, recording, t_s: float, texts: Iterable[tuple[int, str]]) -> None:
    """The vehicle's texts (severity, text): into the record, and into the recording's /log as the process's
    STATUSTEXTs go into its own (autopilot.process)."""
    for severity, text in texts:
        record.texts.append(text)
        if recording is not None:
            recording.text(t_s, text, warning=severity <= M.MAV_SEVERITY_WARNING)


class _Answer(NamedTuple):
    messages: list
    why: str
    """the texts the vehicle said with them, joined ("no reason given" when none)"""

    def first(self, kind: str):
        return next((m for m in self.messages if m.get_type() == kind), None)


def _set_up(scenario: Scenario, vehicle: Vehicle, wire: _Wire) -> list[tuple[int, str]]:
    """The ground station's set-up, as runner.processes makes it through groundstation.client: parameters
    (PARAM_SET), the fence and the mission (the upload protocol, item by item), AUTO, the arm, each message
    carried over the wire into the vehicle's own handler (Vehicle.message). -> the texts the vehicle said
    (severity, text);
    SetupRefused with its reasons when it refuses anything."""
    gcs = wire.gcs
    said: list[tuple[int, str]] = []
    target = (VEHICLE_SYSTEM_ID, AUTOPILOT_COMPONENT_ID)

    def send(message) -> _Answer:
        reply = vehicle.message(wire.carry(gcs, message), now_s=0.0)
        texts = [item.text for item in reply.outgoing if item.text]
        said.extend((item.severity, item.text) for item in reply.outgoing if item.text)
        messages = [item.message for item in reply.outgoing if item.message is not None]
        return _Answer(messages, " | ".join(texts) or "no reason given")

    for name, value in vehicle_parameters(scenario):
        answer = send(gcs.param_set_encode(*target, name.encode(), value, M.MAV_PARAM_TYPE_REAL32))
        got = answer.first("PARAM_VALUE")
        if got is None or float32(got.param_value) != float32(value):
            raise SetupRefused(f"the vehicle refused {name} = {value:g}: {answer.why}")
    for mission_type, items, what in (
        (M.MAV_MISSION_TYPE_FENCE, scenario.plan.fence, "fence"),
        (M.MAV_MISSION_TYPE_MISSION, scenario.plan.mission, "mission"),
    ):
        if mission_type == M.MAV_MISSION_TYPE_FENCE and not items:
            continue
        answer = send(gcs.mission_count_encode(*target, len(items), mission_type))
        while (request := answer.first("MISSION_REQUEST_INT")) is not None:
            answer = send(
                item_to_message(
                    gcs,
                    items[int(request.seq)],
                    target_system=target[0],
                    target_component=target[1],
                    mission_type=mission_type,
                )
            )
        ack = answer.first("MISSION_ACK")
        if ack is None or ack.type != M.MAV_MISSION_ACCEPTED:
            raise SetupRefused(f"the vehicle refused the {what}: {answer.why}")
    # Never forced: a vehicle that is not ready is a failed run.
    for what, command, param1, param2 in (
        ("AUTO", M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, float(Mode.AUTO)),
        ("the arm", M.MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0),
    ):
        answer = send(gcs.command_long_encode(*target, command, 0, param1, param2, 0, 0, 0, 0, 0))
        ack = answer.first("COMMAND_ACK")
        if ack is None or ack.result != M.MAV_RESULT_ACCEPTED:
            raise SetupRefused(f"the vehicle refused {what}: {answer.why}")
    return said


def _keep_plan(record: RunRecord, state: VehicleState, wire: _Wire, seen: set[int], scenario: Scenario) -> None:
    """The plan as the vehicle sends it (TRAJECTORY_REPRESENTATION_WAYPOINTS), in the scenario's frame."""
    message = telemetry.plan_waypoints(wire.vehicle, state)
    origin = state.estimate.origin
    if message is None or origin is None or message.time_usec in seen:
        return
    seen.add(message.time_usec)
    offset = scenario.home.to_local(origin.home_lat_deg, origin.home_lon_deg, origin.home_alt_m)
    record.add_plan(planned_path(wire.carry(wire.vehicle, message), offset_xy_m=(offset[0], offset[1])))
