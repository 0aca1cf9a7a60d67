"""The vehicle's tick (autopilot.vehicle): its planning executors (in the frame, or on a worker thread whose
failures never reach the vehicle), and its ground-station half (an upload, a parameter, what is addressed to
it), without sockets. The tick itself runs in every in-process run and every autopilot process
(tests/test_scenarios.py holds the two to the same result)."""

import math
import threading
import time

import numpy as np

from autopilot.planner.problem import Plan, PlanRequest
from autopilot.vehicle import InFramePlanning, ThreadedPlanning

REQUEST = PlanRequest(
    x_m=0.0,
    y_m=0.0,
    yaw_rad=0.0,
    surge_m_s=1.0,
    sway_m_s=0.0,
    wind_xy_m_s=(5.0, 0.0),
    goal_xy_m=(50.0, 0.0),
    no_go_rad=math.radians(45.0),
)


class StubPlanner:
    def __init__(self, *, fail: bool = False, wait: threading.Event | None = None) -> None:
        self.fail, self.wait, self.budgets = fail, wait, []

    def plan(self, request, *, t_s=0.0, previous=None, budget_s=None) -> Plan:
        self.budgets.append(budget_s)
        if self.wait is not None:
            self.wait.wait(5.0)
        if self.fail:
            raise RuntimeError("solver crashed")
        return Plan(np.arange(3.0), np.zeros((3, 2)), np.zeros(2), True, "ok", 0.001)


def _finished(planning: ThreadedPlanning):
    for _ in range(500):
        done = planning.finished()
        if done is not None:
            return done
        time.sleep(0.01)
    return None


def test_in_the_frame_the_plan_is_taken_at_once_without_a_budget():
    planner = StubPlanner()
    taken = InFramePlanning().request(planner, REQUEST, t_s=12.0, previous=None)
    assert taken is not None and taken.t_s == 12.0 and taken.goal_xy_m == (50.0, 0.0) and taken.first_of_leg
    assert planner.budgets == [None]  # lockstep: nothing depends on the clock


def test_on_a_thread_the_frame_goes_on_and_the_plan_is_taken_when_done():
    release = threading.Event()
    planner = StubPlanner(wait=release)
    planning = ThreadedPlanning(budget_s=0.2)
    try:
        assert planning.request(planner, REQUEST, t_s=3.0, previous=(0.0, None)) is None
        assert planning.request(planner, REQUEST, t_s=4.0, previous=None) is None  # one in flight: dropped
        assert planning.finished() is None
        release.set()
        taken = _finished(planning)
        assert taken is not None and taken.t_s == 3.0 and not taken.first_of_leg
        assert planner.budgets == [0.2]
    finally:
        planning.close()


def test_a_planner_that_raises_on_the_thread_leaves_no_plan_and_the_next_request_is_taken():
    planning = ThreadedPlanning(budget_s=0.2)
    try:
        planning.request(StubPlanner(fail=True), REQUEST, t_s=1.0, previous=None)
        for _ in range(100):
            time.sleep(0.01)
            if planning.finished() is None and planning._in_flight is None:
                break
        assert planning._in_flight is None
        planning.request(StubPlanner(), REQUEST, t_s=2.0, previous=None)
        taken = _finished(planning)
        assert taken is not None and taken.t_s == 2.0
    finally:
        planning.close()


# -- ground-station messages: the vehicle's own handlers, without sockets ---------------------------


def _vehicle():
    from autopilot.control.heading import design_heading_gains
    from autopilot.params import ParameterTable
    from autopilot.vehicle import Vehicle
    from sailcommon.boat import reference_boat_params
    from sailcommon.mavlink_setup import new_link
    from sailcommon.simlink import AUTOPILOT_COMPONENT_ID

    params, boat = ParameterTable(), reference_boat_params()
    return Vehicle(
        params=params,
        gains=design_heading_gains(boat, params.control),
        boat=boat,
        planner_for=lambda _kind: None,
        planning=InFramePlanning(),
        link=new_link(system_id=1, component_id=AUTOPILOT_COMPONENT_ID),
    )


def _gcs():
    from sailcommon.mavlink_setup import mavlink, new_link

    return new_link(system_id=255, component_id=mavlink.MAV_COMP_ID_MISSIONPLANNER)


def _on_the_wire(link, message):
    from sailcommon.mavlink_setup import new_link, pack

    return new_link(system_id=0, component_id=0).parse_buffer(pack(link, message))[0]


def _upload(vehicle, gcs, items, mission_type):
    from sailcommon.gcslink import item_to_message

    reply = vehicle.message(_on_the_wire(gcs, gcs.mission_count_encode(1, 1, len(items), mission_type)), now_s=0.0)
    while (request := next((o.message for o in reply.outgoing if o.message is not None), None)) is not None and (
        request.get_type() == "MISSION_REQUEST_INT"
    ):
        item = item_to_message(gcs, items[request.seq], target_system=1, target_component=1, mission_type=mission_type)
        reply = vehicle.message(_on_the_wire(gcs, item), now_s=0.1)
    return reply


def test_an_upload_through_the_vehicle_says_why_before_its_ack_and_asks_to_be_stored():
    from sailcommon.gcslink import MissionItem
    from sailcommon.mavlink_setup import mavlink as M

    vehicle, gcs = _vehicle(), _gcs()
    frame = M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    home = MissionItem(seq=0, frame=frame, command=M.MAV_CMD_NAV_WAYPOINT, x=370_000_000, y=-1_220_000_000)
    waypoint = MissionItem(seq=1, frame=frame, command=M.MAV_CMD_NAV_WAYPOINT, x=370_010_000, y=-1_220_000_000)
    reply = _upload(vehicle, gcs, [home, waypoint], M.MAV_MISSION_TYPE_MISSION)
    assert [o.text for o in reply.outgoing if o.text] == ["Mission of 2 items stored"]
    assert reply.outgoing[-1].message.get_type() == "MISSION_ACK"
    assert reply.outgoing[-1].message.type == M.MAV_MISSION_ACCEPTED
    assert reply.store is not None and len(reply.store.mission) == 2 and len(vehicle.state.mission) == 2
    # A refused plan (a waypoint that is no position) keeps the last good one, and nothing is stored.
    bad = MissionItem(seq=1, frame=frame, command=M.MAV_CMD_NAV_WAYPOINT, x=950_000_000, y=-1_220_000_000)
    refused = _upload(vehicle, gcs, [home, bad], M.MAV_MISSION_TYPE_MISSION)
    assert refused.outgoing[-1].message.type != M.MAV_MISSION_ACCEPTED and refused.store is None
    assert vehicle.mission_items[1].x == 370_010_000 and len(vehicle.state.mission) == 2


def test_a_parameter_set_through_the_vehicle_changes_it_once_and_a_bad_one_is_refused():
    from sailcommon.mavlink_setup import mavlink as M

    vehicle, gcs = _vehicle(), _gcs()
    reply = vehicle.message(
        _on_the_wire(gcs, gcs.param_set_encode(1, 1, b"NAV_CORRIDOR_M", 12.0, M.MAV_PARAM_TYPE_REAL32)), now_s=0.0
    )
    assert vehicle.params.get("NAV_CORRIDOR_M") == 12.0 and reply.store is not None
    assert reply.outgoing[-1].message.param_value == 12.0
    refused = vehicle.message(
        _on_the_wire(gcs, gcs.param_set_encode(1, 1, b"NAV_CORRIDOR_M", -1.0, M.MAV_PARAM_TYPE_REAL32)), now_s=0.0
    )
    assert vehicle.params.get("NAV_CORRIDOR_M") == 12.0 and refused.store is None
    assert any("refused" in (o.text or "") for o in refused.outgoing)
    assert refused.outgoing[-1].message.param_value == 12.0


def test_messages_for_another_system_or_component_or_our_own_echo_are_not_the_vehicles():
    from sailcommon.mavlink_setup import mavlink as M
    from sailcommon.mavlink_setup import new_link
    from sailcommon.simlink import AUTOPILOT_COMPONENT_ID

    vehicle, gcs = _vehicle(), _gcs()
    arm = (M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
    assert vehicle.addressed(gcs.command_long_encode(1, 1, *arm))
    assert vehicle.addressed(gcs.command_long_encode(0, 0, *arm))
    assert not vehicle.addressed(gcs.command_long_encode(2, 1, *arm))
    assert not vehicle.addressed(gcs.command_long_encode(1, M.MAV_COMP_ID_CAMERA, *arm))
    echo = new_link(system_id=1, component_id=AUTOPILOT_COMPONENT_ID)
    assert not vehicle.addressed(_on_the_wire(echo, echo.command_long_encode(0, 0, *arm)))
    # Not a ground-station protocol message of the vehicle's: an empty reply (the shell's, e.g. HEARTBEAT).
    heartbeat = _on_the_wire(gcs, gcs.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    assert vehicle.message(heartbeat, now_s=0.0).outgoing == ()
