"""The time-optimal reference route (runner/optimal_route.py) on cases checkable by hand."""

import itertools
import math
import time
from pathlib import Path

import numpy as np
import pytest

from autopilot.polar import reference_polar
from runner.metrics import signed_clearances
from runner.optimal_route import (
    ManoeuvreLosses,
    Mark,
    best_vmg_angles_rad,
    measure_manoeuvre_losses,
    optimal_route,
    optimal_time_s,
    plan_optimal_route,
    segment_clearances,
)
from runner.scenario import ScenarioError, load_scenario, parse_scenario

SCENARIOS = Path(__file__).parent.parent / "scenarios"
POLAR = reference_polar()
LOSSES = ManoeuvreLosses(tack_s=10.0, gybe_s=4.0)
"""known losses for the oracle tests (the measured ones change with the helm)"""
TOLERANCE = 0.01
"""the search's resolution, relative (it is a few 1e-4 on the paper's courses)"""


def route(*, marks, wind_toward_rad, zones=(), margin_m=1.0, start_heading_rad=0.0, losses=LOSSES, start=(0.0, 0.0)):
    return plan_optimal_route(
        start_xy_m=start,
        start_heading_rad=start_heading_rad,
        marks=marks,
        zones=list(zones),
        margin_m=margin_m,
        wind_toward_rad=wind_toward_rad,
        tws_m_s=5.0,
        polar=POLAR,
        losses=losses,
    )


def sampled(xy_m, step_m=0.05):
    points = [xy_m[:1]]
    for a, b in itertools.pairwise(xy_m):
        n = max(2, int(math.dist(a, b) / step_m) + 1)
        points.append(np.linspace(a, b, n))
    return np.vstack(points)


def test_a_straight_reach_takes_distance_over_polar_speed():
    # Wind toward the north (from the south): a course east is a beam reach, TWA 90 deg.
    result = route(marks=[Mark((100.0, 0.0), 5.0)], wind_toward_rad=math.pi / 2)
    expected_s = 95.0 / POLAR.boat_speed_m_s(twa_rad=math.pi / 2, tws_m_s=5.0)
    assert result is not None
    assert result.time_s == pytest.approx(expected_s, rel=TOLERANCE)
    assert result.time_s <= expected_s * (1 + 1e-6)  # never slower than the straight line
    assert (result.tacks, result.gybes) == (0, 0)
    assert math.dist(result.xy_m[-1], (100.0, 0.0)) == pytest.approx(5.0, abs=1e-3)  # ends on the circle


def test_a_dead_upwind_beat_takes_the_best_vmg_and_one_tack():
    # Wind toward the south (from the north), the mark 100 m upwind, the boat on a beam reach (port side).
    result = route(marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2)
    up_rad, _ = best_vmg_angles_rad(POLAR, 5.0)
    vmg = POLAR.boat_speed_m_s(twa_rad=up_rad, tws_m_s=5.0) * math.cos(up_rad)
    assert result is not None
    assert result.tacks == 1 and result.gybes == 0
    assert result.time_s == pytest.approx(95.0 / vmg + LOSSES.tack_s, rel=TOLERANCE)
    # Both boards at the best VMG angle, one each side of the wind.
    legs = np.diff(result.xy_m, axis=0)
    twa = np.degrees(np.abs(np.arctan2(legs[:, 1], legs[:, 0]) - math.pi / 2))
    assert twa == pytest.approx([math.degrees(up_rad)] * 2, abs=0.5)


def test_a_beat_without_losses_pays_no_tack_and_more_losses_never_go_faster():
    free = route(
        marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2, losses=ManoeuvreLosses(tack_s=0, gybe_s=0)
    )
    costly = route(marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2)
    assert free is not None and costly is not None
    assert costly.time_s == pytest.approx(free.time_s + LOSSES.tack_s, abs=1e-6)


def test_an_obstacle_in_the_way_costs_time_and_the_route_keeps_the_margin():
    marks = [Mark((100.0, 0.0), 5.0)]
    clear = route(marks=marks, wind_toward_rad=math.pi / 2)
    obstacle = ("circle", False, np.array([50.0, 0.0, 10.0]))
    square = ("polygon", False, np.array([[70.0, -12.0], [80.0, -12.0], [80.0, 3.0], [70.0, 3.0]]))
    for zones in ([obstacle], [obstacle, square]):
        result = route(marks=marks, wind_toward_rad=math.pi / 2, zones=zones, margin_m=2.0)
        assert result is not None and clear is not None
        assert result.time_s > clear.time_s * 1.005
        # The detour is about what the tangents round the grown circle make it: well under 10 % here.
        assert result.time_s < clear.time_s * 1.1
        assert np.min(signed_clearances(sampled(result.xy_m), zones)) >= 2.0 - 1e-3
        assert np.min(segment_clearances(result.xy_m[:-1], result.xy_m[1:], zones)) >= 2.0 - 1e-5


def test_a_fence_keeps_the_beat_inside_and_costs_tacks():
    # A 40 m wide corridor up the wind: the boards are shortened, so the route needs more than one tack.
    fence = ("polygon", True, np.array([[-20.0, -10.0], [20.0, -10.0], [20.0, 130.0], [-20.0, 130.0]]))
    open_water = route(marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2)
    fenced = route(marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2, zones=[fence], margin_m=1.0)
    assert open_water is not None and fenced is not None
    assert np.min(signed_clearances(sampled(fenced.xy_m), [fence])) >= 1.0 - 1e-3
    assert fenced.tacks >= 2
    assert fenced.time_s > open_water.time_s


def test_marks_are_rounded_in_order():
    # Wind from the north: up to a windward mark, then back down to one beside the start.
    marks = [Mark((0.0, 60.0), 5.0), Mark((30.0, 0.0), 5.0)]
    result = route(marks=marks, wind_toward_rad=-math.pi / 2)
    assert result is not None
    distances = [np.min(np.hypot(*(result.xy_m - np.array(mark.xy_m)).T)) for mark in marks]
    assert max(distances) <= 5.0 + 1e-6
    first_in = int(np.argmax(np.hypot(*(result.xy_m - np.array(marks[0].xy_m)).T) <= 5.0 + 1e-6))
    second_in = int(np.argmax(np.hypot(*(result.xy_m - np.array(marks[1].xy_m)).T) <= 5.0 + 1e-6))
    assert first_in < second_in
    held = route(marks=[Mark((0.0, 60.0), 5.0, hold_s=7.0), marks[1]], wind_toward_rad=-math.pi / 2)
    assert held is not None and held.time_s == pytest.approx(result.time_s + 7.0, abs=1e-6)


def test_unsteady_wind_gives_none():
    assert optimal_time_s(load_scenario(SCENARIOS / "gusts.toml"), losses=LOSSES) is None
    assert optimal_time_s(load_scenario(SCENARIOS / "wind_shift.toml"), losses=LOSSES) is None
    assert optimal_time_s(load_scenario(SCENARIOS / "gusty_obstacle.toml"), losses=LOSSES) is None


def test_bad_inputs_give_none_or_a_clear_error():
    obstacle = ("circle", False, np.array([50.0, 0.0, 10.0]))
    # The acceptance circle lies wholly within the obstacle's margin: no route reaches it.
    assert route(marks=[Mark((50.0, 11.0), 0.5)], wind_toward_rad=math.pi / 2, zones=[obstacle], margin_m=2.0) is None
    # The start inside an obstacle.
    assert route(marks=[Mark((100.0, 0.0), 5.0)], wind_toward_rad=math.pi / 2, zones=[obstacle], start=(50, 0)) is None
    with pytest.raises(ValueError, match="at least one mark"):
        route(marks=[], wind_toward_rad=math.pi / 2)
    with pytest.raises(ValueError, match="margin_m"):
        route(marks=[Mark((100.0, 0.0), 5.0)], wind_toward_rad=math.pi / 2, margin_m=-1.0)
    # A scenario with its target inside an obstacle never gets this far: the file is refused.
    text = (SCENARIOS / "paper" / "single_obstacle.toml").read_text().replace("radius_m = 5.0", "radius_m = 80.0")
    with pytest.raises(ScenarioError, match="refuse"):
        parse_scenario(text, source="inside.toml")


def test_the_paper_scenarios_are_fast_and_keep_the_scenario_margin():
    for name in ("with_wind", "crosswind", "against_wind", "single_obstacle", "channel"):
        scenario = load_scenario(SCENARIOS / "paper" / f"{name}.toml")
        begin = time.perf_counter()
        result = optimal_route(scenario, losses=LOSSES)
        assert time.perf_counter() - begin < 1.0
        assert result is not None
        assert 50.0 < result.time_s < scenario.max_sim_time_s
        assert result.lower_bound == (scenario.environment.waves is not None)
        assert result.margin_m == 1.0  # SAFE_MARGIN_M's default
    text = (SCENARIOS / "paper" / "single_obstacle.toml").read_text() + "\n[params]\nSAFE_MARGIN_M = 3.0\n"
    wider = optimal_route(parse_scenario(text, source="wide.toml"), losses=LOSSES)
    assert wider is not None and wider.margin_m == 3.0


def test_the_losses_are_measured_on_the_model_and_cached():
    losses = measure_manoeuvre_losses(5.0)
    assert 0.0 < losses.tack_s < 60.0 and math.isfinite(losses.gybe_s) and 0.0 <= losses.gybe_s < 60.0
    assert losses.tack_twa_rad == pytest.approx(best_vmg_angles_rad(POLAR, 5.0)[0])
    assert math.pi / 2 < losses.gybe_twa_rad <= losses.best_downwind_twa_rad
    assert measure_manoeuvre_losses(5.0) is losses
    # With the measured losses, the beat is the best VMG plus one measured tack.
    result = route(marks=[Mark((0.0, 100.0), 5.0)], wind_toward_rad=-math.pi / 2, losses=losses)
    up_rad = losses.tack_twa_rad
    vmg = POLAR.boat_speed_m_s(twa_rad=up_rad, tws_m_s=5.0) * math.cos(up_rad)
    assert result is not None and result.time_s == pytest.approx(95.0 / vmg + losses.tack_s, rel=TOLERANCE)
