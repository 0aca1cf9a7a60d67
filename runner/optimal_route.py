"""The time-optimal reference route of a scenario in steady wind: "the best possible time".

Every planner's time is reported as a ratio to it ("x optimal"). The search is a shortest-path
(Dijkstra) search over a visibility graph, on the boat's polar (`autopilot.polar.reference_polar()`):

- Nodes: the start; points round every exclusion zone grown by the vehicle's margin (SAFE_MARGIN_M,
  the scenario's value or the default), on a polygon that circumscribes the grown circle (36 sides) or
  follows the grown polygon's corners (inclusion zones: their inward corners); and points on each
  waypoint's acceptance circle (32 a circle). The run ends when the last waypoint's circle is reached.
- Edges: straight segments between nodes whose whole length keeps the margin. A segment is sailed
  either straight, at the polar speed of its true wind angle, or, where the polar's convex hull is
  faster in that direction (a beat, a run, a dip of the polar), as two legs on the hull's two
  neighbouring vertices, one change of course between them (a tack or gybe when the legs lie on
  opposite sides of the wind); both legs must keep the margin too.
- Manoeuvres: a change of the side the wind comes over (sailcommon.manoeuvres.wind_side, through the
  bow: a tack, through the stern: a gybe) costs a time MEASURED on the model with the autopilot's own
  helm (`measure_manoeuvre_losses`): a tack at the best-VMG angle, a gybe at the best downwind VMG
  angle, each the extra time the closed loop needs to make the progress along the VMG direction that
  the same closed loop makes sailing straight on. Other course changes are free.
- Search state: (waypoints passed, node, side of the wind, upwind/downwind half of the last leg),
  with the last leg's heading kept, so the penalty of the next change of side (tack or gybe by the
  shorter turn) is exact for it; only the best arrival per state is kept.

It is a best time: the boat starts at polar speed on its start heading (no acceleration from its start
speed, no time for any turn that is not a change of side), steady wind, calm water. In waves the
optimum still uses the calm-water polar, so it is a lower bound there (`OptimalRoute.lower_bound`).
Resolution: the polygons round obstacles lengthen a path hugging them by at most 0.25 %, the sampled
acceptance circles cost a few centimetres; a route that needs more than one tack between two nodes in
open water is found with exactly the tacks the nodes allow (a narrow beat between obstacles may show
fewer, longer boards than a sailor would sail: the tack count is then a lower bound too).

Pure core: `plan_optimal_route` (numbers in, route out); `optimal_route` / `optimal_time_s` read a
scenario; only `measure_manoeuvre_losses` runs the model (cached per wind speed).
"""

from __future__ import annotations

import dataclasses
import functools
import heapq
import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull

from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad
from autopilot.mission import points_in_polygon
from autopilot.params import ParameterTable
from autopilot.polar import reference_polar
from runner.closed_loop import ClosedLoop, start_state
from runner.helm_trials import Sea
from runner.metrics import Zone, zones_of
from runner.polar_tool import wind_for
from runner.scenario import Scenario
from runner.setup import vehicle_parameters
from sailcommon import state as S
from sailcommon.angles import wrap_pi, wrap_pi_array
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.polar import Polar
from sitl.dynamics import FLOAT_OPS, apparent_wind
from sitl.model import CALM_WATER, BoatModel
from sitl.run_cli import parse_shift, parse_wind

__all__ = [
    "ManoeuvreLosses",
    "Mark",
    "OptimalRoute",
    "best_vmg_angles_rad",
    "measure_manoeuvre_losses",
    "manoeuvre_loss",
    "plan_optimal_route",
    "optimal_route",
    "optimal_time_s",
]

OBSTACLE_SIDES = 36
"""nodes round a grown exclusion circle (a circumscribed polygon: paths hugging it are <= 0.25 % long)"""
CIRCLE_NODES = 32
"""nodes on an acceptance circle"""
MAX_BOARDS = 40
"""an edge is sailed in up to this many boards (a beat up a corridor); more and it is not offered"""
_ANGLE_STEP_RAD = math.radians(0.25)
"""the polar sampled this finely in true wind angle (its table rows, every 5 deg, are among the samples)"""
_GROW = 1e-5
"""nodes lie this fraction outside the margin, so segments between neighbours keep it exactly"""
_CLEAR_TOL_M = 1e-6
_HULL_GAIN = 1e-4
"""two legs are offered only where the hull is this much faster than the straight course"""
SETTLE_S = 120.0
"""closed-loop time on the first course before a measured manoeuvre"""
MEASURE_WINDOW_S = 120.0
"""closed-loop time after the manoeuvre's command (the boat is back at speed well within it)"""
GYBE_SEARCH_STEP_RAD = math.radians(2.5)
"""where the boom does not come across at the best downwind angle, the gybe is tried this much nearer the beam"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class ManoeuvreLosses:
    """Time lost by one tack and one gybe, measured on the model (`measure_manoeuvre_losses`)."""

    tack_s: float
    gybe_s: float
    tws_m_s: float = math.nan
    tack_twa_rad: float = math.nan
    """the true wind angle tacked from and to (the polar's best VMG angle)"""
    gybe_twa_rad: float = math.nan
    """the true wind angle gybed from and to: the polar's best downwind VMG angle, or the nearest one toward
    the beam at which the boom comes across (near dead downwind the mirror course is sailed by the lee)"""
    best_downwind_twa_rad: float = math.nan
    upwind_vmg_m_s: float = math.nan
    """the closed loop's VMG sailing straight on at tack_twa_rad (what the loss is measured against)"""
    downwind_vmg_m_s: float = math.nan


@dataclasses.dataclass(frozen=True, slots=True)
class Mark:
    """A waypoint to reach: its acceptance circle, and the hold there (not counted at the last)."""

    xy_m: tuple[float, float]
    acceptance_m: float
    hold_s: float = 0.0


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class OptimalRoute:
    xy_m: np.ndarray
    """(K, 2) the route's corners from the start to the point where the last acceptance circle is reached"""
    time_s: float
    """from the release to the last waypoint, manoeuvre losses and intermediate holds included"""
    tacks: int
    gybes: int
    losses: ManoeuvreLosses
    margin_m: float
    lower_bound: bool = False
    """True when the scenario has waves: the calm-water polar makes the time a lower bound"""
    compute_s: float = 0.0


# --- the polar as speeds by signed true wind angle and its convex hull ----------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class _SpeedModel:
    twa_rad: np.ndarray
    """0..pi, _ANGLE_STEP_RAD apart"""
    speed_m_s: np.ndarray
    hull_angle_rad: np.ndarray
    """signed true wind angles (course minus the direction the wind comes from) of the hull's vertices, ascending"""
    hull_xy: np.ndarray
    """(H, 2) the vertices' velocities in the wind frame (x: toward where the wind comes from)"""

    def speed(self, signed_twa_rad: np.ndarray) -> np.ndarray:
        return np.interp(np.abs(signed_twa_rad), self.twa_rad, self.speed_m_s)


def _speed_model(polar: Polar, tws_m_s: float) -> _SpeedModel | None:
    twa = np.linspace(0.0, math.pi, int(round(math.pi / _ANGLE_STEP_RAD)) + 1)
    speed = np.array([polar.boat_speed_m_s(twa_rad=float(a), tws_m_s=tws_m_s) for a in twa])
    if not np.any(speed > 0):
        return None
    signed = np.concatenate([-twa[::-1], twa[1:-1]])
    speeds = np.concatenate([speed[::-1], speed[1:-1]])
    points = np.stack([speeds * np.cos(signed), speeds * np.sin(signed)], axis=1)
    keep = speeds > 0
    points, signed = points[keep], signed[keep]
    try:
        hull = ConvexHull(np.vstack([points, [[0.0, 0.0]]]))
    except Exception:  # degenerate (all on a line): no hull to mix courses on
        return None
    vertices = [int(i) for i in hull.vertices if i < len(points)]  # the origin is never a course
    if len(vertices) < 3 or len(vertices) != len(hull.vertices):
        return None  # the origin is a vertex: some directions cannot be made good at all
    order = np.argsort(signed[vertices])
    index = np.array(vertices)[order]
    return _SpeedModel(twa_rad=twa, speed_m_s=speed, hull_angle_rad=signed[index], hull_xy=points[index])


def best_vmg_angles_rad(polar: Polar, tws_m_s: float) -> tuple[float, float]:
    """(upwind, downwind) true wind angles of the best VMG toward and away from the wind, 0..pi."""
    twa = np.linspace(0.0, math.pi, int(round(math.pi / _ANGLE_STEP_RAD)) + 1)
    vmg = np.array([polar.boat_speed_m_s(twa_rad=float(a), tws_m_s=tws_m_s) for a in twa]) * np.cos(twa)
    return float(twa[int(np.argmax(vmg))]), float(twa[int(np.argmin(vmg))])


# --- geometry ---------------------------------------------------------------------------------------------


def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a-b, all broadcast together (..., 2)."""
    ab = b - a
    length2 = np.maximum(np.sum(ab * ab, axis=-1), 1e-18)
    fraction = np.clip(np.sum((p - a) * ab, axis=-1) / length2, 0.0, 1.0)
    nearest = a + fraction[..., None] * ab
    return np.hypot(*np.moveaxis(p - nearest, -1, 0))


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def segment_clearances(a: np.ndarray, b: np.ndarray, zones: Sequence[Zone]) -> np.ndarray:
    """(M,) the smallest distance from each segment a-b (M, 2) to the edge of any zone: positive on the
    allowed side along its whole length, negative (or zero) when it crosses an edge. +inf without zones."""
    a, b = np.asarray(a, dtype=float).reshape(-1, 2), np.asarray(b, dtype=float).reshape(-1, 2)
    result = np.full(len(a), math.inf)
    for kind, inclusion, shape in zones:
        if kind == "circle":
            centre, radius = np.asarray(shape[:2], dtype=float), float(shape[2])
            if inclusion:  # a disc is convex: the farthest point of a segment is an end
                far = np.maximum(np.hypot(*(a - centre).T), np.hypot(*(b - centre).T))
                clearance = radius - far
            else:
                clearance = _point_segment_distance(centre[None], a, b) - radius
        else:
            vertices = np.asarray(shape, dtype=float)
            start, end = vertices[None], np.roll(vertices, -1, axis=0)[None]
            a3, b3 = a[:, None], b[:, None]
            d1, d2 = _cross(a3, b3, start), _cross(a3, b3, end)
            d3, d4 = _cross(start, end, a3), _cross(start, end, b3)
            crossing = np.any((d1 * d2 <= 0) & (d3 * d4 <= 0), axis=1)
            distance = np.minimum.reduce(
                [
                    _point_segment_distance(a3, start, end),
                    _point_segment_distance(b3, start, end),
                    _point_segment_distance(start, a3, b3),
                    _point_segment_distance(end, a3, b3),
                ]
            ).min(axis=1)
            wrong_side = points_in_polygon(a, vertices) != inclusion
            clearance = np.where(crossing | wrong_side, -distance, distance)
        result = np.minimum(result, clearance)
    return result


def _zone_nodes(zones: Sequence[Zone], margin_m: float) -> np.ndarray:
    """(N, 2) points just outside the margin round every corner a shortest path can bend at."""
    points: list[np.ndarray] = []
    for kind, inclusion, shape in zones:
        if kind == "circle":
            if inclusion:
                continue  # inside a disc every straight chord is allowed: no corners
            grown = (float(shape[2]) + margin_m) / math.cos(math.pi / OBSTACLE_SIDES) * (1 + _GROW)
            angles = np.arange(OBSTACLE_SIDES) * 2 * math.pi / OBSTACLE_SIDES
            points.append(np.asarray(shape[:2])[None] + grown * np.stack([np.cos(angles), np.sin(angles)], axis=1))
            continue
        vertices = np.asarray(shape, dtype=float)
        area = 0.5 * np.sum(_cross(np.zeros(2), vertices, np.roll(vertices, -1, axis=0)))
        if area < 0:
            vertices = vertices[::-1]
        edges = np.roll(vertices, -1, axis=0) - vertices
        outward = np.stack([edges[:, 1], -edges[:, 0]], axis=1) / np.maximum(np.hypot(*edges.T), 1e-18)[:, None]
        away = -outward if inclusion else outward  # away from the forbidden side
        for i, vertex in enumerate(vertices):
            before, after = away[i - 1], away[i]
            turn = math.atan2(before[0] * after[1] - before[1] * after[0], float(before @ after))
            if (turn <= 1e-9) if not inclusion else (turn >= -1e-9):
                continue  # not a corner of the forbidden region: paths do not bend there
            start_angle = math.atan2(before[1], before[0])
            steps = max(1, math.ceil(abs(turn) / (math.pi / 8)))
            radius = margin_m * (1 + _GROW) + 1e-6
            arc = [start_angle, start_angle + turn]  # ends on the grown edges
            arc += [start_angle + (j + 0.5) * turn / steps for j in range(steps)]
            radii = [radius, radius] + [radius / math.cos(abs(turn) / (2 * steps))] * steps
            points.append(
                vertex[None] + np.array([[r * math.cos(t), r * math.sin(t)] for r, t in zip(radii, arc, strict=True)])
            )
    return np.vstack(points) if points else np.empty((0, 2))


def _point_clearances(points: np.ndarray, zones: Sequence[Zone]) -> np.ndarray:
    return segment_clearances(points, points, zones)


# --- the search -------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True, slots=True)
class _Edges:
    src: np.ndarray
    dst: np.ndarray
    cost_s: np.ndarray
    first_rad: np.ndarray
    last_rad: np.ndarray
    inner_tacks: np.ndarray
    inner_gybes: np.ndarray
    mid_xy: np.ndarray
    """(E, W, 2) the changes of course within an edge sailed in boards, padded with nan"""


def _edges(
    nodes: np.ndarray,
    pairs: np.ndarray,
    model: _SpeedModel,
    wind_from_rad: float,
    zones: Sequence[Zone],
    required_m: np.ndarray,
    margin_m: float,
) -> _Edges:
    """Every way of sailing each pair's segment (straight, or two legs on the hull), clear of the zones."""
    src, dst = pairs[:, 0], pairs[:, 1]
    a, b = nodes[src], nodes[dst]
    delta = b - a
    length = np.hypot(*delta.T)
    heading = np.arctan2(delta[:, 1], delta[:, 0])
    relative = wrap_pi_array(heading - wind_from_rad)
    direct_speed = model.speed(relative)
    # The hull's edge the direction falls on, and the times on its two vertices for one metre.
    angles = model.hull_angle_rad
    i = (np.searchsorted(angles, relative, side="right") - 1) % len(angles)
    j = (i + 1) % len(angles)
    va, vb = model.hull_xy[i], model.hull_xy[j]
    unit = np.stack([np.cos(relative), np.sin(relative)], axis=1)
    det = va[:, 0] * vb[:, 1] - va[:, 1] * vb[:, 0]
    safe_det = np.where(np.abs(det) > 1e-12, det, 1.0)
    ta = (unit[:, 0] * vb[:, 1] - unit[:, 1] * vb[:, 0]) / safe_det
    tb = (va[:, 0] * unit[:, 1] - va[:, 1] * unit[:, 0]) / safe_det
    hull_ok = (np.abs(det) > 1e-12) & (ta >= 0) & (tb >= 0)
    hull_time = np.where(hull_ok, ta + tb, np.inf)
    direct_time = np.where(direct_speed > 0, 1.0 / np.maximum(direct_speed, 1e-12), np.inf)
    two_legs = hull_ok & (direct_time > hull_time * (1 + _HULL_GAIN)) & (ta > 0) & (tb > 0)

    parts: list[dict[str, np.ndarray]] = []
    straight = np.isfinite(direct_time)
    if np.any(straight):
        k = np.flatnonzero(straight)
        clear = segment_clearances(a[k], b[k], zones) >= required_m[src[k]] - _CLEAR_TOL_M
        k = k[clear]
        parts.append(
            {
                "src": src[k],
                "dst": dst[k],
                "cost_s": length[k] * direct_time[k],
                "first_rad": heading[k],
                "last_rad": heading[k],
                "mid_xy": np.full((len(k), 0, 2), np.nan),
                "inner_tacks": np.zeros(len(k), dtype=int),
                "inner_gybes": np.zeros(len(k), dtype=int),
            }
        )
    k = np.flatnonzero(two_legs)
    if len(k):
        c, s = math.cos(wind_from_rad), math.sin(wind_from_rad)
        rotate = np.array([[c, -s], [s, c]])
        # The two legs' whole displacements (world frame), their courses and the change between them.
        leg_a = (length[k, None] * ta[k, None] * model.hull_xy[i[k]]) @ rotate.T
        leg_b = (length[k, None] * tb[k, None] * model.hull_xy[j[k]]) @ rotate.T
        rel_a, rel_b = angles[i[k]], angles[j[k]]
        change = np.sign(rel_a) * np.sign(rel_b) < 0
        tack = change & (np.abs(rel_a - rel_b) <= math.pi)
        gybe = change & ~tack
        straight_clear = np.zeros(len(k), dtype=bool)
        straight_clear[:] = segment_clearances(a[k], b[k], zones) >= margin_m - _CLEAR_TOL_M
        for a_first in (True, False):
            first, second = (leg_a, leg_b) if a_first else (leg_b, leg_a)
            angle_first = (rel_a if a_first else rel_b) + wind_from_rad
            angle_second = (rel_b if a_first else rel_a) + wind_from_rad
            todo = np.arange(len(k))
            for boards in range(2, MAX_BOARDS + 1):
                if not len(todo):
                    break
                corners = _zigzag(a[k[todo]], first[todo], second[todo], boards)
                board_clearance = segment_clearances(
                    corners[:, :-1].reshape(-1, 2), corners[:, 1:].reshape(-1, 2), zones
                ).reshape(len(todo), boards)
                needed = np.full((len(todo), boards), margin_m)
                needed[:, 0] = required_m[src[k[todo]]]  # the first board may leave the start's clearance
                clear = np.all(board_clearance >= needed - _CLEAR_TOL_M, axis=1)
                m = todo[clear]
                parts.append(
                    {
                        "src": src[k[m]],
                        "dst": dst[k[m]],
                        "cost_s": length[k[m]] * hull_time[k[m]],
                        "first_rad": angle_first[m],
                        "last_rad": (angle_first if boards % 2 else angle_second)[m],
                        "mid_xy": corners[clear][:, 1:-1],
                        "inner_tacks": tack[m] * (boards - 1),
                        "inner_gybes": gybe[m] * (boards - 1),
                    }
                )
                # More boards only for a pair whose straight line is clear (they close in on it); fewer
                # boards are always cheaper, so each pair keeps its first clear zigzag.
                todo = todo[~clear & straight_clear[todo]]
    if not parts:
        empty = np.empty(0)
        return _Edges(empty.astype(int), empty.astype(int), empty, empty, empty, empty, empty, np.empty((0, 0, 2)))
    width = max(part["mid_xy"].shape[1] for part in parts)
    for part in parts:
        pad = np.full((len(part["src"]), width - part["mid_xy"].shape[1], 2), np.nan)
        part["mid_xy"] = np.concatenate([part["mid_xy"], pad], axis=1)
    merged = {key: np.concatenate([part[key] for part in parts]) for key in parts[0]}
    order = np.argsort(merged["src"], kind="stable")
    return _Edges(
        src=merged["src"][order],
        dst=merged["dst"][order],
        cost_s=merged["cost_s"][order],
        first_rad=merged["first_rad"][order],
        last_rad=merged["last_rad"][order],
        inner_tacks=merged["inner_tacks"][order].astype(int),
        inner_gybes=merged["inner_gybes"][order].astype(int),
        mid_xy=merged["mid_xy"][order],
    )


def _zigzag(start: np.ndarray, first: np.ndarray, second: np.ndarray, boards: int) -> np.ndarray:
    """(M, boards + 1, 2) the corners of boards alternating between the first and second legs' courses,
    each leg's whole displacement split evenly among its boards."""
    n_first, n_second = (boards + 1) // 2, boards // 2
    steps = [first / n_first if b % 2 == 0 else second / n_second for b in range(boards)]
    return np.concatenate([start[:, None], start[:, None] + np.cumsum(np.stack(steps, axis=1), axis=1)], axis=1)


def _side(heading_rad: float | np.ndarray, wind_from_rad: float) -> np.ndarray:
    """+1 / -1 / 0 as sailcommon.manoeuvres.wind_side with no committed band (0 only exactly head to wind or
    dead downwind), vectorised."""
    relative = wrap_pi_array(np.asarray(heading_rad) - wind_from_rad)
    return np.where(np.abs(np.abs(relative) - math.pi) < 1e-12, 0, np.sign(relative)).astype(int)


def _half(heading_rad: float | np.ndarray, wind_from_rad: float) -> np.ndarray:
    return (np.abs(wrap_pi_array(np.asarray(heading_rad) - wind_from_rad)) >= math.pi / 2).astype(int)


def plan_optimal_route(
    *,
    start_xy_m: tuple[float, float],
    start_heading_rad: float,
    marks: Sequence[Mark],
    zones: Sequence[Zone],
    margin_m: float,
    wind_toward_rad: float,
    tws_m_s: float,
    polar: Polar,
    losses: ManoeuvreLosses,
) -> OptimalRoute | None:
    """The time-optimal route from the start (at polar speed on start_heading_rad) through each mark's
    acceptance circle in turn, keeping margin_m from every zone (runner.metrics' Zone tuples); None when
    there is none (a mark's circle out of reach, the start inside a zone, no wind)."""
    if not marks:
        raise ValueError("a route needs at least one mark")
    if not (margin_m >= 0 and math.isfinite(margin_m)):
        raise ValueError(f"margin_m must be finite and >= 0, got {margin_m!r}")
    if tws_m_s <= 0:
        return None
    model = _speed_model(polar, tws_m_s)
    if model is None:
        return None
    wind_from = wrap_pi(wind_toward_rad + math.pi)
    tack_s, gybe_s = max(0.0, losses.tack_s), max(0.0, losses.gybe_s)
    start = np.asarray(start_xy_m, dtype=float)
    start_clearance = float(_point_clearances(start[None], zones)[0])
    if start_clearance < 0:
        return None

    # Nodes: 0 the start, then the zones' corners, then each mark's circle.
    corners = _zone_nodes(zones, margin_m)
    circles = []
    for mark in marks:
        angles = np.arange(CIRCLE_NODES) * 2 * math.pi / CIRCLE_NODES
        radius = mark.acceptance_m * (1 - 1e-6)
        circles.append(np.asarray(mark.xy_m)[None] + radius * np.stack([np.cos(angles), np.sin(angles)], axis=1))
    nodes = np.vstack([start[None], corners, *circles])
    mark_of = np.concatenate([[-1] * (1 + len(corners)), *[[k] * CIRCLE_NODES for k in range(len(marks))]])
    if zones:
        ok = _point_clearances(nodes, zones) >= margin_m - _CLEAR_TOL_M
        ok[0] = True
    else:
        ok = np.ones(len(nodes), dtype=bool)
    keep = np.flatnonzero(ok)
    nodes, mark_of = nodes[keep], mark_of[keep]
    count = len(nodes)
    # A segment from the start keeps what clearance the start has, up to the margin.
    required = np.full(count, margin_m)
    required[0] = min(margin_m, start_clearance)

    grid_src, grid_dst = np.meshgrid(np.arange(count), np.arange(count), indexing="ij")
    src, dst = grid_src.ravel(), grid_dst.ravel()
    useful = (src != dst) & (dst != 0) & ~((mark_of[src] >= 0) & (mark_of[src] == mark_of[dst]))
    # A corner or a mark's node is only ever left for a corner or a later mark's node.
    useful &= (mark_of[dst] < 0) | (mark_of[dst] > mark_of[src])
    pairs = np.stack([src[useful], dst[useful]], axis=1)
    edges = _edges(nodes, pairs, model, wind_from, zones, required, margin_m)
    edge_cost_s = edges.cost_s + edges.inner_tacks * tack_s + edges.inner_gybes * gybe_s
    first_side = _side(edges.first_rad, wind_from)
    last_side = _side(edges.last_rad, wind_from)
    last_half = _half(edges.last_rad, wind_from)
    bounds = np.searchsorted(edges.src, np.arange(count + 1))

    # Progress through the marks on arriving at a node (a node may lie inside several circles in turn).
    n_marks = len(marks)
    advance = np.zeros((n_marks + 1, count), dtype=int)
    hold = np.zeros((n_marks + 1, count))
    for layer in range(n_marks + 1):
        for v in range(count):
            k, extra = layer, 0.0
            while k < n_marks and math.dist(nodes[v], marks[k].xy_m) < marks[k].acceptance_m:
                extra += marks[k].hold_s if k < n_marks - 1 else 0.0
                k += 1
            advance[layer, v], hold[layer, v] = k, extra

    def state_of(layer: int, node: int, side: int, half: int) -> int:
        return ((layer * count + node) * 3 + side + 1) * 2 + half

    size = (n_marks + 1) * count * 6
    best = np.full(size, np.inf)
    heading_of = np.zeros(size)
    pred_state = np.full(size, -1)
    pred_edge = np.full(size, -1)
    h0 = float(start_heading_rad)
    s0 = state_of(int(advance[0, 0]), 0, int(_side(h0, wind_from)), int(_half(h0, wind_from)))
    best[s0], heading_of[s0] = float(hold[0, 0]), h0
    heap = [(best[s0], s0)]
    allowed: dict[tuple[int, int], np.ndarray] = {}
    goal = -1
    while heap:
        t, s = heapq.heappop(heap)
        if t > best[s]:
            continue
        layer, node = divmod(s // 6, count)
        if layer == n_marks:
            goal = s
            break
        key = (node, layer)
        if key not in allowed:
            span = np.arange(bounds[node], bounds[node + 1])
            to = mark_of[edges.dst[span]]
            allowed[key] = span[(to < 0) | (to == layer)]
        idx = allowed[key]
        if not len(idx):
            continue
        h = heading_of[s]
        side_in = int(_side(h, wind_from))
        change = side_in * first_side[idx] < 0
        bow = np.abs(wrap_pi(h - wind_from) - wrap_pi_array(edges.first_rad[idx] - wind_from)) <= math.pi
        penalty = np.where(change, np.where(bow, tack_s, gybe_s), 0.0)
        to_node = edges.dst[idx]
        arrival = t + penalty + edge_cost_s[idx] + hold[layer, to_node]
        new_layer = advance[layer, to_node]
        new_state = ((new_layer * count + to_node) * 3 + last_side[idx] + 1) * 2 + last_half[idx]
        for n in np.flatnonzero(arrival < best[new_state]):
            ns = int(new_state[n])
            if arrival[n] < best[ns]:
                best[ns] = arrival[n]
                heading_of[ns] = edges.last_rad[idx[n]]
                pred_state[ns], pred_edge[ns] = s, idx[n]
                heapq.heappush(heap, (float(arrival[n]), ns))
    if goal < 0:
        return None

    chain = []
    s = goal
    while pred_edge[s] >= 0:
        chain.append(int(pred_edge[s]))
        s = int(pred_state[s])
    chain.reverse()
    points = [start]
    tacks = gybes = 0
    h = h0
    for e in chain:
        if _side(h, wind_from) * first_side[e] < 0:
            through_bow = abs(wrap_pi(h - wind_from) - wrap_pi(float(edges.first_rad[e]) - wind_from)) <= math.pi
            tacks, gybes = tacks + through_bow, gybes + (not through_bow)
        tacks += int(edges.inner_tacks[e])
        gybes += int(edges.inner_gybes[e])
        corners = edges.mid_xy[e]
        points.extend(corners[np.all(np.isfinite(corners), axis=1)])
        points.append(nodes[edges.dst[e]])
        h = float(edges.last_rad[e])
    return OptimalRoute(
        xy_m=np.array(points, dtype=float).reshape(-1, 2),
        time_s=float(best[goal]),
        tacks=int(tacks),
        gybes=int(gybes),
        losses=losses,
        margin_m=margin_m,
    )


# --- the manoeuvre losses, measured ----------------------------------------------------------------------


@functools.lru_cache(maxsize=1)
def _boat_model() -> BoatModel:
    return BoatModel()


def manoeuvre_loss(
    tws_m_s: float,
    twa_rad: float,
    *,
    polar: Polar | None = None,
    control: ControlParams | None = None,
    sea: Sea | None = None,
) -> tuple[float, float, bool]:
    """(time lost s, the straight run's VMG m/s, whether the boom came across) by changing from twa_rad with
    the wind on port to the mirror course with it on starboard (a tack below pi/2, a gybe above), against
    sailing straight on: the extra time the manoeuvring boat needs to make the straight boat's progress
    along the VMG direction, MEASURE_WINDOW_S after the command. sea: waves travelling with the wind (None:
    calm water); both runs start from the same settled state, so they meet the same waves."""
    polar = polar if polar is not None else reference_polar()
    control = control if control is not None else ControlParams()
    model = _boat_model()
    wind = wind_for(twa_rad=twa_rad, tws_m_s=tws_m_s)  # the boat on heading 0, the wind from twa_rad
    loop = ClosedLoop(model, wind_xy_m_s=wind, wave=sea.wave(wind) if sea else CALM_WATER, control=control)
    initial = start_state(speed_m_s=polar.boat_speed_m_s(twa_rad=twa_rad, tws_m_s=tws_m_s))
    _, _, awa, aws = apparent_wind(
        FLOAT_OPS, yaw=0.0, vel_x=initial[S.SURGE], vel_y=0.0, wind_x=wind[0], wind_y=wind[1]
    )
    trim = sail_reference_rad(
        apparent_wind_angle_rad=awa,
        apparent_wind_speed_m_s=aws,
        sail_stretching=model.params.sail_stretching,
        params=control,
    )
    initial[S.SAIL] = trim if math.isfinite(trim) else 0.0  # the boom on its proper side from the start
    settled = loop.run(loop.initial(initial), duration_s=SETTLE_S, heading_ref_rad=0.0).final
    straight = loop.run(settled, duration_s=MEASURE_WINDOW_S, heading_ref_rad=0.0)
    turned = loop.run(settled, duration_s=MEASURE_WINDOW_S, heading_ref_rad=wrap_pi(2.0 * twa_rad))
    direction = np.array([math.cos(twa_rad), math.sin(twa_rad)]) * (1.0 if twa_rad < math.pi / 2 else -1.0)
    origin = settled.boat[:2]
    straight_progress = float((straight.final.boat[:2] - origin) @ direction)
    turned_progress = float((turned.final.boat[:2] - origin) @ direction)
    vmg = straight_progress / MEASURE_WINDOW_S
    flipped = turned.final.boom_side is not None and turned.final.boom_side != settled.boom_side
    if vmg <= 0:
        return math.inf, vmg, flipped
    return (straight_progress - turned_progress) / vmg, vmg, flipped


def _measure(polar: Polar, tws_m_s: float, control: ControlParams) -> ManoeuvreLosses:
    up_rad, down_rad = best_vmg_angles_rad(polar, tws_m_s)
    tack_s, up_vmg, _ = manoeuvre_loss(tws_m_s, up_rad, polar=polar, control=control)
    # Near dead downwind the mirror course may be sailed by the lee, the boom never coming across: that
    # is no gybe. The gybe is then measured at the nearest angle toward the beam where the boom does.
    gybe_rad = down_rad
    while True:
        gybe_s, down_vmg, flipped = manoeuvre_loss(tws_m_s, gybe_rad, polar=polar, control=control)
        if flipped or gybe_rad <= math.pi / 2 + GYBE_SEARCH_STEP_RAD:
            break
        gybe_rad -= GYBE_SEARCH_STEP_RAD
    return ManoeuvreLosses(
        tack_s=tack_s,
        gybe_s=gybe_s,
        tws_m_s=tws_m_s,
        tack_twa_rad=up_rad,
        gybe_twa_rad=gybe_rad,
        best_downwind_twa_rad=down_rad,
        upwind_vmg_m_s=up_vmg,
        downwind_vmg_m_s=down_vmg,
    )


@functools.lru_cache(maxsize=32)
def _measured_reference(tws_m_s: float) -> ManoeuvreLosses:
    return _measure(reference_polar(), tws_m_s, ControlParams())


def measure_manoeuvre_losses(tws_m_s: float, *, polar: Polar | None = None) -> ManoeuvreLosses:
    """The time a tack at the polar's best-VMG angle and a gybe at its best downwind VMG angle lose, measured
    on the 6-DoF model with the autopilot's own heading controller and sail law (runner.closed_loop, the
    default control parameters): the boat starts at polar speed with the sail trimmed, settles for SETTLE_S
    on the first course, then for MEASURE_WINDOW_S either sails straight on or is commanded onto the mirror
    course; the loss is the extra time the manoeuvring boat needs to make the progress along the VMG
    direction that the straight one made (`manoeuvre_loss`). Where the boom does not come across at the
    best downwind angle (the mirror course sailed by the lee), the gybe is measured at the nearest angle
    toward the beam, GYBE_SEARCH_STEP_RAD apart, where it does.

    Measured when called, not a constant (the helm changes); cached per wind speed for the reference polar
    (about 1-2 s the first time, the model's compilation included)."""
    if not (math.isfinite(tws_m_s) and tws_m_s > 0):
        raise ValueError(f"tws_m_s must be finite and > 0, got {tws_m_s!r}")
    if polar is None:
        return _measured_reference(round(float(tws_m_s), 6))
    return _measure(polar, float(tws_m_s), ControlParams())


# --- scenarios --------------------------------------------------------------------------------------------


def steady_wind(scenario: Scenario) -> tuple[float, float] | None:
    """(speed m/s, toward rad) of the scenario's wind when it is steady (no gusts, no shift that changes it),
    else None."""
    environment = scenario.environment
    speed, toward = parse_wind(environment.wind)
    if environment.gusts_m_s > 0:
        return None
    for text in environment.shifts:
        shift = parse_shift(text)
        if not (math.isclose(shift.speed_m_s, speed, abs_tol=1e-9) and abs(wrap_pi(shift.toward_rad - toward)) < 1e-9):
            return None
    return speed, toward


def scenario_marks(scenario: Scenario) -> tuple[Mark, ...]:
    """The waypoints up to the target with their acceptance radii (param2, 0: NAV_ACCEPT_M) and holds (param1)."""
    parameters = dict(vehicle_parameters(scenario))
    default_m = float(parameters.get("NAV_ACCEPT_M", ParameterTable().get("NAV_ACCEPT_M")))
    items = [
        item for item in scenario.plan.mission[1 : scenario.target_seq + 1] if item.command == M.MAV_CMD_NAV_WAYPOINT
    ]
    marks = []
    for item, xy in zip(items, scenario.waypoints_xy_m, strict=True):
        radius = float(item.param2) if math.isfinite(item.param2) and item.param2 > 0 else default_m
        hold = float(item.param1) if math.isfinite(item.param1) and item.param1 > 0 else 0.0
        marks.append(Mark(xy_m=(float(xy[0]), float(xy[1])), acceptance_m=radius, hold_s=hold))
    return tuple(marks)


def scenario_margin_m(scenario: Scenario) -> float:
    """SAFE_MARGIN_M as the vehicle has it in this scenario (its planner's parameters, then its own)."""
    parameters = dict(vehicle_parameters(scenario))
    return float(parameters.get("SAFE_MARGIN_M", ParameterTable().get("SAFE_MARGIN_M")))


def optimal_route(
    scenario: Scenario, *, losses: ManoeuvreLosses | None = None, polar: Polar | None = None
) -> OptimalRoute | None:
    """The scenario's time-optimal route (see the module's docstring), or None when its wind is not steady
    or no route exists. losses: measured on the model at the scenario's wind speed unless given."""
    import time

    begin = time.perf_counter()
    wind = steady_wind(scenario)
    if wind is None or wind[0] <= 0:
        return None
    tws_m_s, toward_rad = wind
    route = plan_optimal_route(
        start_xy_m=scenario.start_xy_m,
        start_heading_rad=scenario.start_yaw_rad,
        marks=scenario_marks(scenario),
        zones=zones_of(scenario),
        margin_m=scenario_margin_m(scenario),
        wind_toward_rad=toward_rad,
        tws_m_s=tws_m_s,
        polar=polar if polar is not None else reference_polar(),
        losses=losses if losses is not None else measure_manoeuvre_losses(tws_m_s),
    )
    if route is None:
        return None
    return dataclasses.replace(
        route, lower_bound=scenario.environment.waves is not None, compute_s=time.perf_counter() - begin
    )


def optimal_time_s(scenario: Scenario, *, losses: ManoeuvreLosses | None = None) -> float | None:
    """The best possible time from the release to reaching the last waypoint, s; None when the wind is not
    steady (gusts, shifts) or no route exists. A lower bound in waves (calm-water polar)."""
    route = optimal_route(scenario, losses=losses)
    return None if route is None else route.time_s
