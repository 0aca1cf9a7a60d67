"""The nearest sailable course that keeps clear of obstacles: a look-ahead along each candidate.

The polar planner's obstacle guesses: a roll-out steering for the goal with
this rule gives a path around the obstacles, one per preferred side. (The
vehicle's safety layer, `autopilot.safety`, searches the same way on a
predicted path that turns and drifts.)
"""

from __future__ import annotations

import math

import numpy as np

from autopilot.planner.problem import clearances

__all__ = ["clear_course"]

_STEPS_RAD = np.radians(np.arange(5.0, 181.0, 5.0))
_SAMPLES = np.linspace(0.0, 1.0, 16)[1:]


def clear_course(
    table: np.ndarray,
    *,
    position_xy_m: np.ndarray,
    course_rad: float,
    wind_from_rad: float,
    no_go_rad: float,
    margin_m: float,
    lookahead_m: float,
    held_course_rad: float | None = None,
    side: int = 0,
) -> float | None:
    """The course nearest `course_rad` whose next `lookahead_m` stays `margin_m` clear of the capsules in
    `table` (course_rad itself first, then held_course_rad, then 5 deg steps outward); None if there is
    none. side: +1 tries counter-clockwise turns first, -1 clockwise, 0 alternates. A course inside the
    no-go zone is only taken when it is the one asked for. Already inside the margin, a course must not
    close the obstacle further and must end farther from it than the boat is now."""
    here = np.asarray(position_xy_m, dtype=float)
    if not len(table):
        return course_rad
    now = float(np.min(clearances(here[None, :], table)))
    floor = min(margin_m, now)

    def clear(course: float) -> bool:
        ray = here + lookahead_m * _SAMPLES[:, None] * np.array([math.cos(course), math.sin(course)])
        along = clearances(ray, table).min(axis=1)
        return float(np.min(along)) >= floor and (now >= margin_m or along[-1] > now)

    if clear(course_rad):
        return course_rad
    if held_course_rad is not None and clear(held_course_rad):
        return held_course_rad
    if side == 0:
        offsets = np.ravel(np.column_stack([_STEPS_RAD, -_STEPS_RAD]))
    else:
        offsets = np.concatenate([side * _STEPS_RAD, -side * _STEPS_RAD])
    for offset in offsets:
        course = course_rad + float(offset)
        if abs(math.remainder(course - wind_from_rad, 2 * math.pi)) >= no_go_rad and clear(course):
            return math.remainder(course, 2 * math.pi)
    return None
