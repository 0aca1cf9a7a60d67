"""The safety layer: every commanded course, whatever guidance made it (the baseline, a plan, GUIDED), is
checked against the fence before it reaches the heading controller.

The check predicts the boat's path over the next `horizon_s`. The boat turns from its heading toward the
commanded course (or toward each course of a schedule in turn, when the caller gives one) at the rate its speed
gives on a turning circle of `turn_radius_m`, a conservative figure: the reference boat turns on 2.5-4 m
at best with full rudder, 7-17 m at the median of the frames its rudder is at the limit. It sails at its
mean speed over ground, at least `min_speed_m_s`, keeping its mean leeway (the angle from heading to
track over about a wave period, so a boat that waves set sideways or stop is predicted to keep drifting
so), and loses way with a time constant of `stall_s` while its heading is in the no-go zone.

The fence is given as zones (`Zones`: polygons and circles, each an inclusion or an exclusion). The
clearance of a path segment from a zone is its signed distance: the exact distance from the segment to
the zone's edge when the whole segment is on the allowed side (inside an inclusion zone, outside an
exclusion zone: the even-odd rule of autopilot.mission.point_in_polygon, the test the vehicle's breach
check makes), else at most 0 (a segment leaves the allowed region iff some point of it is on the wrong
side; its value is then the depth of its deepest end or middle). So a concave fence is judged by where
the path really goes, not from the boat's side of each wall's line. A bare capsule table (walls with no
zone, planner.problem.capsule_table) is still judged from the boat's side of each wall.

On the allowed side of every zone, the course stands when its path keeps `margin_m` from every fence
wall and exclusion (or, already closer, comes no closer). Otherwise: the course the layer chose last,
while it still keeps clear; else the nearest sailable course that does, in 5 deg steps either way; when
none does, the course whose path keeps farthest off (head to wind, where a sailboat stops, among the
candidates), the course it chose last while no other keeps clearly farther off (`Guard.CLOSEST`). When
every course touches the fence, even turning on the boat's best circle (`best_turn_radius_m`), no course is
safe: if the boat left to itself (`held_path`: HOLD's sail eased and rudder centred) stops short of the
fence, `Guard.NO_SAFE_COURSE` (the vehicle holds and says so); else `Guard.UNAVOIDABLE` (the vehicle steers
the farthest-off course: holding would drift it onto the fence; a layer that held whenever every course
touched on the 8 m circle drifted the boat into the obstacle of the gusty reach and into the exclusion polygon
of tests/test_autopilot_core.py, where steering on kept it out).

On the wrong side of a zone (outside an inclusion zone, inside an exclusion), the way back in is not a
crossing to avoid but the way to go (`Guard.RETURNING`): the commanded course stands while its path is
back on the allowed side (and stays there) no later than `RETURN_SLACK_S` after the soonest sailable
course's, and keeps clear of the other zones; else the held course on the same terms; else, of the
sailable courses from the bearing of the nearest point of the zone's edge outward in 5 deg steps, the
one back soonest (far out, the one that ends least deep). An RTL (the fence breach's action) toward a
home inside the fence is such a course, so the layer and RTL agree.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from autopilot.mission import points_in_polygon
from autopilot.planner.problem import clearances
from autopilot.planner.problem import path_clearances as segment_clearances

__all__ = [
    "Guard",
    "Motion",
    "SafetyLimits",
    "Verdict",
    "Zones",
    "check_course",
    "held_path",
    "path_clearances",
    "predicted_paths",
    "safe_course",
    "zone_clearances",
    "zone_path_clearances",
]

SAMPLE_S = 0.5
HOLD_MARGIN_M = 0.5
"""boxed in, the course held last stays while no other keeps more than this much farther off"""
MIN_MARGIN_M = 0.5
"""the least margin the layer keeps, whatever the parameter: half the spacing of its samples at 2 m/s"""
RETURN_SLACK_S = 5.0
"""on the wrong side of a zone, the commanded (or held) course stands while its path is back this little
later than the soonest course's"""
MAX_SPEED_M_S = 50.0
"""a faster speed estimate is taken as this (the prediction stays finite)"""
MAX_ABS_XY_M = 1e7
"""a position farther from the local origin than this is refused (no local frame reaches so far)"""
_TOLERANCE_M = 1e-9
_NO_TABLE = np.zeros((0, 5))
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
    best_turn_radius_m: float = 3.0
    """the turning circle the boat manages at best (the reference boat: 2.5-4 m with full rudder): no safe
    course is claimed only when no course keeps off the fence even turning on it"""


@dataclasses.dataclass(frozen=True, slots=True, eq=False)
class Zones:
    """The fence's zones in local metres, each with its allowed side (inside an inclusion zone, outside an
    exclusion zone). polygons: ((V, 2) vertices in either order, inclusion); circles: (N, 4) rows (x, y,
    radius, 1 for an inclusion circle, 0 for an exclusion one)."""

    polygons: tuple[tuple[np.ndarray, bool], ...] = ()
    circles: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 4)))

    @staticmethod
    def of(
        *,
        circles: Sequence[tuple[float, float, float, bool]] = (),
        polygons: Sequence[tuple[Sequence[tuple[float, float]], bool]] = (),
    ) -> Zones:
        """From the fields of autopilot.mission.LocalFence: circles (x, y, radius, inclusion), polygons
        (vertices, inclusion). A polygon of fewer than 3 vertices has no inside: it is left out (the fence's
        validation refuses it)."""
        shapes = ((np.asarray(v, dtype=float).reshape(-1, 2), bool(inclusion)) for v, inclusion in polygons)
        return Zones(
            polygons=tuple((v, inclusion) for v, inclusion in shapes if len(v) >= 3),
            circles=np.array([(x, y, r, 1.0 if inc else 0.0) for x, y, r, inc in circles], dtype=float).reshape(-1, 4),
        )

    def __len__(self) -> int:
        return len(self.polygons) + len(self.circles)

    def finite(self) -> bool:
        return bool(np.all(np.isfinite(self.circles))) and all(bool(np.all(np.isfinite(v))) for v, _ in self.polygons)


class Guard(enum.Enum):
    """What the layer made of a commanded course."""

    CLEAR = "clear"
    """the course stands: its path keeps the margin (or, closer already, comes no closer)"""
    STEERED = "steered"
    """replaced by the held or the nearest sailable course that keeps clear"""
    CLOSEST = "closest"
    """no course keeps the margin: the one that keeps farthest off (some course keeps off the fence, at least
    turning on the boat's best circle)"""
    RETURNING = "returning"
    """the boat is on the wrong side of a zone: the course back to the allowed side"""
    NO_SAFE_COURSE = "no safe course"
    """every course is predicted to touch the fence, even turning on the boat's best circle, and the boat left
    to itself (held_path: HOLD's sail eased, rudder centred) stops short of it: the vehicle should hold and say
    so (the course given keeps farthest off)"""
    UNAVOIDABLE = "unavoidable"
    """every course is predicted to touch the fence and so is the boat left to itself (or, on the wrong side of
    a zone, every way back runs into another): the course that keeps farthest off, which the vehicle should
    steer (holding would drift onto the fence)"""
    REFUSED = "refused"
    """the inputs cannot be judged (not finite, or out of range): `reason` says which"""


@dataclasses.dataclass(frozen=True, slots=True)
class Verdict:
    course_rad: float
    """always finite: the course to steer (refused: the commanded course, else the heading, else 0)"""
    changed: bool
    """whether the layer changed the commanded course (True when refused)"""
    guard: Guard
    clearance_m: float
    """the least signed clearance along the path of the course given (negative beyond a fence; NaN when
    refused, inf without a fence); a bound below it when the boat is farther from every edge than it can sail
    over the horizon (then no path is predicted)"""
    reason: str = ""


def predicted_paths(
    motion: Motion, schedules_rad: np.ndarray, *, wind_from_rad: float, no_go_rad: float, limits: SafetyLimits
) -> np.ndarray:
    """(C, K + 1, 2) positions every SAMPLE_S over the horizon for C course schedules ((C, K) courses to
    steer, one per sample)."""
    schedules = np.atleast_2d(np.asarray(schedules_rad, dtype=float))
    count, samples = schedules.shape
    if count == 1:  # the course commanded, checked at every frame: the same arithmetic on Python floats
        return _predicted_path(
            motion, schedules[0].tolist(), wind_from_rad=wind_from_rad, no_go_rad=no_go_rad, limits=limits
        )[None]
    speed = np.full(count, max(motion.speed_m_s, limits.min_speed_m_s))
    heading = np.full(count, motion.heading_rad)
    leeway = motion.leeway_rad if math.isfinite(motion.leeway_rad) else 0.0
    decay = math.exp(-SAMPLE_S / limits.stall_s)
    # x and y apart, and minimum/maximum for clip: the same arithmetic as on the stacked pairs, without
    # numpy's per-call overhead, which was most of the baseline's frame (issue 23: 3 of 5 s in the channel).
    xs, ys = np.empty((count, samples + 1)), np.empty((count, samples + 1))
    xs[:, 0], ys[:, 0] = motion.position_xy_m
    for k in range(samples):
        # The turn this sample allows at this speed: the angle of the turning circle's arc sailed.
        turn = speed * SAMPLE_S / limits.turn_radius_m
        wanted = np.remainder(schedules[:, k] - heading + math.pi, 2 * math.pi) - math.pi
        change = np.minimum(np.maximum(wanted, -turn), turn)
        track = heading + 0.5 * change + leeway  # the chord of the arc: the samples lie on the turning circle
        heading = heading + change
        step = speed * SAMPLE_S
        xs[:, k + 1] = xs[:, k] + step * np.cos(track)
        ys[:, k + 1] = ys[:, k] + step * np.sin(track)
        in_irons = np.abs(np.remainder(heading - wind_from_rad + math.pi, 2 * math.pi) - math.pi) < no_go_rad
        speed = np.where(in_irons, speed * decay, speed)
    return np.stack([xs, ys], axis=-1)


def _predicted_path(
    motion: Motion, schedule_rad: list[float], *, wind_from_rad: float, no_go_rad: float, limits: SafetyLimits
) -> np.ndarray:
    """predicted_paths for one schedule, sample by sample in floats: numpy's per-call overhead on arrays of
    one was 95 % of the baseline's frame in the channel (issue 23). The same operations in the same order
    (math's sin, cos and exp are the C library's, as numpy's are here: tests/test_safety.py holds the two
    equal), so the paths are the same to the bit."""
    speed = max(motion.speed_m_s, limits.min_speed_m_s)
    heading = motion.heading_rad
    leeway = motion.leeway_rad if math.isfinite(motion.leeway_rad) else 0.0
    decay = math.exp(-SAMPLE_S / limits.stall_s)
    two_pi, radius = 2 * math.pi, limits.turn_radius_m
    x, y = motion.position_xy_m
    path = [(x, y)]
    for course in schedule_rad:
        turn = speed * SAMPLE_S / radius
        wanted = (course - heading + math.pi) % two_pi - math.pi
        change = min(max(wanted, -turn), turn)
        track = heading + 0.5 * change + leeway
        heading = heading + change
        step = speed * SAMPLE_S
        x, y = x + step * math.cos(track), y + step * math.sin(track)
        path.append((x, y))
        if abs((heading - wind_from_rad + math.pi) % two_pi - math.pi) < no_go_rad:
            speed = speed * decay
    return np.array(path)


def held_path(motion: Motion, *, wind_from_rad: float, samples: int, limits: SafetyLimits) -> np.ndarray:
    """(2, K + 1, 2) the paths of the boat left to itself (HOLD: sail eased, rudder centred) every SAMPLE_S: its
    heading kept, its way (along its track, heading + leeway) lost with the time constant stall_s; then the same
    drifting downwind at min_speed_m_s as well (a sailboat cannot stop: it lies to the wind and drifts). It stops
    short only if both do: the drift builds up slowly, and a drift away from the fence is not counted on."""
    t = np.arange(samples + 1) * SAMPLE_S
    way = max(motion.speed_m_s, 0.0) * limits.stall_s * (1.0 - np.exp(-t / limits.stall_s))
    leeway = motion.leeway_rad if math.isfinite(motion.leeway_rad) else 0.0
    track, downwind = motion.heading_rad + leeway, wind_from_rad + math.pi
    x = motion.position_xy_m[0] + way * math.cos(track)
    y = motion.position_xy_m[1] + way * math.sin(track)
    drift = limits.min_speed_m_s * t
    drifting = np.stack([x + drift * math.cos(downwind), y + drift * math.sin(downwind)], axis=1)
    return np.stack([np.stack([x, y], axis=1), drifting])


def safe_course(**arguments: Any) -> tuple[float, bool]:
    """(course to steer, whether the layer changed it): check_course (the same keyword arguments) without
    the verdict's kind (the course is always finite; a refusal counts as changed)."""
    verdict = check_course(**arguments)
    return verdict.course_rad, verdict.changed


def check_course(
    *,
    motion: Motion,
    course_rad: float,
    schedule_rad: np.ndarray | None = None,
    table: np.ndarray = _NO_TABLE,
    zones: Zones | None = None,
    wind_from_rad: float,
    no_go_rad: float,
    limits: SafetyLimits,
    held_course_rad: float | None = None,
) -> Verdict:
    """The layer's verdict on a commanded course (the module's docstring says how). zones: the fence (the
    vehicle's); table: obstacles as bare capsules (autopilot.planner.problem.capsule_table), walls judged
    from the boat's side. schedule_rad: the courses to steer at each sample from now, when guidance has them
    (a plan); else the commanded course is held over the horizon. Never raises: inputs it cannot judge give
    Guard.REFUSED."""
    zones = Zones() if zones is None else zones
    table = np.asarray(table, dtype=float).reshape(-1, 5)
    why = _refusal(motion, course_rad, schedule_rad, table, zones, wind_from_rad, no_go_rad, limits)
    if why is not None:
        fallback = next((c for c in (course_rad, motion.heading_rad) if _is_finite(c)), 0.0)
        return Verdict(math.remainder(float(fallback), 2 * math.pi), True, Guard.REFUSED, math.nan, why)
    if not len(table) and not len(zones):
        return Verdict(course_rad, False, Guard.CLEAR, math.inf)
    motion = dataclasses.replace(motion, speed_m_s=min(motion.speed_m_s, MAX_SPEED_M_S))
    no_go = min(no_go_rad, math.pi)
    horizon_s = limits.horizon_s if math.isfinite(limits.horizon_s) else 15.0
    samples = max(1, int(round(min(horizon_s, 600.0) / SAMPLE_S)))
    position = np.asarray(motion.position_xy_m, dtype=float)[None, :]
    zone_now = zone_clearances(position, zones)[0]
    wrong = zone_now < 0.0
    table_now = float(np.min(clearances(position, table))) if len(table) else math.inf
    now = min(table_now, float(np.min(zone_now[~wrong], initial=math.inf)))
    floor = min(max(limits.margin_m, MIN_MARGIN_M), now)  # already closer than the margin: come no closer
    # Head to wind, the last resort, keeps off only by stopping: never held for its own sake (the boat would
    # lie in irons while a sailable course would do).
    held = held_course_rad if held_course_rad is not None and math.isfinite(held_course_rad) else None
    if held is not None and _in_no_go(np.array([held]), wind_from_rad, no_go)[0]:
        held = None

    def along(schedules: np.ndarray, *, at_best: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(C, K) clearance at each predicted sample from the table and the zones the boat is on the allowed
        side of; (C, K) from the zones it is beyond (inf when none). at_best: turning on the boat's best
        circle."""
        turning = dataclasses.replace(limits, turn_radius_m=min(limits.turn_radius_m, limits.best_turn_radius_m))
        paths = predicted_paths(
            motion, schedules, wind_from_rad=wind_from_rad, no_go_rad=no_go, limits=turning if at_best else limits
        )
        per_zone = zone_path_clearances(paths, zones)
        others = per_zone[..., ~wrong].min(axis=-1, initial=math.inf)
        if len(table):
            others = np.minimum(others, path_clearances(paths, table))
        return others, per_zone[..., wrong].min(axis=-1, initial=math.inf)

    def steady(course: float) -> np.ndarray:
        return np.full((1, samples), course)

    if schedule_rad is None or not len(schedule_rad):
        commanded = np.full(samples, course_rad)
    else:  # the plan's courses, its last held beyond its end
        given = np.asarray(schedule_rad, dtype=float)[:samples]
        commanded = np.concatenate([given, np.full(samples - len(given), given[-1])])
    if np.any(wrong):
        return _returning(
            along,
            commanded=(course_rad, commanded[None, :]),
            held=None if held is None else (held, steady(held)),
            bearing_rad=_toward_allowed(position[0], zones, int(np.argmin(zone_now)), motion.heading_rad),
            depth_m=float(np.min(zone_now)),
            floor=floor,
            samples=samples,
            wind_from_rad=wind_from_rad,
            no_go_rad=no_go,
        )
    # Farther from every edge than the boat can sail over the horizon (it never speeds up: no step is longer
    # than the first), so no course can come within the margin: clear without predicting (most frames in
    # open water; a clearance is 1-Lipschitz along the path, and crossing an edge means coming to it first).
    reach_m = max(motion.speed_m_s, limits.min_speed_m_s) * SAMPLE_S * samples
    if now - reach_m >= floor - _TOLERANCE_M:
        return Verdict(course_rad, False, Guard.CLEAR, now - reach_m)
    least_commanded = float(along(commanded[None, :])[0].min())
    if least_commanded >= floor - _TOLERANCE_M:
        return Verdict(course_rad, False, Guard.CLEAR, least_commanded)
    if held is not None:
        least_held = float(along(steady(held))[0].min())
        if least_held >= floor - _TOLERANCE_M:
            return Verdict(held, True, Guard.STEERED, least_held)
    candidates = course_rad + _OFFSETS_RAD
    candidates = np.concatenate([candidates[~_in_no_go(candidates, wind_from_rad, no_go)], [wind_from_rad]])
    least = along(np.repeat(candidates[:, None], samples, axis=1))[0].min(axis=1)
    ok = np.flatnonzero(least[:-1] >= floor - _TOLERANCE_M)
    if len(ok):
        return Verdict(math.remainder(float(candidates[ok[0]]), 2 * math.pi), True, Guard.STEERED, float(least[ok[0]]))
    # None keeps clear: the one that keeps farthest off (beyond a wall counts as inside).
    chosen = int(np.argmax(least))
    course, value = float(candidates[chosen]), float(least[chosen])
    # Keep the course chosen last unless another keeps clearly farther off: choosing afresh on every noisy
    # frame in a seaway swung the command across the wind and back, and the boat went nowhere.
    if held is not None:
        least_held = float(along(steady(held))[0].min())
        if least_held >= value - HOLD_MARGIN_M:
            course, value = held, least_held
    # No safe course: every course touches the fence, even turning on the boat's best circle. Then the boat
    # left to itself (HOLD) is the answer only where it stops short of the fence.
    guard = Guard.CLOSEST
    if value <= 0.0 and not np.any(
        along(np.repeat(candidates[:, None], samples, axis=1), at_best=True)[0].min(axis=1) > 0.0
    ):
        left = held_path(motion, wind_from_rad=wind_from_rad, samples=samples, limits=limits)
        left_least = float(zone_path_clearances(left, zones).min(initial=math.inf))
        if len(table):
            left_least = min(left_least, float(path_clearances(left, table).min()))
        guard = Guard.NO_SAFE_COURSE if left_least > 0.0 else Guard.UNAVOIDABLE
    return Verdict(math.remainder(course, 2 * math.pi), True, guard, value)


def _returning(
    along: Callable[..., tuple[np.ndarray, np.ndarray]],
    *,
    commanded: tuple[float, np.ndarray],
    held: tuple[float, np.ndarray] | None,
    bearing_rad: float,
    depth_m: float,
    floor: float,
    samples: int,
    wind_from_rad: float,
    no_go_rad: float,
) -> Verdict:
    """The boat is on the wrong side of a zone: the course back (the module's docstring)."""
    candidates = bearing_rad + np.concatenate([[0.0], _OFFSETS_RAD])
    sailable = ~_in_no_go(candidates, wind_from_rad, no_go_rad)
    candidates = candidates[sailable] if np.any(sailable) else candidates
    others, back = along(np.repeat(candidates[:, None], samples, axis=1))
    kept = others.min(axis=1)
    keeps = kept >= floor - _TOLERANCE_M
    if not np.any(keeps):  # the other zones' margin cannot be kept: any course that does not touch them
        floor = 0.0
        keeps = kept > floor
    if not np.any(keeps):  # none keeps off as the layer predicts: those that do turning on the best circle
        keeps = along(np.repeat(candidates[:, None], samples, axis=1), at_best=True)[0].min(axis=1) > 0.0
    if not np.any(keeps):
        chosen = int(np.argmax(kept))
        return Verdict(
            math.remainder(float(candidates[chosen]), 2 * math.pi),
            True,
            Guard.UNAVOIDABLE,
            float(min(kept[chosen], back[chosen].min())),
        )
    back_s = _back_samples(back) * SAMPLE_S
    soonest = float(np.min(back_s[keeps]))
    gain = back[:, -1] - depth_m  # how much less deep each path ends
    best_gain = float(np.max(gain[keeps]))
    options = [(commanded, False)] + ([(held, True)] if held is not None else [])
    for (course, schedule), changed in options:
        own_others, own_back = along(schedule)
        if float(own_others.min()) < floor - _TOLERANCE_M:
            continue
        if math.isfinite(soonest):
            soon_enough = float(_back_samples(own_back)[0]) * SAMPLE_S <= soonest + RETURN_SLACK_S
        else:  # none is back by the horizon's end: it must end at least half as much less deep as the best
            soon_enough = best_gain > 0.0 and float(own_back[0, -1]) - depth_m >= 0.5 * best_gain
        if soon_enough:
            least = float(min(own_others.min(), own_back.min()))
            return Verdict(math.remainder(course, 2 * math.pi), changed, Guard.RETURNING, least)
    if math.isfinite(soonest):
        chosen = int(np.flatnonzero(keeps & (back_s <= soonest))[0])  # the first from the bearing: most direct
    else:  # far out: the one that ends least deep
        chosen = int(np.flatnonzero(keeps & (gain >= best_gain))[0])
    least = float(min(kept[chosen], back[chosen].min()))
    return Verdict(math.remainder(float(candidates[chosen]), 2 * math.pi), True, Guard.RETURNING, least)


def _back_samples(back: np.ndarray) -> np.ndarray:
    """(C,) samples until each path ((C, K) clearance from the zones the boat is beyond) is on the allowed
    side for good; inf when it is not by the horizon's end."""
    outside = back < 0.0
    count = outside.shape[1]
    last = count - np.argmax(outside[:, ::-1], axis=1)  # one past the last sample on the wrong side
    return np.where(outside[:, -1], math.inf, np.where(np.any(outside, axis=1), last, 0)).astype(float)


def _toward_allowed(position: np.ndarray, zones: Zones, index: int, heading_rad: float) -> float:
    """The bearing from the boat to the nearest point of zone `index`'s edge (polygons first, then circles)."""
    if index < len(zones.polygons):
        a = zones.polygons[index][0]
        ab = np.roll(a, -1, axis=0) - a
        t = np.clip(np.sum((position - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-12), 0.0, 1.0)
        edge = a + t[:, None] * ab
        direction = edge[int(np.argmin(np.hypot(*(edge - position).T)))] - position
    else:
        x, y, _, inclusion = zones.circles[index - len(zones.polygons)]
        direction = np.array([x, y]) - position  # outside an inclusion circle: toward its centre
        if not inclusion:  # inside an exclusion circle: away from it
            direction = -direction
    if not np.any(direction):
        return heading_rad
    return math.atan2(float(direction[1]), float(direction[0]))


def _in_no_go(courses_rad: np.ndarray, wind_from_rad: float, no_go_rad: float) -> np.ndarray:
    return np.abs(np.remainder(courses_rad - wind_from_rad + math.pi, 2 * math.pi) - math.pi) < no_go_rad


def _is_finite(value: object) -> bool:
    try:
        return math.isfinite(float(value))  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        return False


def _refusal(
    motion: Motion,
    course_rad: float,
    schedule_rad: np.ndarray | None,
    table: np.ndarray,
    zones: Zones,
    wind_from_rad: float,
    no_go_rad: float,
    limits: SafetyLimits,
) -> str | None:
    """Why the inputs cannot be judged, or None."""
    x, y = motion.position_xy_m
    if not (_is_finite(x) and _is_finite(y) and abs(x) <= MAX_ABS_XY_M and abs(y) <= MAX_ABS_XY_M):
        return f"position {x!r}, {y!r} m is not a local position"
    for name, value in (("heading", motion.heading_rad), ("course", course_rad), ("wind", wind_from_rad)):
        if not _is_finite(value):
            return f"{name} {value!r} rad is not finite"
    if not (_is_finite(motion.speed_m_s) and motion.speed_m_s >= 0.0):
        return f"speed {motion.speed_m_s!r} m/s is not a speed"
    if not (_is_finite(no_go_rad) and no_go_rad >= 0.0):
        return f"no-go half-angle {no_go_rad!r} rad is not an angle"
    if schedule_rad is not None and not np.all(np.isfinite(np.asarray(schedule_rad, dtype=float))):
        return "the plan's courses are not finite"
    if not (_is_finite(limits.margin_m) and limits.margin_m >= 0.0):
        return f"margin {limits.margin_m!r} m is not a distance"
    for radius in (limits.turn_radius_m, limits.best_turn_radius_m):
        if not (_is_finite(radius) and radius > 0.0):
            return f"turning radius {radius!r} m is not a radius"
    if not (_is_finite(limits.min_speed_m_s) and 0.0 <= limits.min_speed_m_s <= MAX_SPEED_M_S):
        return f"least speed {limits.min_speed_m_s!r} m/s is not a speed"
    if not (_is_finite(limits.stall_s) and limits.stall_s > 0.0):
        return f"stall time {limits.stall_s!r} s is not a time"
    if not limits.horizon_s >= 0.0:  # NaN fails this too; inf is "as far as the layer looks" (15 s)
        return f"horizon {limits.horizon_s!r} s is not a time"
    if not (np.all(np.isfinite(table)) and zones.finite()):
        return "the fence is not finite"
    return None


def zone_clearances(points_xy_m: np.ndarray, zones: Zones) -> np.ndarray:
    """(P, Z) signed distance from each point to each zone's edge (polygons first, then circles): positive on
    the allowed side, negative on the wrong side (the even-odd rule of autopilot.mission.point_in_polygon)."""
    points = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    columns = [np.zeros((len(points), 0))]
    for vertices, inclusion in zones.polygons:
        distance = np.min(clearances(points, _edges(vertices)), axis=1, initial=math.inf)
        allowed = points_in_polygon(points, vertices) == inclusion
        columns.append(np.where(allowed, distance, -distance)[:, None])
    if len(zones.circles):
        c = zones.circles
        outside = np.hypot(points[:, 0:1] - c[:, 0], points[:, 1:2] - c[:, 1]) - c[:, 2]
        columns.append(np.where(c[:, 3] > 0.0, -outside, outside))
    return np.concatenate(columns, axis=1)


def zone_path_clearances(paths_xy_m: np.ndarray, zones: Zones) -> np.ndarray:
    """(C, K, Z) the least signed clearance along each segment of each of C paths ((C, K + 1, 2)) from each
    zone: a segment wholly on the allowed side, its exact distance from the zone's edge; else at most 0 (the
    deepest of its ends and middle). Circles are exact either way."""
    count, nodes, _ = paths_xy_m.shape
    at_nodes = zone_clearances(paths_xy_m.reshape(-1, 2), zones).reshape(count, nodes, -1)
    middles = 0.5 * (paths_xy_m[:, 1:] + paths_xy_m[:, :-1])
    at_middles = zone_clearances(middles.reshape(-1, 2), zones).reshape(count, nodes - 1, -1)
    start, end = at_nodes[:, :-1], at_nodes[:, 1:]
    result = np.minimum(np.minimum(start, end), np.minimum(at_middles, 0.0))
    for i, (vertices, _) in enumerate(zones.polygons):
        distance = np.min(segment_clearances(paths_xy_m, _edges(vertices)), axis=-1, initial=math.inf)
        whole = (start[..., i] > 0.0) & (end[..., i] > 0.0) & (distance > 0.0)
        result[..., i] = np.where(whole, distance, result[..., i])
    if len(zones.circles):
        c = zones.circles
        exclusion = segment_clearances(paths_xy_m, np.column_stack([c[:, 0:2], c[:, 0:2], c[:, 2]]))
        first = len(zones.polygons)
        inclusion = np.minimum(start[..., first:], end[..., first:])  # r - the farther end's distance
        result[..., first:] = np.where(c[:, 3] > 0.0, inclusion, exclusion)
    return result


def _edges(vertices: np.ndarray) -> np.ndarray:
    """(V, 5) a polygon's edges as walls (capsules of radius 0), the last back to the first."""
    return np.column_stack([vertices, np.roll(vertices, -1, axis=0), np.zeros(len(vertices))])


def path_clearances(paths_xy_m: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(C, K) the least signed clearance (signed_clearances, from each path's start) of each sample after the
    start of each of C paths ((C, K + 1, 2)), for a bare capsule table."""
    count, nodes, _ = paths_xy_m.shape
    points = paths_xy_m[:, 1:].reshape(-1, 2)
    return signed_clearances(points, table, paths_xy_m[0, 0]).min(axis=1).reshape(count, nodes - 1)


def signed_clearances(points_xy_m: np.ndarray, table: np.ndarray, origin_xy_m: np.ndarray) -> np.ndarray:
    """(P, M) distance from each point to each capsule's edge, negative inside a capsule and on the far
    side of a wall (radius 0) from `origin_xy_m`, the boat's side, where the point lies along the wall: so a
    path that crosses a lone wall ranks below one that only comes near it (planner.problem.clearances keeps a
    wall's distance unsigned). A wall with no zone has no allowed side but the boat's; a fence's walls are
    judged by their zones (zone_path_clearances), which knows the boat is on the wrong side when it is."""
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
