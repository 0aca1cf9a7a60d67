"""Manoeuvre announcements: "Tack" or "Gybe" when the commanded course, whatever guidance made it, takes
the other side of the wind (committed: COMMITTED_RAD off head to wind and dead downwind), as the results
count the boat's."""

from __future__ import annotations

import math
from typing import NamedTuple

from autopilot.core.state import VehicleState
from autopilot.estimation import Estimate
from sailcommon.manoeuvres import COMMITTED_RAD, through_bow, wind_side

__all__ = ["Sides", "announced_manoeuvre"]


class Sides(NamedTuple):
    """The side of the wind the commanded course holds now, the course that last held one, and the
    manoeuvre to announce (None: none)."""

    course_side: int
    committed_course_rad: float | None
    manoeuvre: str | None


def announced_manoeuvre(state: VehicleState, course_rad: float, estimate: Estimate) -> Sides:
    unchanged = Sides(state.course_side, state.committed_course_rad, None)
    if estimate.true_wind_xy_m_s is None:
        return unchanged
    wind_from = estimate.true_wind_toward_rad + math.pi
    side = wind_side(course_rad, wind_from, committed_rad=COMMITTED_RAD)
    if side == 0:
        return unchanged
    before_side, before_course = state.course_side, state.committed_course_rad
    if not before_side:
        # No course commanded yet: the boat's own heading is the side it is on (as the results count it),
        # so a first course across the wind is announced as the tack or gybe it is.
        before_side = wind_side(estimate.yaw_rad, wind_from, committed_rad=COMMITTED_RAD)
        before_course = estimate.yaw_rad
    manoeuvre = None
    if before_side and side != before_side and before_course is not None:
        manoeuvre = "Tack" if through_bow(before_course, course_rad, wind_from) else "Gybe"
    return Sides(side, course_rad, manoeuvre)
