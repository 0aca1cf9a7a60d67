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

from autopilot.planner.problem import Obstacle, capsule_table, clearances

__all__ = ["guarded_course"]

_OFFSETS_RAD = np.radians(np.concatenate([[0.0], np.repeat(np.arange(5.0, 181.0, 5.0), 2) * np.tile([1, -1], 36)]))
_SAMPLES = np.linspace(0.0, 1.0, 16)


def guarded_course(*, position_xy_m: tuple[float, float], course_rad: float, wind_toward_rad: float,
                   obstacles: tuple[Obstacle, ...], no_go_rad: float, margin_m: float,
                   lookahead_m: float, held_course_rad: float | None = None) -> tuple[float, bool]:
    """(course to steer, whether the guard changed it). Courses are tried from the one asked for outward
    in 5 deg steps, either side; a course inside the no-go zone is skipped unless it is the one asked for.
    held_course_rad: the course the guard chose last; kept while it stays clear, so the boat is not sent
    back and forth across the wind (a sailboat turns slowly, and through a gybe slower still)."""
    if not obstacles:
        return course_rad, False
    table = capsule_table(obstacles)
    here = np.asarray(position_xy_m, dtype=float)
    now = float(np.min(clearances(here[None, :], table)))
    # Already inside the margin (drift, a gust): a course must not close the fence any further and must
    # end farther from it than the boat is now.
    floor = min(margin_m, now)
    wind_from = wind_toward_rad + math.pi

    def clear(course: float) -> bool:
        ray = here + lookahead_m * _SAMPLES[:, None] * np.array([math.cos(course), math.sin(course)])
        along = clearances(ray[1:], table).min(axis=1)
        return float(np.min(along)) >= floor and (now >= margin_m or along[-1] > now)

    if clear(course_rad):
        return course_rad, False
    if held_course_rad is not None and clear(held_course_rad):
        return held_course_rad, True
    for offset in _OFFSETS_RAD[1:]:
        course = course_rad + float(offset)
        if abs(math.remainder(course - wind_from, 2 * math.pi)) >= no_go_rad and clear(course):
            return math.remainder(course, 2 * math.pi), True
    return math.remainder(wind_from, 2 * math.pi), True
