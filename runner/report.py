"""One figure per run, in the style of the seed paper's figures: a map in local metres
(x East, y North) with the boat's true track, the plans it flew, the obstacles and
fence zones, the wind, the start and the waypoints with their acceptance circles.

Drawn on a bare `matplotlib.figure.Figure` with the Agg canvas, never through pyplot:
no global state, so runs can be drawn from worker threads and on machines without a
display."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.offsetbox import AnchoredOffsetbox, DrawingArea, TextArea, VPacker
from matplotlib.patches import Circle, FancyArrow, Patch, Polygon

from autopilot.params import ParameterTable
from runner.metrics import Zone, signed_clearances, zones_of
from runner.record import RunRecord, column
from runner.scenario import Scenario
from runner.setup import vehicle_parameters
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.wind_text import from_compass_deg, wind_from_text
from sitl.run_cli import parse_wind

__all__ = ["figure", "write_figure"]

FIGSIZE_IN = (7.0, 5.0)
DPI = 120
_MARGIN_FRACTION = 0.08
_MIN_MARGIN_M = 5.0
_TRACK_COLOUR = "tab:blue"
_PLAN_COLOUR = "tab:orange"
_ZONE_COLOUR = "0.6"
_WIND_BOX_PT = 44.0
"""side of the square the wind arrow is drawn in, points"""
_CORNER_FRACTION = 0.25
"""the part of each axis the corner box (wind arrow and its text) is taken to cover when choosing a corner"""
_CORNERS = ("upper left", "upper right", "lower left", "lower right")


def write_figure(path: Path, *, scenario: Scenario, record: RunRecord, result: dict[str, Any]) -> Path:
    """Draw the run and save it as a PNG at `path` (its folder is created); returns `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = figure(scenario=scenario, record=record, result=result)
    fig.savefig(path, dpi=DPI, bbox_inches="tight", format="png")
    return path


def figure(*, scenario: Scenario, record: RunRecord, result: dict[str, Any]) -> Figure:
    """The run's map as a Figure (with an Agg canvas attached, so it can be saved or rendered)."""
    fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()

    track_xy_m = _track(record)
    zones = zones_of(scenario)
    waypoints = _waypoints(scenario)
    start_xy_m = np.asarray(scenario.start_xy_m, dtype=float)

    # Drawn bottom up (zones, plans, track, markers); listed in the legend by importance.
    zone_handles = _draw_zones(ax, zones)
    handles = _draw_plans(ax, record)
    if len(track_xy_m):
        (line,) = ax.plot(track_xy_m[:, 0], track_xy_m[:, 1], color=_TRACK_COLOUR, lw=1.8, zorder=4, label="track")
        handles.insert(0, line)
    handles += ax.plot(
        *start_xy_m, "o", ms=7, mfc="tab:green", mec="black", mew=0.8, zorder=6, label="start", ls="none"
    )
    handles += _draw_waypoints(ax, waypoints) + zone_handles

    limits = _frame(ax, track_xy_m, start_xy_m, waypoints, zones)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (East), m")
    ax.set_ylabel("y (North), m")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_title(_title(scenario, result), fontsize=10)

    notes = [_wind_text(scenario)]
    if zones and result.get("min_clearance_m") is not None:
        notes.append(f"min clearance {result['min_clearance_m']:.1f} m")
    corner = _emptiest_corner(limits, track_xy_m, record, start_xy_m, waypoints, zones)
    box = _wind_box(scenario, notes, corner)
    ax.add_artist(box)
    limits = _clear_of(ax, box, corner, limits, np.concatenate([track_xy_m.reshape(-1, 2), start_xy_m.reshape(1, 2)]))
    _legend(ax, handles, limits)
    return fig


def wind_box_extent(fig: Figure) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) in metres that the figure's wind box covers (tests hold the track out of it)."""
    ax = fig.axes[0]
    box = next(artist for artist in ax.artists if isinstance(artist, AnchoredOffsetbox))
    return _extent_m(ax, box)


def _extent_m(ax: Any, box: AnchoredOffsetbox) -> tuple[float, float, float, float]:
    canvas = ax.figure.canvas
    canvas.draw()
    corners = box.get_window_extent(canvas.get_renderer()).get_points()
    (x0, y0), (x1, y1) = ax.transData.inverted().transform(corners)
    return float(x0), float(x1), float(y0), float(y1)


def _clear_of(
    ax: Any, box: AnchoredOffsetbox, corner: str, limits: tuple[float, float, float, float], points_m: np.ndarray
) -> tuple[float, float, float, float]:
    """Grow the map on the box's side (above an upper corner, below a lower one) until the box, as drawn,
    covers none of the points: the corner's estimate (_emptiest_corner) picks the best place, but on a
    course that fills every corner (one that starts by going west, then turns back east) only room made for
    it keeps the track in sight. -> the limits set."""
    x0, x1, y0, y1 = limits
    for _ in range(6):
        bx0, bx1, by0, by1 = _extent_m(ax, box)
        covered = (points_m[:, 0] >= bx0) & (points_m[:, 0] <= bx1) & (points_m[:, 1] >= by0) & (points_m[:, 1] <= by1)
        if not covered.any():
            break
        grow_m = (by1 - by0) * 1.1
        if "upper" in corner:
            y1 += grow_m
        else:
            y0 -= grow_m
        ax.set_ylim(y0, y1)
    return x0, x1, y0, y1


def _track(record: RunRecord) -> np.ndarray:
    """(N, 2) the true positions from the release to the end of the run (the last frame without an end)."""
    truth = record.truth
    if not len(truth):
        return np.empty((0, 2))
    t_s = column(truth, "t_s")
    end_s = record.end_s if record.end_s is not None else float(t_s[-1])
    # The tolerance takes in frames whose time was rounded on the way (as metrics.summarise does).
    running = (t_s >= record.release_s - 1e-9) & (t_s <= end_s + 1e-9)
    return np.stack([column(truth, "pos_x")[running], column(truth, "pos_y")[running]], axis=1)


def _waypoints(scenario: Scenario) -> list[tuple[np.ndarray, float]]:
    """(xy_m, acceptance radius m) of each navigation waypoint, the target last."""
    # The vehicle's default radius is a parameter the scenario (or its planner set-up) may change.
    default_m = dict(vehicle_parameters(scenario)).get("NAV_ACCEPT_M", ParameterTable().get("NAV_ACCEPT_M"))
    items = [
        item
        for item in scenario.plan.mission[1:]
        if item.command in (M.MAV_CMD_NAV_WAYPOINT, M.MAV_CMD_NAV_LOITER_UNLIM)
    ]
    return [
        (
            np.asarray(xy, dtype=float),
            float(item.param2) if math.isfinite(item.param2) and item.param2 > 0 else default_m,
        )
        for item, xy in zip(items, scenario.waypoints_xy_m, strict=True)
    ]


def _draw_zones(ax: Any, zones: list[Zone]) -> list[Any]:
    handles: list[Any] = []
    kinds = {inclusion for _, inclusion, _ in zones}
    for kind, inclusion, shape in zones:
        style: dict[str, Any] = (
            {"fill": False, "ec": "0.35", "ls": "--", "lw": 1.0, "zorder": 1}
            if inclusion
            else {"fc": _ZONE_COLOUR, "ec": "0.3", "lw": 0.8, "alpha": 0.8, "zorder": 2}
        )
        patch = Circle((shape[0], shape[1]), shape[2], **style) if kind == "circle" else Polygon(shape, **style)
        ax.add_patch(patch)
    if False in kinds:
        handles.append(Patch(fc=_ZONE_COLOUR, ec="0.3", lw=0.8, alpha=0.8, label="obstacle / exclusion"))
    if True in kinds:
        handles.append(Patch(fill=False, ec="0.35", ls="--", lw=1.0, label="inclusion zone"))
    return handles


def _draw_plans(ax: Any, record: RunRecord) -> list[Any]:
    paths = [plan.xy_m for plan in record.plans if len(plan.xy_m) >= 2]
    if not paths:
        return []
    # Re-plans every few seconds lie on top of each other: fainter the more there are, so the
    # bundle reads as one band and the track on top stays visible.
    alpha = float(np.clip(2.5 / math.sqrt(len(paths)), 0.2, 0.8))
    ax.add_collection(LineCollection(paths, colors=_PLAN_COLOUR, linewidths=0.8, alpha=alpha, zorder=3))
    return [Line2D([], [], color=_PLAN_COLOUR, lw=1.0, label=f"planned paths ({len(paths)})")]


def _draw_waypoints(ax: Any, waypoints: list[tuple[np.ndarray, float]]) -> list[Any]:
    handles: list[Any] = []
    for index, (xy, radius_m) in enumerate(waypoints):
        ax.add_patch(Circle((xy[0], xy[1]), radius_m, fill=False, ec="tab:red", ls="--", lw=0.9, zorder=5))
        if index == len(waypoints) - 1:
            ax.plot(*xy, "*", ms=13, mfc="tab:red", mec="black", mew=0.6, zorder=7, ls="none")
        else:
            ax.plot(*xy, "D", ms=5, mfc="tab:red", mec="black", mew=0.5, zorder=7, ls="none")
            ax.annotate(
                str(index + 1), xy, xytext=(5, 5), textcoords="offset points", fontsize=8, color="tab:red", zorder=7
            )
    if len(waypoints) > 1:
        handles.append(
            Line2D([], [], marker="D", ms=5, mfc="tab:red", mec="black", mew=0.5, ls="none", label="waypoint")
        )
    if waypoints:
        handles.append(
            Line2D([], [], marker="*", ms=11, mfc="tab:red", mec="black", mew=0.6, ls="none", label="target")
        )
        handles.append(Line2D([], [], color="tab:red", ls="--", lw=0.9, label="acceptance circle"))
    return handles


def _frame(
    ax: Any,
    track_xy_m: np.ndarray,
    start_xy_m: np.ndarray,
    waypoints: list[tuple[np.ndarray, float]],
    zones: list[Zone],
) -> tuple[float, float, float, float]:
    """Set the limits on what the run is about (track, start, waypoints, obstacles) with a margin.
    Inclusion zones are left out: a fence is often far larger than the course, and would shrink it."""
    boxes = [track_xy_m.reshape(-1, 2), start_xy_m.reshape(1, 2)]
    for xy, radius_m in waypoints:
        boxes.append(np.array([xy - radius_m, xy + radius_m]))
    for kind, inclusion, shape in zones:
        if inclusion:
            continue
        boxes.append(np.array([shape[:2] - shape[2], shape[:2] + shape[2]]) if kind == "circle" else shape)
    points = np.concatenate(boxes)
    low, high = points.min(axis=0), points.max(axis=0)
    margin_m = max(_MARGIN_FRACTION * float(np.max(high - low)), _MIN_MARGIN_M)
    x0, x1 = float(low[0]) - margin_m, float(high[0]) + margin_m
    y0, y1 = float(low[1]) - margin_m, float(high[1]) + margin_m
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    return x0, x1, y0, y1


def _title(scenario: Scenario, result: dict[str, Any]) -> str:
    if result.get("error"):
        outcome = f"failed: {result['error']}"
    elif result.get("reached"):
        tacks = int(result.get("tacks") or 0)
        outcome = f"reached in {result['time_to_target_s']:.1f} s, {tacks} tack{'' if tacks == 1 else 's'}"
        gybes = int(result.get("gybes") or 0)
        if gybes:
            outcome += f", {gybes} gybe{'' if gybes == 1 else 's'}"
    elif result.get("final_distance_m") is not None:
        outcome = f"not reached: {result['final_distance_m']:.1f} m to go"
    else:
        outcome = "not reached"
    return f"{scenario.name}\n{result.get('planner', scenario.planner)} planner: {outcome}"


def _wind_text(scenario: Scenario) -> str:
    speed_m_s, toward_rad = parse_wind(scenario.environment.wind)
    speed_text, _, from_text = wind_from_text(speed_m_s, from_compass_deg(math.degrees(toward_rad))).partition(" from ")
    return f"wind {speed_text}\nfrom {from_text}\narrow: where it blows"


def _emptiest_corner(
    limits: tuple[float, float, float, float],
    track_xy_m: np.ndarray,
    record: RunRecord,
    start_xy_m: np.ndarray,
    waypoints: list[tuple[np.ndarray, float]],
    zones: list[Zone],
) -> str:
    """The corner of the axes whose box covers the least of the drawing."""
    x0, x1, y0, y1 = limits
    width_m, height_m = (x1 - x0) * _CORNER_FRACTION, (y1 - y0) * _CORNER_FRACTION
    plan_xy_m = [_densify(plan.xy_m) for plan in record.plans if len(plan.xy_m) >= 2]
    markers = [start_xy_m.reshape(1, 2)] + [xy.reshape(1, 2) for xy, _ in waypoints]
    exclusions = [zone for zone in zones if not zone[1]]
    scores = []
    for corner in _CORNERS:
        left = x0 if "left" in corner else x1 - width_m
        bottom = y1 - height_m if "upper" in corner else y0
        box = (left, left + width_m, bottom, bottom + height_m)
        # Weights: the track is what the figure shows; a marker or an obstacle hidden is worse than
        # a few faint plan lines.
        score = 1.0 * _inside(track_xy_m, box) + sum(0.2 * _inside(xy, box) for xy in plan_xy_m)
        score += sum(50.0 * _inside(xy, box) for xy in markers)
        if exclusions:
            grid = np.stack(
                np.meshgrid(np.linspace(box[0], box[1], 8), np.linspace(box[2], box[3], 8)), axis=-1
            ).reshape(-1, 2)
            score += 5.0 * float(np.sum(signed_clearances(grid, exclusions) < 0))
        scores.append(score)
    return _CORNERS[int(np.argmin(scores))]


def _densify(xy_m: np.ndarray, count: int = 20) -> np.ndarray:
    """Points along a polyline, so a long straight leg through a corner counts, not only its ends."""
    xy = np.asarray(xy_m, dtype=float)
    fractions = np.linspace(0.0, 1.0, count)[:, None]
    return np.concatenate([a + fractions * (b - a) for a, b in itertools.pairwise(xy)])


def _inside(xy_m: np.ndarray, box: tuple[float, float, float, float]) -> int:
    xy = xy_m.reshape(-1, 2)
    return int(np.sum((xy[:, 0] >= box[0]) & (xy[:, 0] <= box[1]) & (xy[:, 1] >= box[2]) & (xy[:, 1] <= box[3])))


def _wind_box(scenario: Scenario, notes: list[str], corner: str) -> AnchoredOffsetbox:
    """The wind arrow (the direction it blows toward, a fixed length) with the notes under it."""
    speed_m_s, toward_rad = parse_wind(scenario.environment.wind)
    area = DrawingArea(_WIND_BOX_PT, _WIND_BOX_PT)
    if speed_m_s > 0:
        # The drawing area is in points and, like the map, square: the arrow's angle is the wind's.
        half_pt = 0.42 * _WIND_BOX_PT
        dx_pt, dy_pt = half_pt * math.cos(toward_rad), half_pt * math.sin(toward_rad)
        centre_pt = _WIND_BOX_PT / 2
        area.add_artist(
            FancyArrow(
                centre_pt - dx_pt,
                centre_pt - dy_pt,
                2 * dx_pt,
                2 * dy_pt,
                width=2.2,
                head_width=9.0,
                head_length=9.0,
                length_includes_head=True,
                color="black",
            )
        )
    texts = [TextArea(note, textprops={"fontsize": 8}) for note in notes]
    packed = VPacker(children=[area, *texts], align="center", pad=0, sep=2)
    box = AnchoredOffsetbox(loc=corner, child=packed, pad=0.3, borderpad=0.4, frameon=True)
    box.patch.set_alpha(0.85)
    box.patch.set_edgecolor("0.7")
    box.set_zorder(10)
    return box


def _legend(ax: Any, handles: list[Any], limits: tuple[float, float, float, float]) -> None:
    """Outside the map, so it never hides the track: below a wide map, to the right of a tall one."""
    x0, x1, y0, y1 = limits
    if (x1 - x0) < 1.2 * (y1 - y0):
        ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
        return
    # Below the tick labels and the axis label, wherever the equal aspect has put them: only a draw knows.
    canvas = ax.figure.canvas
    canvas.draw()
    below_px = ax.get_tightbbox(canvas.get_renderer()).y0 - 4.0
    below = float(ax.transAxes.inverted().transform((0.0, below_px))[1])
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, below),
        ncol=min(len(handles), 4),
        fontsize=8,
        frameon=False,
    )
