"""What a planner is asked and what it answers."""

from __future__ import annotations

import bisect
import dataclasses
import functools
import math

import numpy as np
import numpy.typing as npt

__all__ = [
    "CircleObstacle",
    "WallObstacle",
    "MovingObstacle",
    "mover_table",
    "mover_clearances",
    "Obstacle",
    "PlanRequest",
    "Plan",
    "capsule_table",
    "clearances",
    "clearance_along",
    "clearance_along_table",
    "path_clearance",
    "path_clearances",
    "padded_obstacles",
    "constraint_violation",
]

_FAR_M = 1e5  # unused obstacle slots live here, with radius 0


@dataclasses.dataclass(frozen=True, slots=True)
class CircleObstacle:
    x_m: float
    y_m: float
    radius_m: float


@dataclasses.dataclass(frozen=True, slots=True)
class WallObstacle:
    """A fence edge from a to b, no thickness: the boat keeps its margin from it on either side (so an
    inclusion zone's edges keep it in, an exclusion polygon's edges keep it out)."""

    ax_m: float
    ay_m: float
    bx_m: float
    by_m: float


Obstacle = CircleObstacle | WallObstacle


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class MovingObstacle:
    """Another vessel on its predicted track (autopilot.traffic): at (x_m, y_m) when the plan starts, moving at
    (vx_m_s, vy_m_s). The boat keeps radius_m plus growth_m_s for every second of prediction from the segment
    from the vessel to ahead_m in front of it (along its track): a vessel the boat must give way to gets a long
    ahead_m, so a path that crosses its bow is not clear and the boat passes astern (COLREG rules 12-16)."""

    mmsi: int
    x_m: float
    y_m: float
    vx_m_s: float
    vy_m_s: float
    radius_m: float
    growth_m_s: float = 0.0
    """the margin's growth with the prediction's time: a track predicted further is less certain"""
    ahead_m: float = 0.0


def mover_table(movers: tuple[MovingObstacle, ...]) -> np.ndarray:
    """(T, 8) rows (x, y, vx, vy, ahead_x, ahead_y, radius, growth): the vessel's bow extension as a vector
    along its velocity (none when it lies still)."""
    rows = []
    for m in movers:
        speed = math.hypot(m.vx_m_s, m.vy_m_s)
        ux, uy = (m.vx_m_s / speed, m.vy_m_s / speed) if speed > 1e-6 else (0.0, 0.0)
        rows.append((m.x_m, m.y_m, m.vx_m_s, m.vy_m_s, ux * m.ahead_m, uy * m.ahead_m, m.radius_m, m.growth_m_s))
    return np.array(rows, dtype=float).reshape((-1, 8))


def mover_clearances(xy_m: np.ndarray, t_s: np.ndarray, movers: np.ndarray) -> np.ndarray:
    """(..., T) the least clearance of each polyline (..., N + 1, 2), at times t_s (N + 1,) from the plan's
    start, from each vessel (mover_table rows), over the whole of each segment: exact, not sampled. Both move
    linearly over a segment, so the path relative to the vessel is a segment too, and its distance from the
    vessel's capsule (itself to ahead_m before it) is a distance between two segments; the margin it must
    keep is the one at the segment's end (the larger)."""
    if not len(movers):
        return np.full((*xy_m.shape[:-2], 0), math.inf)
    result = np.empty((*xy_m.shape[:-2], len(movers)))
    t = np.asarray(t_s, dtype=float)
    for j, (x, y, vx, vy, ax, ay, radius, growth) in enumerate(movers):
        centre = np.stack([x + vx * t, y + vy * t], axis=-1)  # (N + 1, 2)
        relative = xy_m - centre
        table = np.array([[0.0, 0.0, ax, ay, radius]])
        per_segment = path_clearances(relative, table)[..., 0] - growth * t[1:]
        result[..., j] = np.min(per_segment, axis=-1)
    return result


def capsule_table(obstacles: tuple[Obstacle, ...]) -> np.ndarray:
    """(M, 5) rows (ax, ay, bx, by, radius): every obstacle as the set of points within radius of a
    segment (a circle is a segment of zero length, a wall one of zero radius)."""
    rows = [
        (o.x_m, o.y_m, o.x_m, o.y_m, o.radius_m)
        if isinstance(o, CircleObstacle)
        else (o.ax_m, o.ay_m, o.bx_m, o.by_m, 0.0)
        for o in obstacles
    ]
    return np.array(rows, dtype=float).reshape((-1, 5))


def clearances(points_xy_m: npt.ArrayLike, table: np.ndarray) -> np.ndarray:
    """(P, M) distance from each point to each capsule's edge (negative inside)."""
    points = np.asarray(points_xy_m, dtype=float).reshape((-1, 2))
    px, py = points[:, 0:1], points[:, 1:2]
    qx, qy = px - table[:, 0], py - table[:, 1]
    dx, dy = table[:, 2] - table[:, 0], table[:, 3] - table[:, 1]
    if np.any(dx) or np.any(dy):  # some walls: the nearest point of each segment
        t = np.clip((qx * dx + qy * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0.0, 1.0)
        qx, qy = qx - t * dx, qy - t * dy
    return np.sqrt(qx * qx + qy * qy) - table[:, 4]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PlanRequest:
    x_m: float
    y_m: float
    yaw_rad: float
    """heading, ENU"""
    surge_m_s: float
    sway_m_s: float
    wind_xy_m_s: tuple[float, float]
    """true wind estimate, blowing toward"""
    goal_xy_m: tuple[float, float]
    next_goal_xy_m: tuple[float, float] | None = None
    obstacles: tuple[Obstacle, ...] = ()
    movers: tuple[MovingObstacle, ...] = ()
    """other vessels on their predicted tracks (the bounded planner keeps clear of them; the others leave
    them to the safety layer)"""
    no_go_rad: float = dataclasses.field(kw_only=True)
    """half-angle of the no-go zone: no course closer to the wind (the vehicle's NAV_NOGO_RAD)"""
    course_ref_rad: float | None = None
    """the course the vehicle commands now (None: none yet): a tack it has begun toward it is finished"""
    use_envelope: bool = False
    """plan with the helm's envelope (autopilot.envelope): the polar speed times what the boat makes good"""
    sea_motion_rad_s: float = 0.0
    """the boat's RMS roll and pitch rate (autopilot.envelope): how rough the sea is, for the helm's envelope"""
    hold_evidence: tuple[tuple[float, float, float], ...] = ()
    """per envelope bin (seconds held, mean square course error rad^2, mean speed made good m/s): the
    vehicle's own record"""
    hold_limit_rad: float = math.inf
    """with the envelope, leave out courses held worse than this RMS (NAV_HOLD_RMS; inf: keep them all)"""

    @property
    def speed_m_s(self) -> float:
        return math.hypot(self.surge_m_s, self.sway_m_s)


@dataclasses.dataclass(frozen=True, slots=True)
class Plan:
    t_s: np.ndarray
    """times from the start of planning"""
    xy_m: np.ndarray
    """(N + 1, 2) positions"""
    course_rad: np.ndarray
    """(N,) the heading (course) to hold over each interval"""
    success: bool
    status: str
    solve_s: float
    solves: int = 1
    """guesses solved"""
    duals: tuple[int, np.ndarray] | None = None
    """(the solver's obstacle slots, its constraint multipliers): the polar planner warm-starts the next plan"""
    held_bins: tuple[bool, ...] | None = None
    """the helm envelope's bins (autopilot.envelope.ENVELOPE_TWA_DEG) the plan kept to (None: no envelope)"""
    envelope_relaxed: bool = False
    """no held course led toward the goal, so the plan used the whole polar"""

    def interval_at(self, elapsed_s: float) -> int:
        """The interval the time falls in (the first before the start, the last after the end)."""
        # bisect_right is searchsorted(side="right") (NaN too: past the end); numpy's scalar clip was a tenth
        # of the core's frame (issue 23)
        return min(max(bisect.bisect_right(self.t_s, elapsed_s) - 1, 0), len(self.course_rad) - 1)

    def course_at(self, elapsed_s: float) -> float:
        return float(self.course_rad[self.interval_at(elapsed_s)])


def clearance_along(xy_m: np.ndarray, obstacles: tuple[Obstacle, ...], *, samples_per_segment: int = 20) -> float:
    """The smallest distance from the continuous polyline to any obstacle edge (negative inside)."""
    if not obstacles:
        return math.inf
    return clearance_along_table(xy_m, capsule_table(obstacles), samples_per_segment=samples_per_segment)


def clearance_along_table(xy_m: np.ndarray, table: np.ndarray, *, samples_per_segment: int = 20) -> float:
    """clearance_along for obstacles already as capsules (capsule_table): a caller that asks every frame
    builds the table once."""
    if not len(table):
        return math.inf
    fractions = _fractions(samples_per_segment)
    points = xy_m[:-1, None, :] * (1 - fractions[None, :, None]) + xy_m[1:, None, :] * fractions[None, :, None]
    points = np.concatenate([points.reshape(-1, 2), xy_m[-1:]])
    return float(np.min(clearances(points, table)))


@functools.lru_cache(maxsize=4)
def _fractions(samples: int) -> np.ndarray:
    # asked for every frame a plan is flown near a fence; linspace alone was 5 us of it
    fractions = np.linspace(0.0, 1.0, samples, endpoint=False)
    fractions.flags.writeable = False
    return fractions


def padded_obstacles(obstacles: tuple[Obstacle, ...], capacity: int) -> np.ndarray:
    """(capacity, 3) rows of (x, y, radius) of the circles, for a solver built for `capacity` circles (the
    paper's formulation knows circles only); spare rows harmless."""
    circles = tuple(o for o in obstacles if isinstance(o, CircleObstacle))
    if len(circles) > capacity:
        raise ValueError(f"at most {capacity} obstacles, got {len(circles)}")
    table = np.tile([_FAR_M, _FAR_M, 0.0], (capacity, 1))
    for i, o in enumerate(circles):
        table[i] = (o.x_m, o.y_m, o.radius_m)
    return table


def constraint_violation(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> float:
    """The largest amount by which any constraint is outside its bounds (0 when all hold)."""
    return float(np.max(np.concatenate([[0.0], lower - values, values - upper])))


def path_clearances(xy_m: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(..., N, M) the exact distance from each segment of each polyline (..., N + 1, 2) to each capsule's
    edge: minus the radius where a segment crosses the capsule's axis, negative inside. Exact, not sampled:
    the distance between two segments that do not cross is the least of the four end-to-segment distances
    (a circle's axis is a point: one)."""
    p0, p1 = xy_m[..., :-1, None, :], xy_m[..., 1:, None, :]
    a, b, radius = table[:, 0:2], table[:, 2:4], table[:, 4]
    result = _to_segment(a, p0, p1)
    walls = np.flatnonzero(np.any(table[:, 0:2] != table[:, 2:4], axis=1))
    if len(walls):
        a, b = a[walls], b[walls]
        ends = np.minimum.reduce(
            [result[..., walls], _to_segment(b, p0, p1), _to_segment(p0, a, b), _to_segment(p1, a, b)]
        )
        crossing = (_orientation(p0, p1, a) * _orientation(p0, p1, b) < 0) & (
            _orientation(a, b, p0) * _orientation(a, b, p1) < 0
        )
        result[..., walls] = np.where(crossing, 0.0, ends)
    return result - radius


def _to_segment(point: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    ax, ay = end[..., 0] - start[..., 0], end[..., 1] - start[..., 1]
    px, py = point[..., 0] - start[..., 0], point[..., 1] - start[..., 1]
    t = np.clip((px * ax + py * ay) / np.maximum(ax * ax + ay * ay, 1e-12), 0.0, 1.0)
    return np.sqrt((px - t * ax) ** 2 + (py - t * ay) ** 2)


def _orientation(o: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    return np.sign(
        (q[..., 0] - o[..., 0]) * (r[..., 1] - o[..., 1]) - (q[..., 1] - o[..., 1]) * (r[..., 0] - o[..., 0])
    )


def path_clearance(xy_m: np.ndarray, table: np.ndarray) -> np.ndarray | float:
    """The smallest exact distance from each polyline (..., N + 1, 2) to any capsule's edge (inf without
    capsules): a float for one polyline, an array for several."""
    if not len(table):
        return math.inf if xy_m.ndim == 2 else np.full(xy_m.shape[:-2], math.inf)
    least = np.min(path_clearances(xy_m, table), axis=(-2, -1))
    return float(least) if xy_m.ndim == 2 else least
