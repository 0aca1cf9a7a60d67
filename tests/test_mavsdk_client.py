"""MAVSDK-Python drives the vehicle end to end, unmodified, as a MAVSDK user's script would: connect, GPS,
health, landed state, battery, wind, missions (its own API with and without a speed, and mission_raw with a
home item), the geofence, parameters of both types, arm, start, pause, RTL and disarm.

The client is `mavsdk` 4.x (pinned in the test extra), MAVSDK's native Python binding: it runs in this
process and opens one UDP socket on 127.0.0.1. The gRPC package (`mavsdk-grpc`, and `mavsdk` < 4, frozen) starts
a `mavsdk_server` child whose gRPC port listens on every interface, which this project never does by default.
"""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import AsyncIterator, Callable
from typing import TypeVar

import pytest

mavsdk = pytest.importorskip("mavsdk", minversion="4")

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.action import ActionAsync, ActionError  # noqa: E402
from mavsdk.asyncio.plugins.geofence import FenceType, GeofenceAsync, GeofenceData, Point, Polygon  # noqa: E402
from mavsdk.asyncio.plugins.mission import MissionAsync, MissionItem, MissionPlan  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.asyncio.plugins.param import ParamAsync, ParamError  # noqa: E402
from mavsdk.asyncio.plugins.telemetry import FixType, FlightMode, LandedState, TelemetryAsync  # noqa: E402

from inprocess import HOME  # noqa: E402
from sailcommon.mavlink_setup import mavlink as M  # noqa: E402
from sitl_harness import running_autopilot, running_sitl  # noqa: E402

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(300)]

T = TypeVar("T")
WIND_TOWARD_DEG = -135.0  # sitl --wind 5@-135: toward the south-west, from 045


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


async def _until(updates: AsyncIterator[T], condition: Callable[[T], bool], *, what: str, timeout_s: float = 30.0) -> T:
    """The first update that meets the condition (MAVSDK's first value may be a default, not the vehicle's)."""

    async def first() -> T:
        async for update in updates:
            if condition(update):
                return update
        raise AssertionError(f"{what}: the stream ended")

    try:
        return await asyncio.wait_for(first(), timeout_s)
    except TimeoutError:
        raise AssertionError(f"{what}: not within {timeout_s:g} s") from None


def _at(east_m: float, north_m: float) -> tuple[float, float]:
    lat, lon, _ = HOME.to_geodetic(east_m, north_m, 0.0)
    return lat, lon


def _waypoint(east_m: float, north_m: float, *, speed_m_s: float = math.nan) -> MissionItem:
    lat, lon = _at(east_m, north_m)
    nan = math.nan
    return MissionItem(
        lat, lon, 0.0, speed_m_s, True, nan, nan, MissionItem.CameraAction.NONE, nan, nan, 5.0, nan, nan,
        MissionItem.VehicleAction.NONE,
    )  # fmt: skip


async def _before_the_simulator(system, params: ParamAsync, telemetry: TelemetryAsync, action: ActionAsync) -> None:
    """No simulator yet: no fix, not armable, and arming is refused; parameters of both types work."""
    gps = await _until(telemetry.subscribe_gps_info(), lambda g: True, what="gps_info")
    assert gps.fix_type == FixType.NO_FIX
    health = await _until(telemetry.subscribe_health(), lambda h: True, what="health")
    assert not health.is_armable
    landed = await _until(telemetry.subscribe_landed_state(), lambda s: s != LandedState.UNKNOWN, what="landed")
    assert landed == LandedState.ON_GROUND
    with pytest.raises(ActionError):
        await action.arm()
    assert await params.get_param_int("ARMING_CHECK") == 1  # INT32 on the wire (C-cast, as ArduPilot)
    assert await params.get_param_float("NAV_CORRIDOR_M") == pytest.approx(20.0)
    await params.set_param_int("FENCE_ACTION", 2)
    assert await params.get_param_int("FENCE_ACTION") == 2
    await params.set_param_float("NAV_CORRIDOR_M", 25.0)
    assert await params.get_param_float("NAV_CORRIDOR_M") == pytest.approx(25.0)
    with pytest.raises(ParamError):  # outside its rule: refused, the old value stays
        await params.set_param_float("NAV_CORRIDOR_M", -1.0)
    assert await params.get_param_float("NAV_CORRIDOR_M") == pytest.approx(25.0)
    with pytest.raises(ParamError):
        await params.get_param_float("ARMING_CHECK")  # the wrong type, as MAVSDK checks it


async def _with_the_simulator(telemetry: TelemetryAsync, geofence: GeofenceAsync) -> None:
    """A 3D fix, armable exactly while the pre-arm checks pass (a fence over the boat fails them), the wind."""
    gps = await _until(telemetry.subscribe_gps_info(), lambda g: g.fix_type == FixType.FIX_3D, what="3D fix")
    assert gps.num_satellites > 0
    await _until(telemetry.subscribe_health(), lambda h: h.is_armable, what="armable")
    lat, lon = _at(0.0, 0.0)
    square = [
        Point(lat + d_lat, lon + d_lon) for d_lat, d_lon in ((-1e-3, -1e-3), (-1e-3, 1e-3), (1e-3, 1e-3), (1e-3, -1e-3))
    ]
    await geofence.upload_geofence(GeofenceData([Polygon(square, FenceType.EXCLUSION)], []))
    await _until(telemetry.subscribe_health(), lambda h: not h.is_armable, what="not armable in the exclusion")
    await geofence.clear_geofence()
    await _until(telemetry.subscribe_health(), lambda h: h.is_armable, what="armable again")
    wind = await _until(telemetry.subscribe_wind(), lambda w: math.isfinite(w.wind_x_ned_m_s), what="wind")
    # WIND_COV carries the air's velocity NED: toward the south-west
    speed = math.hypot(wind.wind_x_ned_m_s, wind.wind_y_ned_m_s)
    toward_enu_deg = math.degrees(math.atan2(wind.wind_x_ned_m_s, wind.wind_y_ned_m_s))
    assert speed == pytest.approx(5.0, abs=1.5)
    assert abs((toward_enu_deg - WIND_TOWARD_DEG + 180.0) % 360.0 - 180.0) < 25.0
    # the simulated battery (sitl.power): a full 12.8 V LiFePO4 pack, the electronics' few watts
    battery = await _until(telemetry.subscribe_battery(), lambda b: b.voltage_v < 20.0, what="battery")
    assert 12.0 < battery.voltage_v < 13.7 and 95.0 <= battery.remaining_percent <= 100.0
    assert 0.0 < battery.current_battery_a < 5.0


async def _missions(mission: MissionAsync, raw: MissionRawAsync) -> None:
    """A QGroundControl-style plan (home at 0) through mission_raw round-trips as it was sent; MAVSDK's own
    plan (no home, a speed on its first item) is stored as MAVSDK numbers it, every waypoint in it."""
    home_lat, home_lon = _at(0.0, 0.0)
    lat1, lon1 = _at(40.0, -40.0)
    qgc_style = [
        RawItem(0, M.MAV_FRAME_GLOBAL, M.MAV_CMD_NAV_WAYPOINT, 1, 1, 0, 0, 0, 0, round(home_lat * 1e7), round(home_lon * 1e7), 0.0, 0),
        RawItem(1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_CMD_NAV_WAYPOINT, 0, 1, 0, 0, 0, 0, round(lat1 * 1e7), round(lon1 * 1e7), 0.0, 0),
    ]  # fmt: skip
    await raw.upload_mission(qgc_style)
    back = await raw.download_mission()
    assert [(i.seq, i.frame, i.command, i.x, i.y) for i in back] == [
        (i.seq, i.frame, i.command, i.x, i.y) for i in qgc_style
    ]
    await mission.upload_mission(MissionPlan([_waypoint(25.0, -25.0, speed_m_s=0.7), _waypoint(50.0, -50.0)]))
    stored = await raw.download_mission()
    commands = [(i.seq, i.command) for i in stored]
    relative = (M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)
    assert commands[0] == (0, M.MAV_CMD_NAV_WAYPOINT) and stored[0].frame in relative  # no home: a waypoint
    assert (1, M.MAV_CMD_DO_CHANGE_SPEED) in commands and stored[-1].command == M.MAV_CMD_NAV_WAYPOINT


async def _sail(mission: MissionAsync, action: ActionAsync, telemetry: TelemetryAsync) -> None:
    """Arm, start: the first waypoint of MAVSDK's plan is sailed (not taken for home); pause, resume, a speed,
    RTL, disarm."""
    await action.arm()
    await _until(telemetry.subscribe_landed_state(), lambda s: s == LandedState.IN_AIR, what="under way")
    await mission.start_mission()
    await _until(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, what="AUTO")
    progress = await _until(
        mission.subscribe_mission_progress(), lambda p: p.current >= 1, what="the first waypoint sailed", timeout_s=120
    )
    assert progress.total == 2
    await action.set_current_speed(0.5)
    await mission.pause_mission()
    await _until(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.HOLD, what="paused (HOLD)")
    await mission.start_mission()
    await _until(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.MISSION, what="resumed")
    # Listening before the command: in lockstep the boat is home, and loitering, within a second or two.
    rtl = asyncio.create_task(
        _until(telemetry.subscribe_flight_mode(), lambda m: m == FlightMode.RETURN_TO_LAUNCH, what="RTL")
    )
    await asyncio.sleep(0.2)
    await action.return_to_launch()
    await rtl
    await action.disarm()
    await _until(telemetry.subscribe_armed(), lambda armed: not armed, what="disarmed")
    await _until(telemetry.subscribe_landed_state(), lambda s: s == LandedState.ON_GROUND, what="idle again")


def test_mavsdk_drives_the_vehicle_end_to_end():
    mavsdk_port, sim_port = _free_udp_port(), _free_udp_port()

    async def scenario() -> None:
        async with Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION)) as client:
            await client.add_any_connection(f"udpin://127.0.0.1:{mavsdk_port}")
            with running_autopilot(sim_port=sim_port, gcs_port=mavsdk_port, state_file="", extra=("--lockstep",)):
                system = await client.first_autopilot(timeout_s=30)
                assert system is not None
                telemetry, params, action = TelemetryAsync(system), ParamAsync(system), ActionAsync(system)
                mission, raw, geofence = MissionAsync(system), MissionRawAsync(system), GeofenceAsync(system)
                await _before_the_simulator(system, params, telemetry, action)
                with running_sitl(
                    "--port", str(sim_port), "--wind", "5@-135", "--seed", "3", "--heading", "135", "--lockstep",
                    truth=False,
                ):  # fmt: skip
                    await _with_the_simulator(telemetry, geofence)
                    await _missions(mission, raw)
                    await _sail(mission, action, telemetry)

    asyncio.run(scenario())
