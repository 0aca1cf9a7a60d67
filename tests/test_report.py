"""runner.report: the per-run figure, from a real short run and from a hand-made record."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import matplotlib.image
import numpy as np
from matplotlib.patches import Circle

from runner.in_process import run_in_process
from runner.metrics import summarise
from runner.record import TRUTH_COLUMNS, PlannedPath, RunRecord
from runner.report import figure, write_figure
from runner.scenario import load_scenario, parse_scenario

ROOT = Path(__file__).resolve().parent.parent

OBSTACLE_SCENARIO = """
name = "report check"
[environment]
wind = "4@90"
[start]
x_m = -10.0
y_m = 5.0
[[waypoints]]
x_m = 40.0
y_m = 0.0
[[waypoints]]
x_m = 120.0
y_m = 10.0
acceptance_radius_m = 6.0
[[obstacles]]
x_m = 70.0
y_m = -30.0
radius_m = 7.0
[[fence.polygons]]
inclusion = true
vertices_m = [[-500.0, -500.0], [500.0, -500.0], [500.0, 500.0], [-500.0, 500.0]]
"""


def _straight_record(start_xy_m: tuple[float, float], end_xy_m: tuple[float, float]) -> RunRecord:
    """A track straight from start to end over 50 s, plus frames before the release and after the end
    far off course, which the figure must leave out."""
    t_s = np.arange(0.0, 60.0, 0.1)
    fraction = np.clip((t_s - 2.0) / 50.0, 0.0, 1.0)[:, None]
    xy = np.asarray(start_xy_m) + fraction * (np.asarray(end_xy_m) - np.asarray(start_xy_m))
    outside = (t_s < 2.0) | (t_s > 52.0)
    xy[outside] = (1000.0, 1000.0)
    truth = np.zeros((len(t_s), len(TRUTH_COLUMNS)))
    truth[:, TRUTH_COLUMNS.index("t_s")] = t_s
    truth[:, TRUTH_COLUMNS.index("pos_x")] = xy[:, 0]
    truth[:, TRUTH_COLUMNS.index("pos_y")] = xy[:, 1]
    plans = [PlannedPath(t_s=2.0, xy_m=np.array([start_xy_m, (40.0, 0.0), (120.0, 10.0)]))]
    return RunRecord(backend="test", truth=truth, release_s=2.0, end_s=52.0, plans=plans)


def test_a_real_run_is_drawn_as_a_readable_png(tmp_path: Path) -> None:
    scenario = load_scenario(ROOT / "scenarios" / "paper" / "against_wind.toml")
    record = run_in_process(scenario)
    result = summarise(scenario, record)

    path = write_figure(tmp_path / "figures" / "against_wind.png", scenario=scenario, record=record, result=result)

    assert path == tmp_path / "figures" / "against_wind.png"
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = matplotlib.image.imread(path)[..., :3]
    height, width = pixels.shape[:2]
    assert 300 < width < 1200 and 300 < height < 1000, pixels.shape
    assert float(np.std(pixels)) > 0.05  # a blank (or one-colour) image has none
    # The track's blue is there: pixels far bluer than red.
    assert np.sum((pixels[..., 2] - pixels[..., 0]) > 0.4) > 200


def test_the_map_shows_the_obstacle_and_is_framed_on_start_target_and_obstacle() -> None:
    scenario = parse_scenario(OBSTACLE_SCENARIO, source="x.toml")
    target_xy_m = scenario.waypoints_xy_m[-1]
    record = _straight_record(scenario.start_xy_m, (100.0, 8.0))
    result = summarise(scenario, record)
    assert not result["reached"] and result["min_clearance_m"] is not None

    fig = figure(scenario=scenario, record=record, result=result)

    (ax,) = fig.axes
    obstacles = [
        patch
        for patch in ax.patches
        if isinstance(patch, Circle) and math.isclose(patch.get_radius(), 7.0, abs_tol=0.05) and patch.get_fill()
    ]
    assert len(obstacles) == 1
    centre_x_m, centre_y_m = obstacles[0].center
    assert math.isclose(centre_x_m, 70.0, abs_tol=0.05) and math.isclose(centre_y_m, -30.0, abs_tol=0.05)

    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()

    def shown(x_m: float, y_m: float) -> bool:
        return x0 < x_m < x1 and y0 < y_m < y1

    assert shown(*scenario.start_xy_m)
    assert shown(*target_xy_m)
    assert shown(70.0 - 7.0, -30.0 - 7.0) and shown(70.0 + 7.0, -30.0 + 7.0)
    # Framed on the course, not on the 1 km inclusion fence or the frames outside the run.
    assert x1 - x0 < 250.0 and y1 - y0 < 150.0

    assert "report check" in ax.get_title()
    assert "not reached" in ax.get_title()
    texts = " ".join(text.get_text() for text in fig.findobj(lambda artist: hasattr(artist, "get_text")))
    assert "wind 4.0 m/s" in texts and "from 180 (compass)" in texts and "min clearance" in texts


def _loop_record(points_m: list[tuple[float, float]]) -> RunRecord:
    """A track through the given corners in turn, 0.5 m apart."""
    xy = np.concatenate(
        [np.linspace(a, b, max(2, int(math.dist(a, b) / 0.5))) for a, b in itertools.pairwise(points_m)]
    )
    t_s = 2.0 + 0.1 * np.arange(len(xy))
    truth = np.zeros((len(t_s), len(TRUTH_COLUMNS)))
    truth[:, TRUTH_COLUMNS.index("t_s")] = t_s
    truth[:, TRUTH_COLUMNS.index("pos_x")] = xy[:, 0]
    truth[:, TRUTH_COLUMNS.index("pos_y")] = xy[:, 1]
    return RunRecord(backend="test", truth=truth, release_s=2.0, end_s=float(t_s[-1]), plans=[])


def test_the_wind_box_never_covers_the_track_even_when_it_fills_every_corner() -> None:
    """A course that starts by going west and comes back east round all four corners of the map: the box the
    corner estimate picks would cover some of it; the map grows until the box, as drawn, covers none."""
    from runner.report import wind_box_extent

    scenario = parse_scenario(OBSTACLE_SCENARIO.replace("[[obstacles]]", "[[nothing]]", 0), source="x.toml")
    corners = [(-10.0, 5.0), (-60.0, 5.0), (-60.0, 60.0), (130.0, 60.0), (130.0, -50.0), (-60.0, -50.0), (-60.0, 0.0)]
    record = _loop_record(corners)
    result = summarise(scenario, record)
    fig = figure(scenario=scenario, record=record, result=result)
    x0, x1, y0, y1 = wind_box_extent(fig)
    track = record.truth[:, [TRUTH_COLUMNS.index("pos_x"), TRUTH_COLUMNS.index("pos_y")]]
    inside = (track[:, 0] >= x0) & (track[:, 0] <= x1) & (track[:, 1] >= y0) & (track[:, 1] <= y1)
    assert not inside.any(), f"the box {x0:.0f}..{x1:.0f} x {y0:.0f}..{y1:.0f} m covers the track"
