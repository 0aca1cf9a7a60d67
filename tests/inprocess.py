"""Mission items and scenario files for tests of the vehicle core, around the default home."""

from __future__ import annotations

from autopilot.mission import MissionItem, Polygon
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import mavlink

HOME = LocalFrame(47.2667, 8.6667, 0.0)  # sitl's (and the scenario files') default home


def waypoint(
    seq: int, east_m: float, north_m: float, frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, **params
) -> MissionItem:
    lat, lon, _ = HOME.to_geodetic(east_m, north_m, 0.0)
    return MissionItem(
        seq=seq,
        frame=frame,
        command=mavlink.MAV_CMD_NAV_WAYPOINT,
        x=int(round(lat * 1e7)),
        y=int(round(lon * 1e7)),
        **params,
    )


def polygon(corners_east_north_m, *, inclusion: bool) -> Polygon:
    return Polygon(tuple(HOME.to_geodetic(e, n, 0.0)[:2] for e, n in corners_east_north_m), inclusion)


def home_item(east_m: float = 0.0, north_m: float = 0.0) -> MissionItem:
    """Item 0 as MAVProxy, QGroundControl and Mission Planner send it: the home, in MAV_FRAME_GLOBAL."""
    return waypoint(0, east_m, north_m, frame=mavlink.MAV_FRAME_GLOBAL)


def mission_through(points: list[tuple[float, float]]) -> tuple[MissionItem, ...]:
    return (home_item(), *(waypoint(i + 1, e, n) for i, (e, n) in enumerate(points)))


def scenario_text(
    *,
    points: list[tuple[float, float]],
    wind: str,
    seed: int = 1,
    time_s: float = 600.0,
    planner: str = "polar",
    polygons: list[tuple[list[tuple[float, float]], bool]] = (),  # type: ignore[assignment]
) -> str:
    """A scenario file (docs/scenarios.md): the boat starts at home heading East."""
    lines = [
        'name = "test"',
        "[environment]",
        f'wind = "{wind}"',
        f"seed = {seed}",
        "[run]",
        f"max_sim_time_s = {time_s}",
        f'planner = "{planner}"',
    ]
    for x, y in points:
        lines += ["[[waypoints]]", f"x_m = {x}", f"y_m = {y}"]
    for vertices, inclusion in polygons:
        corners = ", ".join(f"[{x}, {y}]" for x, y in vertices)
        lines += ["[[fence.polygons]]", f"inclusion = {'true' if inclusion else 'false'}", f"vertices_m = [{corners}]"]
    return "\n".join(lines) + "\n"
