"""The autopilot process end to end over loopback: sitl (lockstep) + autopilot + a test ground station."""

import math
import time

import pytest

from groundstation.client import GroundStation, GroundStationError
from inprocess import HOME, home_item, waypoint
from sailcommon.gcslink import MissionItem, item_to_message
from sailcommon.mavlink_setup import mavlink
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

M = mavlink


def item(seq, command, *, frame=M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, east=10.0, north=10.0, **params):
    lat, lon, _ = HOME.to_geodetic(east, north, 0.0)
    return MissionItem(
        seq=seq, frame=frame, command=command, x=int(round(lat * 1e7)), y=int(round(lon * 1e7)), **params
    )


def three_waypoints():
    """The paper's upwind leg (40, 40) against a 5 m/s wind from the north-east, then two more."""
    return [home_item(), waypoint(1, 40.0, 40.0), waypoint(2, 80.0, 10.0), waypoint(3, 20.0, -10.0)]


@pytest.fixture
def ground_station():
    gcs = GroundStation.listen()
    yield gcs
    gcs.close()


@pytest.fixture
def vehicle_only(tmp_path, ground_station):
    """The autopilot with no simulator behind it: enough for the mission and parameter protocols."""
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=tmp_path / "state.json") as ap:
        ground_station.connect(timeout_s=30)
        yield ap


def test_three_waypoint_mission_with_a_dead_upwind_leg(tmp_path, ground_station):
    with (
        running_sitl("--wind", "5@-135", "--lockstep", "--seed", "3", truth=False) as sitl,
        running_autopilot(sim_port=sitl.port, gcs_port=ground_station.address[1], state_file=tmp_path / "state.json"),
    ):
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_ACCEPTED
        assert ground_station.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        while ground_station.arm() != M.MAV_RESULT_ACCEPTED:  # pre-arm waits for GPS and wind
            assert time.monotonic() < deadline, ground_station.statustexts
            time.sleep(0.5)
        start = time.monotonic()
        ground_station.wait_until_reached(3, timeout_s=120)
        wall_s = time.monotonic() - start
        assert ground_station.reached[:3] == [1, 2, 3]
        texts = " | ".join(ground_station.statustexts)
        assert "Tack" in texts  # the upwind leg was beaten, not sailed
        assert "Mission complete" in texts or ground_station.wait_for(
            lambda m: (
                m.get_type() == "STATUSTEXT" and b"Mission complete" in bytes(m.text, "ascii")
                if isinstance(m.text, str)
                else b"Mission complete" in m.text
            ),
            timeout_s=10,
            what="mission complete",
        )
        print(f"upwind mission: {wall_s:.1f} s wall")


def test_uploads_survive_dropped_packets_and_download_equals_upload(vehicle_only, ground_station):
    plan = [*three_waypoints(), waypoint(4, 0.0, 30.0), waypoint(5, -20.0, 0.0)]
    assert ground_station.upload_mission(plan, drop_every=3) == M.MAV_MISSION_ACCEPTED
    assert ground_station.download() == plan


def test_rally_points_are_refused(vehicle_only, ground_station):
    assert ground_station.upload(three_waypoints(), mission_type=M.MAV_MISSION_TYPE_RALLY) == M.MAV_MISSION_UNSUPPORTED


BAD_ITEMS = {
    "bad_frame": (
        M.MAV_MISSION_TYPE_MISSION,
        item(1, M.MAV_CMD_NAV_WAYPOINT, frame=M.MAV_FRAME_BODY_FRD),
        M.MAV_MISSION_UNSUPPORTED_FRAME,
    ),
    "unsupported_command": (M.MAV_MISSION_TYPE_MISSION, item(1, M.MAV_CMD_NAV_TAKEOFF), M.MAV_MISSION_UNSUPPORTED),
    "latitude_out_of_range": (
        M.MAV_MISSION_TYPE_MISSION,
        MissionItem(seq=1, frame=M.MAV_FRAME_GLOBAL_INT, command=M.MAV_CMD_NAV_WAYPOINT, x=950_000_000, y=86_667_000),
        M.MAV_MISSION_INVALID_PARAM5_X,
    ),
    "longitude_out_of_range": (
        M.MAV_MISSION_TYPE_MISSION,
        MissionItem(
            seq=1, frame=M.MAV_FRAME_GLOBAL_INT, command=M.MAV_CMD_NAV_WAYPOINT, x=472_667_000, y=1_900_000_000
        ),
        M.MAV_MISSION_INVALID_PARAM6_Y,
    ),
    "negative_acceptance_radius": (
        M.MAV_MISSION_TYPE_MISSION,
        item(1, M.MAV_CMD_NAV_WAYPOINT, param2=-3.0),
        M.MAV_MISSION_INVALID_PARAM2,
    ),
    "circle_radius_zero": (
        M.MAV_MISSION_TYPE_FENCE,
        item(0, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, param1=0.0),
        M.MAV_MISSION_INVALID_PARAM1,
    ),
    "polygon_of_two": (
        M.MAV_MISSION_TYPE_FENCE,
        item(0, M.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION, param1=2.0),
        M.MAV_MISSION_INVALID_PARAM1,
    ),
}


@pytest.mark.parametrize("case", list(BAD_ITEMS), ids=list(BAD_ITEMS))
def test_each_invalid_item_gets_its_code_and_the_old_plan_survives(vehicle_only, ground_station, case):
    mission_type, bad, code = BAD_ITEMS[case]
    good = three_waypoints()
    assert ground_station.upload_mission(good) == M.MAV_MISSION_ACCEPTED
    plan = [good[0], bad] if mission_type == M.MAV_MISSION_TYPE_MISSION else [bad]
    assert ground_station.upload(plan, mission_type=mission_type) == code
    assert any("rejected" in text for text in ground_station.statustexts)
    assert ground_station.download() == good
    if mission_type == M.MAV_MISSION_TYPE_FENCE:
        assert ground_station.download(mission_type=M.MAV_MISSION_TYPE_FENCE) == []


def test_a_mission_inside_an_exclusion_zone_is_denied(vehicle_only, ground_station):
    fence = [item(0, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, east=40.0, north=40.0, param1=10.0)]
    assert ground_station.upload_fence(fence) == M.MAV_MISSION_ACCEPTED
    assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_DENIED
    assert ground_station.download() == []
    clear_of_it = [home_item(), waypoint(1, 60.0, 0.0)]
    assert ground_station.upload_mission(clear_of_it) == M.MAV_MISSION_ACCEPTED


def test_a_second_ground_station_is_denied_while_one_uploads(vehicle_only, ground_station):
    other = GroundStation.listen(system_id=254)
    try:
        other.vehicle = ground_station.vehicle
        ground_station.send(ground_station.link.mission_count_encode(1, 1, 4, M.MAV_MISSION_TYPE_MISSION))
        ground_station.wait_for(lambda m: m.get_type() == "MISSION_REQUEST_INT", timeout_s=5, what="request")
        other.send(other.link.mission_count_encode(1, 1, 2, M.MAV_MISSION_TYPE_MISSION))
        ack = other.wait_for(lambda m: m.get_type() == "MISSION_ACK", timeout_s=5, what="ack")
        assert ack.type == M.MAV_MISSION_DENIED
    finally:
        other.close()


def test_a_stalled_upload_is_cancelled(vehicle_only, ground_station):
    ground_station.send(ground_station.link.mission_count_encode(1, 1, 3, M.MAV_MISSION_TYPE_MISSION))
    ack = ground_station.wait_for(lambda m: m.get_type() == "MISSION_ACK", timeout_s=15, what="cancel")
    assert ack.type == M.MAV_MISSION_OPERATION_CANCELLED


def test_parameters_list_set_and_refuse(vehicle_only, ground_station):
    values = ground_station.parameters()
    assert values["NAV_NOGO_RAD"] == pytest.approx(math.radians(45.0))
    assert ground_station.set_parameter("NAV_CORRIDOR_M", 30.0) == 30.0
    assert ground_station.set_parameter("NAV_CORRIDOR_M", -1.0) == 30.0  # refused, old value
    assert any("NAV_CORRIDOR_M = -1.0" in text for text in ground_station.statustexts)
    assert ground_station.set_parameter("FS_GCS_ACTION", 1.5) == 0.0


def test_prearm_checks_refuse_with_the_reason(vehicle_only, ground_station):
    assert ground_station.arm() == M.MAV_RESULT_DENIED
    assert any("PreArm: no GPS fix" in text for text in ground_station.statustexts)
    assert ground_station.set_mode("AUTO") == M.MAV_RESULT_DENIED  # no mission yet
    assert ground_station.set_mode("LOITER") == M.MAV_RESULT_ACCEPTED


def test_a_restarted_autopilot_keeps_mission_fence_and_parameters(tmp_path, ground_station):
    state = tmp_path / "state.json"
    fence = [item(0, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, east=-50.0, north=-50.0, param1=10.0)]
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=state):
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_ACCEPTED
        assert ground_station.upload_fence(fence) == M.MAV_MISSION_ACCEPTED
        assert ground_station.set_parameter("NAV_ACCEPT_M", 7.0) == 7.0
    ground_station.vehicle = None
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=state):
        ground_station.connect(timeout_s=30)
        assert ground_station.download() == three_waypoints()
        assert ground_station.download(mission_type=M.MAV_MISSION_TYPE_FENCE) == fence
        assert ground_station.parameters()["NAV_ACCEPT_M"] == 7.0


def test_an_empty_state_file_option_keeps_nothing(ground_station):
    """--state-file '': every start is a fresh vehicle (a test bench, a demo)."""
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=""):
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_ACCEPTED
    ground_station.vehicle = None
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=""):
        ground_station.connect(timeout_s=30)
        assert ground_station.download() == []


def test_kill_9_mid_upload_keeps_the_last_complete_mission_and_parameters(tmp_path, ground_station):
    """A vehicle that dies in the middle of an upload restarts with the plan it had: the state file is
    written whole or not at all (atomic replace), and an upload is stored only when it is complete."""
    import signal

    state = tmp_path / "state.json"
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=state) as ap:
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_ACCEPTED
        assert ground_station.set_parameter("NAV_ACCEPT_M", 7.0) == 7.0
        longer = [home_item()] + [waypoint(i, 10.0 * i, 5.0) for i in range(1, 20)]
        ground_station.send(ground_station.link.mission_count_encode(1, 1, len(longer), M.MAV_MISSION_TYPE_MISSION))
        for seq in range(8):  # part of the new mission, then the vehicle dies
            ground_station.wait_for(
                lambda m, seq=seq: m.get_type() == "MISSION_REQUEST_INT" and m.seq == seq, timeout_s=5, what="request"
            )
            ground_station.send(
                item_to_message(ground_station.link, longer[seq], target_system=1, target_component=1, mission_type=0)
            )
        ap.process.send_signal(signal.SIGKILL)
        ap.process.wait(timeout=10)
    ground_station.vehicle = None
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=state):
        ground_station.connect(timeout_s=30)
        assert ground_station.download() == three_waypoints()
        assert ground_station.parameters()["NAV_ACCEPT_M"] == 7.0


def test_kill_9_mid_mission_keeps_mission_fence_parameters_and_the_signing_key(tmp_path, ground_station):
    """Sailing in AUTO, keyed, while the vehicle saves its signing timestamps: kill -9, restart; everything is
    there and the vehicle still refuses what is not signed."""
    import signal

    from sailcommon.signing import key_from_passphrase

    key = key_from_passphrase("kill nine passphrase")
    state = tmp_path / "state.json"
    fence = [item(0, M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, east=-50.0, north=-50.0, param1=10.0)]
    with (
        running_sitl("--wind", "5@-135", "--lockstep", "--seed", "5", truth=False) as sitl,
        running_autopilot(
            sim_port=sitl.port, gcs_port=ground_station.address[1], state_file=state, extra=("--lockstep",)
        ) as ap,
    ):
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission(three_waypoints()) == M.MAV_MISSION_ACCEPTED
        assert ground_station.upload_fence(fence) == M.MAV_MISSION_ACCEPTED
        assert ground_station.set_parameter("NAV_ACCEPT_M", 7.0) == 7.0
        ground_station.send(ground_station.link.setup_signing_encode(1, 1, list(key), 0))
        ground_station.wait_for(lambda m: m.get_type() == "STATUSTEXT", timeout_s=10, what="the signing answer")
        ground_station.sign_with(key)
        assert ground_station.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
        assert ground_station.arm(force=True) == M.MAV_RESULT_ACCEPTED
        ground_station.wait_for(
            lambda m: m.get_type() == "VFR_HUD" and m.groundspeed > 0.3, timeout_s=30, what="the boat under way"
        )
        ap.process.send_signal(signal.SIGKILL)
        ap.process.wait(timeout=10)
    ground_station.vehicle = None
    with running_autopilot(sim_port=9, gcs_port=ground_station.address[1], state_file=state):
        ground_station.connect(timeout_s=30)
        assert ground_station.vehicle_signs and ground_station.stats.refused == 0
        assert ground_station.download() == three_waypoints()
        assert ground_station.download(mission_type=M.MAV_MISSION_TYPE_FENCE) == fence
        assert ground_station.parameters()["NAV_ACCEPT_M"] == 7.0
        ground_station.sign_with(None)  # unsigned now: refused, so no answer
        with pytest.raises(GroundStationError):
            ground_station.get_parameter("NAV_ACCEPT_M", timeout_s=2)


def test_telemetry_fields_and_message_intervals(tmp_path, ground_station):
    with (
        running_sitl("--wind", "5@-135", "--lockstep", "--seed", "4", truth=False) as sitl,
        running_autopilot(sim_port=sitl.port, gcs_port=ground_station.address[1], state_file=tmp_path / "state.json"),
    ):
        ground_station.connect(timeout_s=30)
        wanted = {
            "HEARTBEAT",
            "SYS_STATUS",
            "GPS_RAW_INT",
            "GLOBAL_POSITION_INT",
            "ATTITUDE",
            "VFR_HUD",
            "MISSION_CURRENT",
            "WIND",
            "NAMED_VALUE_FLOAT",
        }
        deadline = time.monotonic() + 15
        while not wanted <= set(ground_station.last) and time.monotonic() < deadline:
            ground_station.poll()
        assert wanted <= set(ground_station.last), wanted - set(ground_station.last)
        heartbeat = ground_station.last["HEARTBEAT"]
        assert (heartbeat.type, heartbeat.autopilot) == (M.MAV_TYPE_SURFACE_BOAT, M.MAV_AUTOPILOT_ARDUPILOTMEGA)
        assert heartbeat.custom_mode == 4 and heartbeat.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        wind = ground_station.last["WIND"]
        assert wind.direction == pytest.approx(45.0, abs=15.0) and wind.speed == pytest.approx(5.0, abs=1.0)
        position = ground_station.last["GLOBAL_POSITION_INT"]
        assert HOME.to_local(position.lat * 1e-7, position.lon * 1e-7)[0] == pytest.approx(0.0, abs=30.0)
        # ATTITUDE at 2 Hz instead of 10 Hz, then off.
        assert (
            ground_station.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 500_000)
            == M.MAV_RESULT_ACCEPTED
        )
        count = _count(ground_station, "ATTITUDE", 3.0)
        assert 4 <= count <= 8, count
        assert (
            ground_station.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, -1)
            == M.MAV_RESULT_ACCEPTED
        )
        assert _count(ground_station, "ATTITUDE", 1.5) == 0
        assert ground_station.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 99999, 1000) == M.MAV_RESULT_UNSUPPORTED
        assert ground_station.command(M.MAV_CMD_DO_FLIGHTTERMINATION, 1) == M.MAV_RESULT_UNSUPPORTED


def _count(gcs, kind, seconds):
    gcs.poll()
    deadline = time.monotonic() + 0.3
    while time.monotonic() < deadline:  # let what was in flight arrive first
        gcs.poll()
    count = 0
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        count += sum(1 for m in gcs.poll() if m.get_type() == kind)
    return count


def test_autopilot_cli_refuses_bad_options():
    import subprocess
    import sys

    for args, message in (
        (["--bogus"], "unrecognized arguments"),
        (["--udp", "nowhere"], "is not HOST:PORT"),
        (["--sysid", "300"], "--sysid must be 1-255"),
    ):
        result = subprocess.run([sys.executable, "-m", "autopilot", *args], capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


def test_a_float_mission_item_with_nan_coordinates_is_refused_precisely():
    from autopilot.mission import ItemError, validate_item
    from sailcommon.gcslink import item_from_message
    from sailcommon.mavlink_setup import new_link

    link = new_link(system_id=255, component_id=190)
    message = link.mission_item_encode(
        1,
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_CMD_NAV_WAYPOINT,
        0,
        1,
        0,
        0,
        0,
        0,
        math.nan,
        8.6667,
        0.0,
        M.MAV_MISSION_TYPE_MISSION,
    )
    with pytest.raises(ItemError) as excinfo:
        validate_item(item_from_message(message), mission_type=M.MAV_MISSION_TYPE_MISSION)
    assert excinfo.value.result == M.MAV_MISSION_INVALID_PARAM5_X
    message = link.mission_item_encode(
        1,
        1,
        1,
        M.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        M.MAV_CMD_NAV_WAYPOINT,
        0,
        1,
        0,
        0,
        0,
        0,
        47.2,
        math.inf,
        0.0,
        M.MAV_MISSION_TYPE_MISSION,
    )
    with pytest.raises(ItemError) as excinfo:
        validate_item(item_from_message(message), mission_type=M.MAV_MISSION_TYPE_MISSION)
    assert excinfo.value.result == M.MAV_MISSION_INVALID_PARAM6_Y


def test_real_time_with_the_planner_beside_the_control_loop(tmp_path, ground_station):
    """sitl in real time (20x) and the autopilot planning in its worker thread: the upwind waypoint is reached."""
    with (
        running_sitl("--wind", "5@-135", "--speedup", "20", "--seed", "5", truth=False) as sitl,
        running_autopilot(
            sim_port=sitl.port, gcs_port=ground_station.address[1], state_file=tmp_path / "state.json"
        ) as autopilot,
    ):
        ground_station.connect(timeout_s=30)
        assert ground_station.upload_mission([home_item(), waypoint(1, 40.0, 40.0)]) == M.MAV_MISSION_ACCEPTED
        assert ground_station.set_mode("AUTO") == M.MAV_RESULT_ACCEPTED
        deadline = time.monotonic() + 30
        while ground_station.arm() != M.MAV_RESULT_ACCEPTED:
            assert time.monotonic() < deadline, ground_station.statustexts
            time.sleep(0.5)
        ground_station.wait_until_reached(1, timeout_s=60)
        assert autopilot.process.poll() is None
