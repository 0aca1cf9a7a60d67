"""What a run shows, as numbers: a pure function of the scenario and the run record.

Everything that goes into the result but the wall-clock figures (the run's wall time,
the planner's solve times) is a function of simulated quantities only, so a seeded
run gives the same result every time and on either backend."""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from autopilot.mission import fence_from_items, points_in_polygon
from runner.record import PlannedPath, RunRecord, column
from runner.scenario import Scenario
from runner.traffic_metrics import rule_failures, vessel_results
from sailcommon.angles import wrap_pi
from sailcommon.boat import reference_boat_params
from sailcommon.manoeuvres import COMMITTED_RAD
from sitl.run_cli import parse_waves

__all__ = [
    "summarise",
    "WALL_CLOCK_KEYS",
    "without_wall_clock",
    "count_tacks",
    "signed_clearances",
    "zones_of",
    "path_length_m",
    "plans_in_force",
    "plan_cross_track_m",
    "plan_course_rad",
    "course_over_ground_rad",
    "course_window_s",
    "Zone",
]

Zone = tuple[str, bool, np.ndarray]
"""('circle', inclusion, [x, y, r]) or ('polygon', inclusion, (K, 2) vertices), local metres"""


def zones_of(scenario: Scenario) -> list[Zone]:
    """The scenario's obstacles and fence zones, in its local frame."""
    local = fence_from_items(scenario.plan.fence).localized(scenario.home)
    zones: list[Zone] = [("circle", inclusion, np.array([x, y, radius])) for x, y, radius, inclusion in local.circles]
    zones += [("polygon", inclusion, np.array(vertices)) for vertices, inclusion in local.polygons]
    return zones


def signed_clearances(points_xy_m: np.ndarray, zones: list[Zone]) -> np.ndarray:
    """(N,) the smallest distance from each point to the edge of any zone: positive on the allowed side
    (outside an exclusion zone, inside an inclusion zone), negative on the wrong side. +inf without zones."""
    points = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    result = np.full(len(points), math.inf)
    for kind, inclusion, shape in zones:
        if kind == "circle":
            outside = np.hypot(points[:, 0] - shape[0], points[:, 1] - shape[1]) - shape[2]
        else:
            outside = _polygon_signed_distance(points, shape)
        result = np.minimum(result, -outside if inclusion else outside)
    return result


def _polygon_signed_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance to the polygon's boundary, negative inside (even-odd rule)."""
    start, end = vertices, np.roll(vertices, -1, axis=0)
    edge = end - start
    length2 = np.maximum(np.sum(edge**2, axis=1), 1e-12)
    rel = points[:, None, :] - start[None, :, :]
    fraction = np.clip(np.sum(rel * edge[None], axis=2) / length2[None], 0.0, 1.0)
    nearest = start[None] + fraction[..., None] * edge[None]
    distance = np.min(np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1)), axis=1)
    return np.where(points_in_polygon(points, vertices), -distance, distance)


def _announced(texts: list[str], manoeuvre: str, target_seq: int) -> int:
    """How often the vehicle announced the manoeuvre until it reported the target reached: a course it
    commands in that frame, for after the run, is never sailed in it."""
    count = 0
    for text in texts:
        if text.startswith(f"Reached waypoint #{target_seq} "):
            break
        count += text == manoeuvre
    return count


def count_tacks(yaw_rad: np.ndarray, wind_xy_m_s: np.ndarray) -> tuple[int, int]:
    """(tacks, gybes): changes of the side the wind comes over, through head to wind (a tack) or through
    dead downwind (a gybe). A side counts once the heading is committed to it (15 deg off both), so a
    wobble about head to wind or dead downwind is not a manoeuvre."""
    from_rad = np.arctan2(-wind_xy_m_s[:, 1], -wind_xy_m_s[:, 0])  # where the wind comes from (ENU)
    tacks = gybes = 0
    side = 0
    through_bow = through_stern = False
    for yaw, wind_from in zip(np.asarray(yaw_rad, dtype=float), from_rad, strict=True):
        angle = wrap_pi(float(yaw - wind_from))
        magnitude = abs(angle)
        through_bow = through_bow or magnitude < COMMITTED_RAD
        through_stern = through_stern or magnitude > math.pi - COMMITTED_RAD
        if not COMMITTED_RAD <= magnitude <= math.pi - COMMITTED_RAD:
            continue
        new_side = 1 if angle > 0 else -1
        if side and new_side != side:
            # Straight across in one frame (or round both ends): the nearer way.
            bow = magnitude < math.pi / 2 if through_bow == through_stern else through_bow
            tacks, gybes = (tacks + 1, gybes) if bow else (tacks, gybes + 1)
        side = new_side
        through_bow = through_stern = False
    return tacks, gybes


def path_length_m(xy_m: np.ndarray) -> float:
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0


def _stats(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    array = np.asarray(values, dtype=float)
    return {
        "count": len(values),
        "median": round(float(np.median(array)), 3),
        "p95": round(float(np.percentile(array, 95)), 3),
        "max": round(float(np.max(array)), 3),
    }


def _fallbacks(successes: list[bool]) -> int:
    """Switches to the fallback (autopilot.core.set_plan): a failure while not already falling back."""
    count, falling_back = 0, False
    for success in successes:
        if success:
            falling_back = False
        elif not falling_back:
            count, falling_back = count + 1, True
    return count


WALL_CLOCK_KEYS = ("wall_time_s", "planner_solve_ms", "first_plan_ms", "backend")
"""what in a result depends on the machine or the backend; everything else repeats with the seed"""


def without_wall_clock(result: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in result.items() if key not in WALL_CLOCK_KEYS}


def summarise(scenario: Scenario, record: RunRecord) -> dict[str, Any]:
    """The result (docs/scenarios.md): JSON-ready, rounded to what the simulation resolves."""
    target = scenario.target_seq
    end_s = record.end_s if record.end_s is not None else record.release_s
    truth = record.truth
    running = truth[(column(truth, "t_s") >= record.release_s - 1e-9) & (column(truth, "t_s") <= end_s + 1e-9)]
    xy = np.stack([column(running, "pos_x"), column(running, "pos_y")], axis=1)
    wind = np.stack([column(running, "wind_x"), column(running, "wind_y")], axis=1)
    reached_times = {seq: t for t, seq in reversed(record.reached) if t <= end_s + 1e-9}
    reached = target in reached_times
    zones = zones_of(scenario)
    clearance = float(np.min(signed_clearances(xy, zones))) if zones and len(xy) else None
    tacks, gybes = count_tacks(column(running, "yaw"), wind) if len(running) else (0, 0)
    goal = scenario.waypoints_xy_m[-1] if scenario.waypoints_xy_m else (0.0, 0.0)
    final_distance = float(math.dist(xy[-1], goal)) if len(xy) else None
    reports = [r for r in record.plan_reports if r.t_s <= end_s + 1e-9]
    first = [r.solve_ms for r in reports if r.first_of_leg]
    result: dict[str, Any] = {
        "scenario": scenario.name,
        "file": scenario.source,
        "planner": scenario.planner,
        "seed": scenario.environment.seed,
        "backend": record.backend,
        "reached": reached,
        "waypoints_reached": len({seq for seq in reached_times if 1 <= seq <= target}),
        "waypoints_total": target,
        "time_to_target_s": round(reached_times[target] - record.release_s, 3) if reached else None,
        "reached_true_distance_m": _true_distances(scenario, record, reached_times),
        "final_distance_m": None if final_distance is None else round(final_distance, 3),
        "min_clearance_m": None if clearance is None else round(clearance, 3),
        "tacks": tacks,
        "announced_tacks": _announced(record.texts, "Tack", target),
        "gybes": gybes,
        "announced_gybes": _announced(record.texts, "Gybe", target),
        "path_length_m": round(path_length_m(xy), 3),
        **_plan_following(scenario, record, running),
        "sim_time_s": round(max(0.0, end_s - record.release_s), 3),
        "wall_time_s": round(record.wall_time_s, 3),
        "replans": len(reports),
        "planner_solve_ms": _stats([r.solve_ms for r in reports]),
        "first_plan_ms": round(max(first), 3) if first else None,
        "planner_failures": sum(1 for r in reports if not r.success),
        "planner_fallbacks": _fallbacks([r.success for r in reports]),
        "error": record.error,
    }
    if scenario.vessels:
        result["vessels"] = vessel_results(
            scenario, truth, record.vessel_truth, release_s=record.release_s, end_s=end_s
        )
    failures = _failures(scenario, result)
    failures += rule_failures(result.get("vessels", []))
    result["passed"] = not failures
    result["failures"] = failures
    return result


_SAME_FRAME_S = 1e-6
_FLAT_WATER_WINDOW_S = 1.0
"""the course over ground in flat water: the true displacement over this long, centred on the frame"""


def plans_in_force(record: RunRecord, times_s: np.ndarray) -> np.ndarray:
    """(N,) for each frame time the index in record.plans of the plan the vehicle flew in that frame and
    the record knows, -1 for none. As autopilot.core.step has it: a plan made in a frame (its t_s) steers
    from the next frame on (the frame's course was commanded before the planner answered), and it is flown
    until the frame of the next plan (included), the frame a waypoint is reached (excluded: the new leg's
    guidance steers it and its plan comes in that frame) or the run's end, whichever comes first; and it
    is known until its clock reaches the last point its message carried (_plan_clock): the plan's end
    (the vehicle drops it then) or, with PLAN_POINTS points, maybe a corner beyond which it is not known
    (the paper's planner turns every second of a 50 s plan; the polar planner's cover its 5 s re-plans)."""
    times = np.asarray(times_s, dtype=float)
    chosen = np.full(len(times), -1)
    reached = sorted(t for t, _ in record.reached)
    end_s = record.end_s if record.end_s is not None else record.release_s
    for index, plan in enumerate(record.plans):
        stop = end_s
        if index + 1 < len(record.plans):
            stop = min(stop, record.plans[index + 1].t_s)
        clock = _plan_clock(plan)
        if clock is not None:
            stop = min(stop, plan.t_s + float(clock[-1]))
        upper = times <= stop + _SAME_FRAME_S
        leg_end = next((t for t in reached if t > plan.t_s + _SAME_FRAME_S), None)
        if leg_end is not None:
            upper &= times < leg_end - _SAME_FRAME_S
        chosen[(times > plan.t_s + _SAME_FRAME_S) & upper] = index
    return chosen


def _plan_courses(plan: PlannedPath) -> np.ndarray:
    """(K,) the course leaving each point of the plan."""
    if plan.course_rad is not None:
        return np.asarray(plan.course_rad, dtype=float)
    xy = np.asarray(plan.xy_m, dtype=float).reshape(-1, 2)
    if len(xy) < 2:
        return np.zeros(len(xy))
    legs = np.arctan2(*np.diff(xy, axis=0).T[::-1])
    return np.append(legs, legs[-1])


def _plan_clock(plan: PlannedPath) -> np.ndarray | None:
    """(K,) when the plan's clock reaches each point, s after its start (each leg its length over the
    plan's speed on it), or None when the plan's speeds are not known."""
    if plan.speed_m_s is None:
        return None
    xy = np.asarray(plan.xy_m, dtype=float).reshape(-1, 2)
    lengths = np.hypot(*np.diff(xy, axis=0).T) if len(xy) > 1 else np.zeros(0)
    speeds = np.asarray(plan.speed_m_s, dtype=float)[: len(lengths)]
    with np.errstate(divide="ignore", invalid="ignore"):
        legs = np.where(lengths > 0, lengths / np.maximum(speeds, 0.0), 0.0)
    return np.concatenate([[0.0], np.cumsum(legs)])


def plan_cross_track_m(plan: PlannedPath, points_xy_m: np.ndarray) -> np.ndarray:
    """(N,) the distance from each point to the plan's path: the polyline from where the plan starts
    through its points, and on from its last point along the course it holds there (a message carries
    PLAN_POINTS points, autopilot.telemetry.plan_corners: a plan with more corners goes on past its last
    one, and a boat ahead of a plan's clock at its end is still steered on the last course)."""
    points = np.asarray(points_xy_m, dtype=float).reshape(-1, 2)
    xy = np.asarray(plan.xy_m, dtype=float).reshape(-1, 2)
    if not len(xy):
        return np.full(len(points), math.inf)
    last = float(_plan_courses(plan)[-1])
    direction = np.array([math.cos(last), math.sin(last)])
    best = np.full(len(points), math.inf)
    for start, end in itertools.pairwise(xy):
        edge = end - start
        fraction = np.clip((points - start) @ edge / max(float(edge @ edge), 1e-12), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(points - start - fraction[:, None] * edge).T))
    along = np.maximum((points - xy[-1]) @ direction, 0.0)  # the ray on from the last point
    return np.minimum(best, np.hypot(*(points - xy[-1] - along[:, None] * direction).T))


def plan_course_rad(plan: PlannedPath, elapsed_s: np.ndarray) -> np.ndarray | None:
    """(N,) the course the plan commands that long after its start, by the plan's clock as the vehicle
    flies it (autopilot.core: Plan.course_at, not by where the boat is), or None when the plan's speeds
    are not known. Past its last point it holds that point's course."""
    clock = _plan_clock(plan)
    if clock is None:
        return None
    leg = np.clip(np.searchsorted(clock, np.asarray(elapsed_s, dtype=float), side="right") - 1, 0, len(clock) - 1)
    return _plan_courses(plan)[leg]


def course_window_s(scenario: Scenario) -> float:
    """How long a stretch of track the course over ground is measured over: one period of the scenario's
    waves (deep water, as sitl.dynamics moves them), over which their orbital motion comes back to where it
    was and so drops out; _FLAT_WATER_WINDOW_S in flat water (or when the period is shorter)."""
    if scenario.environment.waves is None:
        return _FLAT_WATER_WINDOW_S
    wave = parse_waves(scenario.environment.waves)
    if wave.amplitude_m <= 0:
        return _FLAT_WATER_WINDOW_S
    period = math.sqrt(2 * math.pi * wave.length_m / reference_boat_params().gravity_m_s2)
    return max(_FLAT_WATER_WINDOW_S, period)


def course_over_ground_rad(times_s: np.ndarray, xy_m: np.ndarray, window_s: float) -> np.ndarray:
    """(N,) the direction of the true displacement over window_s centred on each frame (cut short at the
    ends of the track); NaN where the window holds one frame or the boat did not move."""
    times = np.asarray(times_s, dtype=float)
    xy = np.asarray(xy_m, dtype=float).reshape(-1, 2)
    if not len(times):
        return np.zeros(0)
    half = window_s / 2
    low = np.searchsorted(times, times - half - _SAME_FRAME_S)
    high = np.clip(np.searchsorted(times, times + half + _SAME_FRAME_S, side="right") - 1, 0, len(times) - 1)
    step = xy[high] - xy[low]
    moved = (high > low) & (np.hypot(*step.T) > 0)
    return np.where(moved, np.arctan2(step[:, 1], step[:, 0]), math.nan)


def _plan_following(scenario: Scenario, record: RunRecord, running: np.ndarray) -> dict[str, Any]:
    """plan_tracking_m and course_error_deg (docs/scenarios.md), judged from the truth at every frame of
    the run a plan was in force; None for a run without plans (the baseline)."""
    result: dict[str, Any] = {"plan_tracking_m": None, "course_error_deg": None}
    if not record.plans or not len(running):
        return result
    times = column(running, "t_s")
    xy = np.stack([column(running, "pos_x"), column(running, "pos_y")], axis=1)
    in_force = plans_in_force(record, times)
    cog = course_over_ground_rad(times, xy, course_window_s(scenario))
    distances, errors = [], []
    for index in np.unique(in_force[in_force >= 0]):
        plan, frames = record.plans[int(index)], in_force == index
        distances.append(plan_cross_track_m(plan, xy[frames]))
        course = plan_course_rad(plan, times[frames] - plan.t_s)
        if course is not None:
            error = np.abs(np.remainder(course - cog[frames] + math.pi, 2 * math.pi) - math.pi)
            errors.append(error[np.isfinite(error)])
    if distances:
        tracking = np.concatenate(distances)
        result["plan_tracking_m"] = {
            "median": round(float(np.median(tracking)), 3),
            "p95": round(float(np.percentile(tracking, 95)), 3),
            "max": round(float(np.max(tracking)), 3),
        }
    course_errors = np.degrees(np.concatenate(errors)) if errors else np.zeros(0)
    if len(course_errors):
        result["course_error_deg"] = {
            "median": round(float(np.median(course_errors)), 2),
            "p95": round(float(np.percentile(course_errors, 95)), 2),
        }
    return result


def _true_distances(scenario: Scenario, record: RunRecord, reached_times: dict[int, float]) -> list[float]:
    """For each waypoint the vehicle reported reached, in order: how far the boat truly was from it then
    (the vehicle judges on its GPS, which wanders about a metre)."""
    truth = record.truth
    if not len(truth):
        return []
    times = column(truth, "t_s")
    distances = []
    for seq in sorted(reached_times):
        if not 1 <= seq <= len(scenario.waypoints_xy_m):
            continue
        # The frame of the report. Its time comes as whole milliseconds through the processes and as a sum
        # of steps in-process (152.8 against 152.79999999999998), so it is matched within a microsecond.
        row = int(np.clip(np.searchsorted(times, reached_times[seq] - _SAME_FRAME_S), 0, len(times) - 1))
        boat = (column(truth, "pos_x")[row], column(truth, "pos_y")[row])
        distances.append(round(float(math.dist(boat, scenario.waypoints_xy_m[seq - 1])), 2))
    return distances


def _failures(scenario: Scenario, result: dict[str, Any]) -> list[str]:
    criteria = scenario.passing
    failures = []
    if result["error"]:
        failures.append(f"the run failed: {result['error']}")
    if criteria.reached and not result["reached"]:
        failures.append(
            f"the target was not reached in {scenario.max_sim_time_s:g} s "
            f"({result['final_distance_m']} m to go at the end)"
        )
    clearance = result["min_clearance_m"]
    if criteria.min_clearance_m is not None and clearance is not None and clearance < criteria.min_clearance_m:
        failures.append(f"came {clearance:g} m from an obstacle edge (the pass needs >= {criteria.min_clearance_m:g})")
    limit = criteria.max_time_to_target_s
    if limit is not None and result["time_to_target_s"] is not None and result["time_to_target_s"] > limit:
        failures.append(f"took {result['time_to_target_s']:g} s to the target (the pass needs <= {limit:g})")
    if criteria.max_tacks is not None and result["tacks"] > criteria.max_tacks:
        failures.append(f"tacked {result['tacks']} times (the pass allows {criteria.max_tacks})")
    return failures
