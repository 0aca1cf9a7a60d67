"""The safety layer's check against other vessels (pure): the commanded course's predicted path
(autopilot.safety.predicted_paths: the turn, the leeway, the loss of way in irons) against each vessel's
predicted track, sample by sample.

The course stands when its path keeps every vessel's margin (MovingObstacle.radius_m, growing with the
prediction's time) or, nearer already, comes no nearer. Otherwise the nearest sailable course that does, in 5
deg steps either way; when none does, the one that keeps farthest off. A vessel the vehicle stands on for is
not given to it until the vehicle has to act (autopilot.colregs), so rule 17's course is not steered off.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.planner.problem import MovingObstacle
from autopilot.safety import SAMPLE_S, Motion, SafetyLimits, predicted_paths

__all__ = ["TrafficVerdict", "check_traffic"]

_STEPS_RAD = np.radians(np.arange(5.0, 180.0, 5.0))
_OFFSETS_RAD = np.concatenate([[0.0], np.ravel(np.column_stack([_STEPS_RAD, -_STEPS_RAD])), [math.pi]])


@dataclasses.dataclass(frozen=True, slots=True)
class TrafficVerdict:
    course_rad: float
    changed: bool
    clearance_m: float
    """the least clearance of the course given's path from any vessel's margin (inf without vessels)"""
    mmsi: int | None = None
    """the vessel the commanded course came too near (None: it stands)"""


def check_traffic(
    *,
    motion: Motion,
    course_rad: float,
    movers: tuple[MovingObstacle, ...],
    wind_from_rad: float,
    no_go_rad: float,
    limits: SafetyLimits,
) -> TrafficVerdict:
    if not movers or not math.isfinite(course_rad):
        return TrafficVerdict(course_rad, False, math.inf)
    samples = max(1, int(round(min(limits.horizon_s, 600.0) / SAMPLE_S)))
    t = np.arange(samples + 1) * SAMPLE_S
    table = np.array([(m.x_m, m.y_m, m.vx_m_s, m.vy_m_s, m.radius_m, m.growth_m_s) for m in movers], dtype=float)
    if not np.all(np.isfinite(table)):
        return TrafficVerdict(course_rad, False, math.inf)
    now = np.hypot(*(np.asarray(motion.position_xy_m) - table[:, 0:2]).T) - table[:, 4]
    floor = np.minimum(0.0, now - 0.05)  # nearer already: come no nearer
    # Every vessel farther off than the two can close over the horizon (the prediction never speeds the boat
    # up): clear without predicting, as most frames are (the fence check does the same).
    horizon = float(t[-1])
    own_speed = max(motion.speed_m_s, limits.min_speed_m_s)
    reach = (own_speed + np.hypot(table[:, 2], table[:, 3]) + table[:, 5]) * horizon
    if np.all(now - reach >= floor):
        return TrafficVerdict(course_rad, False, float(np.min(now - reach - floor)))
    centres = table[:, None, 0:2] + table[:, None, 2:4] * t[None, :, None]  # (T, K + 1, 2)
    margin = table[:, 4:5] + table[:, 5:6] * t[None, :]  # (T, K + 1)

    def least(courses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(C,) the least clearance beyond each vessel's floor, and the vessel of it."""
        paths = predicted_paths(
            motion,
            np.repeat(courses[:, None], samples, axis=1),
            wind_from_rad=wind_from_rad,
            no_go_rad=no_go_rad,
            limits=limits,
        )
        offsets = paths[:, None] - centres[None]  # (C, T, K + 1, 2)
        gaps = np.hypot(offsets[..., 0], offsets[..., 1]) - margin[None]
        per_vessel = np.min(gaps, axis=2) - floor[None]
        return np.min(per_vessel, axis=1), np.argmin(per_vessel, axis=1)

    given, which = least(np.array([course_rad]))
    if given[0] >= 0.0:
        return TrafficVerdict(course_rad, False, float(given[0]))
    candidates = course_rad + _OFFSETS_RAD[1:]
    off_wind = np.abs(np.remainder(candidates - wind_from_rad + math.pi, 2 * math.pi) - math.pi) >= no_go_rad
    candidates = candidates[off_wind]
    values, _ = least(candidates) if len(candidates) else (np.zeros(0), None)
    ok = np.flatnonzero(values >= 0.0)
    chosen = int(ok[0]) if len(ok) else int(np.argmax(values)) if len(values) else None
    mmsi = movers[int(which[0])].mmsi
    if chosen is None or (not len(ok) and values[chosen] <= given[0]):
        return TrafficVerdict(course_rad, False, float(given[0]), mmsi)
    return TrafficVerdict(math.remainder(float(candidates[chosen]), 2 * math.pi), True, float(given[0]), mmsi)
