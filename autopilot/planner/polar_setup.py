"""What both polar planners make of a request before they search: the wind, the boat's speed by course,
the horizon, the beat, the tack lock, the next leg and the obstacles within reach.

One place, so the multi-start IPOPT planner (`polar_planner`) and the bounded one (`bounded`) plan the
same problem and their costs can be compared.
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import numpy as np

from autopilot.envelope import ENVELOPE_TWA_DEG, HelmEnvelope, course_factors
from autopilot.planner.problem import PlanRequest, capsule_table, clearances
from sailcommon.angles import wrap_pi_array
from sailcommon.manoeuvres import through_bow, wind_side
from sailcommon.polar import Polar

__all__ = [
    "BEAT_MARGIN_RAD",
    "DEAD_RUN_FIT_DEG",
    "POLAR_SPEED_CEILING_FACTOR",
    "CostWeights",
    "PolarSetup",
    "SpeedModel",
    "CURVE_TWA_RAD",
    "along_curve",
    "beating",
    "polar_function",
    "polar_setup",
]

BEAT_MARGIN_RAD = math.radians(3.0)
"""a goal this close outside the no-go zone is still beaten to (close-hauled courses, tack patterns)"""
POLAR_SPEED_CEILING_FACTOR = 1.2  # the boat may beat its polar a little (gusts, surfing)
TWS_STEP_M_S = 0.05
"""wind speeds the speed curve is tabulated at: linear between them, within 0.1 mm/s of the spline at the
median and a few mm/s at worst, inside the no-go zone where the spline meets zero"""
DEAD_RUN_FIT_DEG = 145.0
"""from this true wind angle to 180 deg the table is replaced by an even fit (see _even_smoothed)"""
CURVE_STEP_RAD = math.radians(0.5)
CURVE_TWA_RAD = np.arange(361) * CURVE_STEP_RAD
"""true wind angles 0-180 deg, 0.5 deg apart: where a plan's speed curve is sampled"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class CostWeights:
    """The plan cost's terms and the horizon, shared by both polar planners (their parameters carry one)."""

    horizon_s: float = 60.0
    """the longest horizon; it shrinks to about 1.3 x the time the goal needs at the best VMG"""
    min_horizon_s: float = 10.0
    steps: int = 30
    margin_m: float = 2.0
    soft_margin_m: float = 6.0
    w_distance: float = 1.0
    w_terminal: float = 1.0
    w_turn: float = 30.0
    """per rad^2 of course change between intervals: a tack (~1.5 rad) costs what ~10 s of sailing does"""
    w_first_turn: float = 20.0
    w_next_leg: float = 1.0
    """the turn at the goal onto the next leg, as a fraction of w_turn (when the horizon reaches the goal)"""
    w_soft_obstacle: float = 5.0
    tack_speed_fraction: float = 0.6
    """below this fraction of the polar speed the boat may not tack in the first `tack_lock_s` (it would stall in irons)"""
    tack_lock_s: float = 10.0


def polar_function(polar: Polar) -> ca.Function:
    """speed(cos_twa, tws) as a cubic B-spline over the table, each wind speed's column first smoothed in
    angle (see _even_smoothed)."""
    cos_grid = np.cos(polar.twa_rad)[::-1]  # ascending: 180 deg .. 0 deg
    speeds = _even_smoothed(polar)[::-1, :]  # rows follow cos_grid
    tws_grid = np.concatenate([[0.0], polar.tws_m_s])  # calm: no speed
    table = np.concatenate([np.zeros((speeds.shape[0], 1)), speeds], axis=1)
    values = table.ravel(order="F")  # first grid dimension fastest
    return ca.interpolant("polar", "bspline", [cos_grid.tolist(), tws_grid.tolist()], values.tolist())


def _even_smoothed(polar: Polar) -> np.ndarray:
    """The speed table with its dead-run end (DEAD_RUN_FIT_DEG to 180 deg) replaced, per wind speed, by a
    least-squares fit in (TWA - 180 deg)^2: even about the dead run, as a polar is. Why: the planner's spline
    runs in cos(TWA), which crowds the 5 deg grid there (cos(175 deg) - cos(180 deg) = 0.004), so a measured
    dip of 3 mm/s at the dead run became a steep wiggle and downwind plans took 176 IPOPT iterations
    instead of 4. The fit stays within 8 mm/s of the shipped table. (The other crowded end, near 0 deg,
    lies in the no-go zone, which plans never enter.)"""
    degrees = np.degrees(polar.twa_rad)
    end = degrees >= DEAD_RUN_FIT_DEG
    u = (degrees[end] - 180.0) ** 2
    basis = np.column_stack([np.ones_like(u), u, u**2])
    table = polar.speed_m_s.copy()
    coefficients, *_ = np.linalg.lstsq(basis, table[end], rcond=None)
    table[end] = basis @ coefficients
    return np.maximum(table, 0.0)


ENVELOPE_RAMP_SAMPLES = 9
"""a bin the helm cannot hold is faded out over this many curve samples (4 deg) at its edges, so the Newton
steps see a slope, not a cliff"""
RELAXED_VMG_FRACTION = 0.1
"""when the envelope's courses make good less than this fraction of what the whole polar does toward the
goal, the plan uses the whole polar (and says so): a course held badly beats none"""


class SpeedModel:
    """The polar as the planners use it: the spline (for CasADi) and, per plan, its curve by course; and
    the helm's envelope (autopilot.envelope), which takes the courses the helm cannot hold out of the curve."""

    def __init__(self, polar: Polar, envelope: HelmEnvelope | None = None) -> None:
        self.polar = polar
        self.envelope = envelope
        degrees = np.degrees(CURVE_TWA_RAD)
        self._curve_bins = np.argmin(np.abs(degrees[:, None] - np.array(ENVELOPE_TWA_DEG)[None, :]), axis=1)
        self.spline = polar_function(polar)
        self.tws_max = float(polar.tws_m_s[-1]) * (1.0 - 1e-9)  # the spline's support ends at the last column
        # The spline along a fine TWA grid at wind speeds TWS_STEP_M_S apart, once: a plan interpolates
        # its wind speed's curve from the two nearest (a CasADi call per point costs ~20 us, hundreds per
        # plan; one call along the grid 0.25 ms, a re-plan's budget is 5).
        self._tws_grid = np.append(np.arange(0.0, self.tws_max, TWS_STEP_M_S), self.tws_max)
        cos_grid, tws_grid = np.meshgrid(np.cos(CURVE_TWA_RAD), self._tws_grid, indexing="ij")
        along = self.spline.map(cos_grid.size)
        values = np.array(along(np.vstack([cos_grid.ravel(), tws_grid.ravel()]))).reshape(cos_grid.shape)
        self._curves = np.maximum(values, 0.0)  # (cos, tws)
        self.top_speed_m_s = float(np.max(POLAR_SPEED_CEILING_FACTOR * polar.speed_m_s))

    def held_mask(self, held: tuple[bool, ...]) -> np.ndarray:
        """1 along CURVE_TWA_RAD where the bin is held; where not, 0, faded in from a held neighbour's edge
        (a held course keeps its whole speed up to its bin's edge)."""
        steps = np.array(held, dtype=float)[self._curve_bins]
        kernel = np.ones(ENVELOPE_RAMP_SAMPLES) / ENVELOPE_RAMP_SAMPLES
        padded = np.pad(steps, ENVELOPE_RAMP_SAMPLES // 2, mode="edge")
        return np.where(steps > 0, 1.0, np.convolve(padded, kernel, mode="valid"))

    def curve(self, tws_m_s: float) -> np.ndarray:
        """Boat speed at CURVE_TWA_RAD for this wind speed (at most tws_max)."""
        tws = min(max(tws_m_s, 0.0), self.tws_max)
        upper = min(int(np.searchsorted(self._tws_grid, tws, side="right")), len(self._tws_grid) - 1)
        low, high = self._tws_grid[upper - 1], self._tws_grid[upper]
        weight = (tws - low) / (high - low)
        return (1.0 - weight) * self._curves[:, upper - 1] + weight * self._curves[:, upper]


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PolarSetup:
    wind_from_rad: float
    """where the true wind comes from, ENU"""
    tws_m_s: float
    """the true wind speed the plan uses (at most the polar's strongest)"""
    steps: int
    speed_curve: np.ndarray
    """boat speed at CURVE_TWA_RAD"""
    close_hauled_rad: float
    """the angle off the wind of the best speed to windward, outside the no-go zone"""
    speed_slope: np.ndarray
    """its derivative in the true wind angle (central differences), for Newton steps"""
    speed_curvature: np.ndarray
    """and the derivative of that"""
    vmg_m_s: float
    """best speed made good toward the goal (beating to a goal beyond the horizon: to windward)"""
    beat_cos: float
    """beating to a goal beyond the horizon: cos of the best-VMG angle off the wind; else 0"""
    beating: bool
    horizon_s: float
    dt_s: float
    table: np.ndarray
    """capsules (capsule_table) the boat can reach within the horizon"""
    tack_lock: float
    """+1/-1: the first `tack_lock_s` keep this side of the wind; 0: free"""
    lock_steps: int
    next_leg: tuple[float, float]
    """(course onto the next leg at the goal, 1 when it counts else 0)"""
    held_bins: tuple[bool, ...] | None = None
    """the helm envelope's bins the speed curve keeps (None: no envelope, the whole polar)"""
    envelope_relaxed: bool = False
    """no held course made good toward the goal: the curve is the whole polar's"""

    def speed(self, course_rad: np.ndarray | float) -> np.ndarray:
        """Boat speed on a course (any shape), interpolated along the curve."""
        return along_curve(self.speed_curve, self.twa(course_rad))

    def twa(self, course_rad: np.ndarray | float) -> np.ndarray:
        """|true wind angle| of a course (any shape), 0..pi."""
        return np.abs(wrap_pi_array(np.asarray(course_rad) - self.wind_from_rad))

    def parameters(self, request: PlanRequest) -> np.ndarray:
        """The values the cost is a function of, besides the courses and obstacles (see course_cost)."""
        return np.concatenate(
            [
                [request.x_m, request.y_m, request.yaw_rad],
                [self.wind_from_rad, self.tws_m_s],
                request.goal_xy_m,
                self.next_leg,
                [self.vmg_m_s, self.beat_cos, self.dt_s, self.tack_lock, self.lock_steps],
            ]
        )


def along_curve(curve: np.ndarray, twa_rad: np.ndarray) -> np.ndarray:
    """A curve sampled at CURVE_TWA_RAD, linear between the samples, at |TWA| in 0..pi. (The grid is
    even: the index is a division, several times faster than np.interp's search, which a plan's hundreds of
    candidates feel.)"""
    position = twa_rad / CURVE_STEP_RAD
    index = np.minimum(position.astype(int), curve.size - 2)
    return curve[index] + (position - index) * (curve[index + 1] - curve[index])


def beating(request: PlanRequest, wind_from: float) -> bool:
    """Whether the goal lies upwind (within the no-go zone and BEAT_MARGIN_RAD of the wind): a beat."""
    bearing = math.atan2(request.goal_xy_m[1] - request.y_m, request.goal_xy_m[0] - request.x_m)
    return abs(math.remainder(bearing - wind_from, 2 * math.pi)) < request.no_go_rad + BEAT_MARGIN_RAD


def polar_setup(request: PlanRequest, model: SpeedModel, weights: CostWeights) -> PolarSetup:
    p = weights
    wind_from = math.atan2(request.wind_xy_m_s[1], request.wind_xy_m_s[0]) + math.pi
    # Beyond the table's strongest wind the spline is zero: plan with its last column (what is known).
    tws = min(math.hypot(*request.wind_xy_m_s), model.tws_max)
    bearing = math.atan2(request.goal_xy_m[1] - request.y_m, request.goal_xy_m[0] - request.x_m)
    offsets = np.radians(np.arange(-90, 91, 5))
    sailable = np.abs(wrap_pi_array(bearing + offsets - wind_from)) >= request.no_go_rad
    if not np.any(sailable):  # a no-go zone of 90 deg or more (NAV_NOGO_RAD stays below): what is left
        sailable[:] = True

    def best_vmg(curve: np.ndarray) -> float:
        courses = bearing + offsets
        return float(
            np.max((along_curve(curve, np.abs(wrap_pi_array(courses - wind_from))) * np.cos(offsets))[sailable])
        )

    curve = model.curve(tws)
    vmg = best_vmg(curve)
    held, relaxed = None, False
    if model.envelope is not None and request.use_envelope:
        factors, holds = course_factors(
            model.envelope,
            motion_rad_s=request.sea_motion_rad_s,
            evidence=request.hold_evidence,
            polar_speed_m_s=along_curve(curve, np.radians(ENVELOPE_TWA_DEG)),
            limit_rad=request.hold_limit_rad,
        )
        masked = curve * np.interp(np.degrees(CURVE_TWA_RAD), ENVELOPE_TWA_DEG, factors)
        if math.isfinite(request.hold_limit_rad):
            held = holds
            masked = masked * model.held_mask(holds)
        held_vmg = best_vmg(masked)
        if held_vmg > RELAXED_VMG_FRACTION * vmg:
            curve, vmg = masked, held_vmg
        else:
            relaxed = True

    def speed(course):
        return along_curve(curve, np.abs(wrap_pi_array(np.asarray(course) - wind_from)))

    distance = math.hypot(request.goal_xy_m[0] - request.x_m, request.goal_xy_m[1] - request.y_m)
    horizon = min(p.horizon_s, max(p.min_horizon_s, 1.3 * distance / max(vmg, 0.05)))
    beat_cos = 0.0
    is_beat = beating(request, wind_from)
    close, windward = _best_windward(speed, wind_from, request.no_go_rad)
    if is_beat and horizon >= p.horizon_s and windward > 0.0:
        # Beating to a goal beyond the horizon, time to go is the windward distance over the best windward
        # VMG (see the cost's distance_equivalent). (A horizon that reaches the goal ends there anyway.)
        vmg, beat_cos = windward, math.cos(close)
    dt = horizon / p.steps
    # Only obstacles the boat can reach within the horizon constrain this plan (fewer, faster solves).
    reach = horizon * model.top_speed_m_s + p.soft_margin_m
    table = capsule_table(request.obstacles)
    table = table[clearances([[request.x_m, request.y_m]], table)[0] < reach]
    lock = _tack_lock(request, wind_from, float(speed(request.yaw_rad)), p.tack_speed_fraction)
    return PolarSetup(
        wind_from_rad=wind_from,
        tws_m_s=tws,
        steps=p.steps,
        speed_curve=curve,
        close_hauled_rad=close,
        speed_slope=(slope := np.gradient(curve, CURVE_STEP_RAD)),
        speed_curvature=np.gradient(slope, CURVE_STEP_RAD),
        vmg_m_s=vmg,
        beat_cos=beat_cos,
        beating=is_beat,
        horizon_s=horizon,
        dt_s=dt,
        table=table,
        tack_lock=lock,
        lock_steps=math.ceil(p.tack_lock_s / dt),
        next_leg=_next_leg(request, wind_from, reaches_goal=horizon < p.horizon_s),
        held_bins=held,
        envelope_relaxed=relaxed,
    )


def _best_windward(speed, wind_from: float, no_go_rad: float) -> tuple[float, float]:
    """(angle off the wind, speed made good to windward) of the best course to windward outside the no-go
    zone, 0.5 deg apart from its edge to the beam (just the beam for a zone of 90 deg or more)."""
    edge = min(math.degrees(no_go_rad), 90.0)
    off_wind = np.radians(np.arange(edge, 90.25, 0.5))
    windward = speed(wind_from + off_wind) * np.cos(off_wind)
    pointing = int(np.argmax(windward))
    return float(off_wind[pointing]), float(windward[pointing])


def _tack_lock(request: PlanRequest, wind_from: float, polar_speed_m_s: float, fraction: float) -> float:
    """The side of the wind the plan's first `tack_lock_s` must keep (+1/-1), or 0: free.

    A tack the vehicle has begun (its commanded course across the wind from its heading, the short way
    through head to wind) is finished: a re-plan that turned back would leave the boat in irons, and its
    announced tack undone. Without way on, a new tack would end in irons too: the boat keeps its side."""
    heading_side = 1 if math.sin(request.yaw_rad - wind_from) >= 0 else -1
    if request.course_ref_rad is not None:
        course_side = wind_side(request.course_ref_rad, wind_from)
        if course_side not in (0, heading_side) and through_bow(request.yaw_rad, request.course_ref_rad, wind_from):
            return float(course_side)
    slow = request.speed_m_s < fraction * polar_speed_m_s
    return float(heading_side) if slow else 0.0


def _next_leg(request: PlanRequest, wind_from: float, *, reaches_goal: bool) -> tuple[float, float]:
    """(course onto the next leg, weight 1 or 0). A next leg inside the no-go zone starts close-hauled on
    the tack nearer its bearing."""
    if request.next_goal_xy_m is None or not reaches_goal:
        return 0.0, 0.0
    (gx, gy), (nx, ny) = request.goal_xy_m, request.next_goal_xy_m
    bearing = math.atan2(ny - gy, nx - gx)
    twa = math.remainder(bearing - wind_from, 2 * math.pi)
    if abs(twa) < request.no_go_rad:
        bearing = wind_from + math.copysign(request.no_go_rad, twa)
    return bearing, 1.0  # no unwrapping needed: the cost is periodic in it
