"""Every uploaded waypoint is sailed, whichever way the ground station counts: MAVProxy, QGroundControl and
Mission Planner send a home item at 0 (MAV_FRAME_GLOBAL), MAVSDK's mission plugin sends none (its item 0 is the
first waypoint, relative altitude)."""

import dataclasses

import pytest
from test_autopilot_core import PARAMS, frame, run_frames
from test_command_param_protocols import _from_the_wire

from autopilot import telemetry
from autopilot.core import Mode, VehicleState, request_arm, request_mode, set_current, set_mission
from autopilot.mission import ItemError, validate_mission
from autopilot.mission_protocol import MissionProtocol
from inprocess import HOME, home_item, waypoint
from sailcommon.gcslink import MissionItem, first_sailed_seq, item_to_message, sailed_items
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link

QGC_STYLE = (home_item(), waypoint(1, 30.0, 0.0), waypoint(2, 30.0, 30.0))
MAVSDK_STYLE = (
    waypoint(0, 30.0, 0.0),
    MissionItem(seq=1, frame=M.MAV_FRAME_MISSION, command=M.MAV_CMD_DO_CHANGE_SPEED, param1=1, param2=0.8, param3=-1),
    waypoint(2, 30.0, 30.0),
)


def test_item_0_is_home_only_as_a_waypoint_in_an_absolute_frame():
    assert first_sailed_seq(QGC_STYLE) == 1 and sailed_items(QGC_STYLE) == QGC_STYLE[1:]
    assert first_sailed_seq(MAVSDK_STYLE) == 0 and sailed_items(MAVSDK_STYLE) == MAVSDK_STYLE
    global_int = dataclasses.replace(home_item(), frame=M.MAV_FRAME_GLOBAL_INT)
    assert first_sailed_seq((global_int,)) == 1
    loiter = dataclasses.replace(home_item(), command=M.MAV_CMD_NAV_LOITER_UNLIM)
    assert first_sailed_seq((loiter,)) == 0  # only a NAV_WAYPOINT is a home
    assert first_sailed_seq(()) == 0


def _sailed(mission) -> tuple[list[int], VehicleState]:
    """Arm in AUTO and put the boat on each waypoint in turn; -> the seqs reported reached, the last state."""
    state = set_mission(VehicleState(), mission)
    state, _ = run_frames(state, [frame(0.1 * i) for i in range(3)])
    state, _, _ = request_mode(state, Mode.AUTO, PARAMS)
    state, result, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    assert result == M.MAV_RESULT_ACCEPTED
    reached: list[int] = []
    t = 0.3
    for east, north in ((0.0, 0.0), (30.0, 0.0), (30.0, 30.0)):
        state, outs = run_frames(state, [frame(t, east=east, north=north), frame(t + 0.1, east=east, north=north)])
        reached += [seq for out in outs for seq in out.reached_seq]
        t += 1.0
    return reached, state


def test_both_styles_sail_every_waypoint_and_number_it_as_uploaded():
    reached, state = _sailed(QGC_STYLE)
    assert reached == [1, 2] and state.mission_complete
    reached, state = _sailed(MAVSDK_STYLE)
    assert reached == [0, 2] and state.mission_complete  # the first waypoint is sailed, not taken for home
    assert state.speed_cap_m_s == pytest.approx(0.8)  # and the speed item between them was done


def test_the_current_item_and_mission_current_count_from_the_first_sailed_item():
    state = set_mission(VehicleState(), MAVSDK_STYLE)
    assert state.current_seq == 0
    assert set_current(state, 0)[1]
    assert not set_current(set_mission(VehicleState(), QGC_STYLE), 0)[1]  # a home is not sailed to
    link = new_link(system_id=1, component_id=1)
    (current,) = telemetry.build("MISSION_CURRENT", link, state, None)
    assert (current.seq, current.total, current.mission_state) == (0, 2, M.MISSION_STATE_NOT_STARTED)


def _upload(protocol: MissionProtocol, item: MissionItem, now_s: float) -> list:
    gcs = new_link(system_id=255, component_id=190)
    protocol.handle(_from_the_wire(gcs.mission_count_encode(1, 1, 1, M.MAV_MISSION_TYPE_MISSION)), now_s)
    message = item_to_message(gcs, item, target_system=1, target_component=1, mission_type=0)
    return protocol.handle(_from_the_wire(message), now_s + 0.1)


def test_a_mavsdk_style_upload_is_checked_as_waypoints_from_item_0():
    committed: list = []

    def commit(mission_type, items):
        committed.append(items)
        return M.MAV_MISSION_ACCEPTED, "stored"

    protocol = MissionProtocol(new_link(system_id=1, component_id=1), commit=commit, stored=lambda t: ())
    nowhere = dataclasses.replace(MAVSDK_STYLE[0], x=0, y=0)  # 0, 0 is "unknown" only for a home
    replies = _upload(protocol, nowhere, 0.0)
    assert replies[-1].message.type == M.MAV_MISSION_INVALID_PARAM5_X and not committed
    unknown_home = dataclasses.replace(home_item(), x=0, y=0)
    replies = _upload(protocol, unknown_home, 1.0)
    assert replies[-1].message.type == M.MAV_MISSION_ACCEPTED and committed  # a ground station's "home unknown"


def test_the_fence_check_covers_item_0_when_it_is_sailed():
    from autopilot.mission import Circle, Fence

    lat, lon, _ = HOME.to_geodetic(30.0, 0.0, 0.0)
    fence = Fence(circles=(Circle(lat, lon, 5.0, inclusion=False),))
    validate_mission(QGC_STYLE[:1] + QGC_STYLE[2:], fence, HOME)  # the home may lie anywhere
    with pytest.raises(ItemError):
        validate_mission(MAVSDK_STYLE, fence, HOME)  # its item 0 is a waypoint inside the exclusion
