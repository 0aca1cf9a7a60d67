"""The safety layer: every commanded course, whatever guidance made it (the baseline, a plan, GUIDED), is
checked against the fence before it reaches the heading controller.

The check predicts the boat's path over the next `horizon_s`. The boat turns from its heading toward the
commanded course (or toward each course of a schedule in turn, when the caller gives one) at the rate its speed
gives on a turning circle of `turn_radius_m`, a conservative figure: the reference boat turns on 2.5-4 m
at best with full rudder, 7-17 m at the median of the frames its rudder is at the limit. It sails at its
mean speed over ground, at least `min_speed_m_s`, keeping its mean leeway (the angle from heading to
track over about a wave period, so a boat that waves set sideways or stop is predicted to keep drifting
so), and loses way with a time constant of `stall_s` while its heading is in the no-go zone.

The course stands when that path keeps `margin_m` from every fence wall and exclusion (or, already
closer, comes no closer). Otherwise: the course the layer chose last, while it still keeps clear; else
the nearest sailable course that does, in 5 deg steps either way; when none does, the course whose path
keeps farthest off (head to wind, where a sailboat stops, among the candidates; across a wall counts as
inside), the course it chose last while no other keeps clearly farther off.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.planner.problem import clearances

__all__ = ["Motion", "SafetyLimits", "predicted_paths", "path_clearances", "safe_course"]

SAMPLE_S = 0.5
HOLD_MARGIN_M = 0.5
"""boxed in, the course held last stays while no other keeps more than this much farther off"""
MIN_MARGIN_M = 0.5
"""the least margin the layer keeps, whatever the parameter: half the spacing of its samples at 2 m/s"""
_STEPS_RAD = np.radians(np.arange(5.0, 180.0, 5.0))
_OFFSETS_RAD = np.concatenate([np.ravel(np.column_stack([_STEPS_RAD, -_STEPS_RAD])), [math.pi]])


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Motion:
    """What the vehicle estimates of the boat now (local metres, ENU radians)."""

    position_xy_m: tuple[float, float]
    heading_rad: float
    speed_m_s: float
    """over ground"""
    leeway_rad: float
    """from the heading to the track over ground"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class SafetyLimits:
    margin_m: float
    horizon_s: float
    turn_radius_m: float = 8.0
    min_speed_m_s: float = 0.2
    stall_s: float = 5.0


def predicted_paths(
    motion: Motion, schedules_rad: np.ndarray, *, wind_from_rad: float, no_go_rad: float, limits: SafetyLimits
) -> np.ndarray:
    """(C, K + 1, 2) positions every SAMPLE_S over the horizon for C course schedules ((C, K) courses to
    steer, one per sample)."""
    schedules = np.atleast_2d(np.asarray(schedules_rad, dtype=float))
    count, samples = schedules.shape
    speed = np.full(count, max(motion.speed_m_s, limits.min_speed_m_s))
    heading = np.full(count, motion.heading_rad)
    leeway = motion.leeway_rad if math.isfinite(motion.leeway_rad) else 0.0
    decay = math.exp(-SAMPLE_S / limits.stall_s)
    paths = np.empty((count, samples + 1, 2))
    paths[:, 0] = motion.position_xy_m
    for k in range(samples):
        # The turn this sample allows at this speed: the angle of the turning circle's arc sailed.
        turn = speed * SAMPLE_S / limits.turn_radius_m
        wanted = np.remainder(schedules[:, k] - heading + math.pi, 2 * math.pi) - math.pi
        change = np.clip(wanted, -turn, turn)
        track = heading + 0.5 * change + leeway  # the chord of the arc: the samples lie on the turning circle
        heading = heading + change
        paths[:, k + 1] = paths[:, k] + (speed * SAMPLE_S)[:, None] * np.stack([np.cos(track), np.sin(track)], axis=1)
        in_irons = np.abs(np.remainder(heading - wind_from_rad + math.pi, 2 * math.pi) - math.pi) < no_go_rad
        speed = np.where(in_irons, speed * decay, speed)
    return paths


def safe_course(
    *,
    motion: Motion,
    course_rad: float,
    schedule_rad: np.ndarray | None = None,
    table: np.ndarray,
    wind_from_rad: float,
    no_go_rad: float,
    limits: SafetyLimits,
    held_course_rad: float | None = None,
) -> tuple[float, bool]:
    """(course to steer, whether the layer changed it). table: the fence as capsules
    (autopilot.planner.problem.capsule_table). schedule_rad: the courses to steer at each sample from now,
    when guidance has them (a plan); else the commanded course is held over the horizon."""
    if not len(table):
        return course_rad, False
    horizon_s = limits.horizon_s if math.isfinite(limits.horizon_s) else 15.0
    samples = max(1, int(round(min(horizon_s, 600.0) / SAMPLE_S)))
    now = float(np.min(clearances(np.asarray(motion.position_xy_m, dtype=float)[None, :], table)))
    floor = min(max(limits.margin_m, MIN_MARGIN_M), now)  # already closer than the margin: come no closer
    # Head to wind, the last resort, keeps off only by stopping: never held for its own sake (the boat would
    # lie in irons while a sailable course would do).
    held = held_course_rad
    if held is not None and abs(math.remainder(held - wind_from_rad, 2 * math.pi)) < no_go_rad:
        held = None

    def along(schedules: np.ndarray) -> np.ndarray:
        """(C, K) clearance at each predicted sample."""
        paths = predicted_paths(motion, schedules, wind_from_rad=wind_from_rad, no_go_rad=no_go_rad, limits=limits)
        return path_clearances(paths, table)

    def closest(schedules: np.ndarray) -> np.ndarray:
        return along(schedules).min(axis=1)

    if schedule_rad is None or not len(schedule_rad):
        commanded = np.full(samples, course_rad)
    else:  # the plan's courses, its last held beyond its end
        given = np.asarray(schedule_rad, dtype=float)[:samples]
        commanded = np.concatenate([given, np.full(samples - len(given), given[-1])])
    if closest(commanded[None, :])[0] >= floor:
        return course_rad, False
    if held is not None and closest(np.full((1, samples), held))[0] >= floor:
        return held, True
    candidates = course_rad + _OFFSETS_RAD
    sailable = np.abs(np.remainder(candidates - wind_from_rad + math.pi, 2 * math.pi) - math.pi) >= no_go_rad
    candidates = np.concatenate([candidates[sailable], [wind_from_rad]])
    clearance = along(np.repeat(candidates[:, None], samples, axis=1))
    ok = np.flatnonzero(clearance[:-1].min(axis=1) >= floor)
    if len(ok):
        return math.remainder(float(candidates[ok[0]]), 2 * math.pi), True
    # None keeps clear: the one that keeps farthest off (beyond a wall counts as inside).
    least = clearance.min(axis=1)
    chosen = int(np.argmax(least))
    # Keep the course chosen last unless another keeps clearly farther off: choosing afresh on every noisy
    # frame in a seaway swung the command across the wind and back, and the boat went nowhere.
    if held is not None and float(along(np.full((1, samples), held))[0].min()) >= least[chosen] - HOLD_MARGIN_M:
        return held, True
    return math.remainder(float(candidates[chosen]), 2 * math.pi), True


def path_clearances(paths_xy_m: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(C, K) the least signed clearance (signed_clearances, from each path's start) of each sample after the
    start of each of C paths ((C, K + 1, 2))."""
    count, nodes, _ = paths_xy_m.shape
    points = paths_xy_m[:, 1:].reshape(-1, 2)
    return signed_clearances(points, table, paths_xy_m[0, 0]).min(axis=1).reshape(count, nodes - 1)


def signed_clearances(points_xy_m: np.ndarray, table: np.ndarray, origin_xy_m: np.ndarray) -> np.ndarray:
    """(P, M) distance from each point to each capsule's edge, negative inside a capsule and on the far
    side of a wall (radius 0) from `origin_xy_m`, the boat's side, where the point lies along the wall: so a
    path that crosses a fence wall ranks below one that only comes near it (planner.problem.clearances
    keeps a wall's distance unsigned). A boat already on the wrong side of a wall is steered away from it
    by this too (left as it is: the fence breach's RTL then fights the layer)."""
    distance = clearances(points_xy_m, table)
    a, b = table[None, :, 0:2], table[None, :, 2:4]
    along = b - a

    def side(point: np.ndarray) -> np.ndarray:
        return np.sign(along[..., 0] * (point[..., 1] - a[..., 1]) - along[..., 1] * (point[..., 0] - a[..., 0]))

    points = np.asarray(points_xy_m, dtype=float).reshape(-1, 1, 2)
    length2 = np.maximum(np.sum(along**2, axis=-1), 1e-12)
    t = np.sum((points - a) * along, axis=-1) / length2
    crossed = (table[None, :, 4] == 0.0) & (side(points) * side(origin_xy_m.reshape(1, 1, 2)) < 0) & (t >= 0) & (t <= 1)
    return np.where(crossed, -distance, distance)
