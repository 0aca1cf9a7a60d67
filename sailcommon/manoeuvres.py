"""Which side of the wind a course holds, and whether a change of side is a tack or a gybe.

One definition for the vehicle's announcements, the polar planner's tack lock and the results' count of
what the boat really did (runner.metrics), so "announced" and "sailed" are judged alike.
"""

from __future__ import annotations

import math

from sailcommon.angles import wrap_pi

__all__ = ["COMMITTED_RAD", "wind_side", "through_bow"]

COMMITTED_RAD = math.radians(15.0)
"""a course holds a side of the wind once it is this far off both head to wind and dead downwind: a wobble
about either is not a manoeuvre"""


def wind_side(course_rad: float, wind_from_rad: float, *, committed_rad: float = 0.0) -> int:
    """+1 when the course lies counter-clockwise of the direction the wind comes from (ENU), -1 clockwise;
    0 within `committed_rad` of head to wind or of dead downwind (and exactly on either)."""
    angle = wrap_pi(course_rad - wind_from_rad)
    magnitude = abs(angle)
    if magnitude in (0.0, math.pi) or not committed_rad <= magnitude <= math.pi - committed_rad:
        return 0
    return 1 if angle > 0 else -1


def through_bow(from_course_rad: float, to_course_rad: float, wind_from_rad: float) -> bool:
    """Whether the shorter turn from one course to the other passes head to wind (a tack), not dead
    downwind (a gybe). Exactly opposite courses count as a tack."""
    return abs(wrap_pi(from_course_rad - wind_from_rad) - wrap_pi(to_course_rad - wind_from_rad)) <= math.pi
