"""Keep the baseline guidance out of fences when no plan is there to do it.

The planners keep their paths clear of fences; the baseline guidance (the
planner's last fallback, and `NAV_PLANNER = 0`) steers straight for the target.
`guarded_course` looks along the course it asks for: if the next stretch
would come within the margin of a fence wall or exclusion, it picks the
nearest sailable course that stays clear, and when there is none it heads
into the wind, where a sailboat stops.
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.planner.problem import Obstacle, capsule_table
from autopilot.planner.steering import clear_course

__all__ = ["guarded_course"]


def guarded_course(
    *,
    position_xy_m: tuple[float, float],
    course_rad: float,
    wind_toward_rad: float,
    obstacles: tuple[Obstacle, ...],
    no_go_rad: float,
    margin_m: float,
    lookahead_m: float,
    held_course_rad: float | None = None,
) -> tuple[float, bool]:
    """(course to steer, whether the guard changed it). held_course_rad: the course the guard chose last;
    kept while it stays clear, so the boat is not sent back and forth across the wind (a sailboat turns
    slowly, and through a gybe slower still)."""
    if not obstacles:
        return course_rad, False
    wind_from = wind_toward_rad + math.pi
    course = clear_course(
        capsule_table(obstacles),
        position_xy_m=np.asarray(position_xy_m, dtype=float),
        course_rad=course_rad,
        wind_from_rad=wind_from,
        no_go_rad=no_go_rad,
        margin_m=margin_m,
        lookahead_m=lookahead_m,
        held_course_rad=held_course_rad,
    )
    if course is None:
        return math.remainder(wind_from, 2 * math.pi), True
    return course, course != course_rad
