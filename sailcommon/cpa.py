"""The closest point of approach between two vessels on steady courses: one function, for the vehicle's
tracking, the ground station's display and the runner's rule monitor."""

from __future__ import annotations

import math

__all__ = ["cpa_tcpa"]

_STILL_M2_S2 = 1e-12
"""relative speeds below 1 um/s: the range stays as it is"""


def cpa_tcpa(relative_xy_m: tuple[float, float], relative_velocity_m_s: tuple[float, float]) -> tuple[float, float]:
    """(CPA m, TCPA s) of a target at relative_xy_m (target minus own, any plane frame) moving at
    relative_velocity_m_s (target's minus own). TCPA is negative when the closest point is past; the CPA is
    then the range now (they are opening). Relative motion too slow to measure: (range, 0)."""
    rx, ry = relative_xy_m
    vx, vy = relative_velocity_m_s
    speed2 = vx * vx + vy * vy
    if not speed2 > _STILL_M2_S2:
        return math.hypot(rx, ry), 0.0
    tcpa = -(rx * vx + ry * vy) / speed2
    if tcpa <= 0.0:
        return math.hypot(rx, ry), tcpa
    return math.hypot(rx + vx * tcpa, ry + vy * tcpa), tcpa
