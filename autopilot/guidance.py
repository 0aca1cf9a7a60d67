"""Baseline guidance: line-of-sight waypoint following with sailing logic.

The classic sailboat guidance (as ArduPilot's sailboat code does it), kept
as the baseline the optimisation planner is compared against:

- follow the track from the leg's start to the target with line-of-sight
  steering (aim at a point `nav_lookahead_m` ahead on the track);
- a course closer to the true wind than `nav_no_go_rad` cannot be sailed:
  then beat — sail close-hauled on one tack, and tack when the boat leaves
  the corridor (`nav_corridor_m` either side of the track) on the side the
  tack is taking it, or when the target comes out of the no-go zone (the
  layline: the target can be fetched directly);
- never tack twice within `nav_min_tack_interval_s`, except to get back
  into the corridor from more than twice its half-width out.

Pure: positions in the local ENU frame, angles ENU (counter-clockwise from
East), the guidance memory is an explicit value.
"""

from __future__ import annotations

import dataclasses
import math

from autopilot.params import VehicleParams
from sailcommon.angles import wrap_pi

__all__ = ["GuidanceState", "GuidanceOutput", "guide"]

_LAYLINE_HYSTERESIS_RAD = math.radians(5.0)


@dataclasses.dataclass(frozen=True, slots=True)
class GuidanceState:
    beating: bool = False
    tack: int = 0
    """while beating, the course is wind_from + tack * no_go (ENU angles; +1: the wind on the starboard bow)"""
    last_tack_s: float | None = None


@dataclasses.dataclass(frozen=True, slots=True)
class GuidanceOutput:
    course_rad: float
    distance_m: float
    bearing_rad: float
    cross_track_m: float
    tacked: bool


def _cross_track(position, start, target) -> tuple[float, float]:
    """(signed distance left of the track, along-track distance from start)."""
    dx, dy = target[0] - start[0], target[1] - start[1]
    length = math.hypot(dx, dy)
    if length < 1e-6:
        return 0.0, 0.0
    ux, uy = dx / length, dy / length
    px, py = position[0] - start[0], position[1] - start[1]
    return ux * py - uy * px, ux * px + uy * py


def guide(
    state: GuidanceState,
    *,
    position_xy_m: tuple[float, float],
    start_xy_m: tuple[float, float],
    target_xy_m: tuple[float, float],
    wind_toward_rad: float,
    heading_rad: float,
    t_s: float,
    params: VehicleParams,
) -> tuple[GuidanceOutput, GuidanceState]:
    px, py = position_xy_m
    tx, ty = target_xy_m
    distance = math.hypot(tx - px, ty - py)
    bearing = math.atan2(ty - py, tx - px)
    cross, along = _cross_track(position_xy_m, start_xy_m, target_xy_m)

    # Line of sight: a point on the track, look-ahead beyond the boat's projection.
    track_length = math.hypot(tx - start_xy_m[0], ty - start_xy_m[1])
    if track_length < 1e-6 or distance <= params.nav_lookahead_m:
        course = bearing
    else:
        ahead = min(along + params.nav_lookahead_m, track_length) / track_length
        aim = (start_xy_m[0] + ahead * (tx - start_xy_m[0]), start_xy_m[1] + ahead * (ty - start_xy_m[1]))
        course = math.atan2(aim[1] - py, aim[0] - px)

    wind_from = wind_toward_rad + math.pi
    no_go = params.nav_no_go_rad
    bearing_twa = wrap_pi(bearing - wind_from)
    beating = abs(bearing_twa) < no_go + (_LAYLINE_HYSTERESIS_RAD if state.beating else 0.0)
    if not beating:
        twa = wrap_pi(course - wind_from)
        if abs(twa) < no_go:  # the look-ahead point is upwind though the target is not: close-hauled toward it
            twa = math.copysign(no_go, twa if twa != 0 else bearing_twa)
            course = wind_from + twa
        # Leaving a beat across the wind onto the layline is the last tack of the beat.
        tacked = state.beating and state.tack != 0 and (twa > 0) != (state.tack > 0)
        return (
            GuidanceOutput(
                course_rad=wrap_pi(course), distance_m=distance, bearing_rad=bearing, cross_track_m=cross, tacked=tacked
            ),
            GuidanceState(beating=False, tack=0, last_tack_s=t_s if tacked else state.last_tack_s),
        )

    tack = state.tack
    if not state.beating or tack == 0:
        # Start on the tack nearer the present heading: no needless tack.
        tack = (
            1
            if abs(wrap_pi(heading_rad - (wind_from + no_go))) <= abs(wrap_pi(heading_rad - (wind_from - no_go)))
            else -1
        )
    tacked = False
    tack_course = wind_from + tack * no_go
    # Which side of the track does this tack lead to? (+1 left)
    track_dir = math.atan2(ty - start_xy_m[1], tx - start_xy_m[0]) if track_length > 1e-6 else bearing
    side = 1 if math.sin(tack_course - track_dir) > 0 else -1
    outside = cross * side > params.nav_corridor_m
    far_outside = cross * side > 2 * params.nav_corridor_m
    recent = state.last_tack_s is not None and t_s - state.last_tack_s < params.nav_min_tack_interval_s
    if outside and (not recent or far_outside):
        tack = -tack
        tacked = True
    course = wind_from + tack * no_go
    return (
        GuidanceOutput(
            course_rad=wrap_pi(course), distance_m=distance, bearing_rad=bearing, cross_track_m=cross, tacked=tacked
        ),
        GuidanceState(beating=True, tack=tack, last_tack_s=t_s if tacked else state.last_tack_s),
    )
