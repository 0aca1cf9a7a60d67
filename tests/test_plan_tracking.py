"""Does the boat sail its plans? plan_tracking_m and course_error_deg (runner.metrics) against oracles:
hand-made records whose true tracks lie on, beside or across hand-made plans; and the result tables'
columns (runner.results, the sweeps' tables)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from autopilot.telemetry import PLAN_POINTS
from runner.metrics import (
    course_over_ground_rad,
    course_window_s,
    plan_course_rad,
    plan_cross_track_m,
    plans_in_force,
    summarise,
)
from runner.record import TRUTH_COLUMNS, PlannedPath, RunRecord
from runner.scenario import parse_scenario
from runner.setup import HOLD_S

BASE = """
name = "unit"
[environment]
wind = "5@90"
[[waypoints]]
x_m = 200.0
y_m = 0.0
"""
FRAME_S = 0.1
END_S = 60.0


def _truth(xy_of_t) -> np.ndarray:
    """Frames every 0.1 s from 0 to END_S; the boat at xy_of_t(seconds since the release), held before."""
    times = np.round(np.arange(0.0, END_S + FRAME_S / 2, FRAME_S), 10)
    xy = np.array([xy_of_t(max(0.0, t - HOLD_S)) for t in times], dtype=float)
    truth = np.zeros((len(times), len(TRUTH_COLUMNS)))
    truth[:, TRUTH_COLUMNS.index("t_s")] = times
    truth[:, TRUTH_COLUMNS.index("pos_x")] = xy[:, 0]
    truth[:, TRUTH_COLUMNS.index("pos_y")] = xy[:, 1]
    truth[:, TRUTH_COLUMNS.index("wind_y")] = 5.0
    return truth


def _plan(t_s: float, *points: tuple[float, float], speed_m_s: float = 1.0) -> PlannedPath:
    """A plan as planned_path gives it: its points, the course leaving each (the last: the last leg's)
    and its speed on each leg."""
    xy = np.array(points, dtype=float)
    legs = np.arctan2(*np.diff(xy, axis=0).T[::-1])
    return PlannedPath(t_s=t_s, xy_m=xy, course_rad=np.append(legs, legs[-1]), speed_m_s=np.full(len(xy), speed_m_s))


def _record(truth: np.ndarray, plans: list[PlannedPath], reached: list[tuple[float, int]] | None = None):
    return RunRecord(backend="test", truth=truth, release_s=HOLD_S, end_s=END_S, plans=plans, reached=reached or [])


def _result(record: RunRecord, scenario_text: str = BASE) -> dict:
    return summarise(parse_scenario(scenario_text, source="unit.toml"), record)


EAST = (lambda t: (t, 0.0), [(0.0, 0.0), (300.0, 0.0)])  # 1 m/s East, on a plan due East


def test_a_track_on_the_plan_is_zero_and_sails_the_plans_course():
    track, points = EAST
    result = _result(_record(_truth(track), [_plan(HOLD_S, *points)]))
    assert result["plan_tracking_m"] == {"median": 0.0, "p95": 0.0, "max": 0.0}
    assert result["course_error_deg"] == {"median": 0.0, "p95": 0.0}


def test_a_track_2_m_beside_a_straight_plan_is_2_m_off_everywhere():
    result = _result(_record(_truth(lambda t: (t, 2.0)), [_plan(HOLD_S, (0.0, 0.0), (300.0, 0.0))]))
    assert result["plan_tracking_m"] == {"median": 2.0, "p95": 2.0, "max": 2.0}
    assert result["course_error_deg"] == {"median": 0.0, "p95": 0.0}  # parallel: the right course


def test_a_new_plan_is_judged_from_the_frame_after_it_was_made():
    # The boat on y = 0 throughout; the first plan on y = 0, the second (made at 20 s) on y = 3.
    record = _record(_truth(lambda t: (t, 0.0)), [_plan(HOLD_S, (0, 0), (300, 0)), _plan(20.0, (18, 3), (300, 3))])
    times = record.truth[:, 0]
    in_force = plans_in_force(record, times)
    # Neither before the first plan's frame nor in it (its course was commanded before the planner answered).
    assert set(in_force[times <= HOLD_S + 1e-9]) == {-1}
    assert set(in_force[(times > HOLD_S + 1e-9) & (times <= 20.0 + 1e-9)]) == {0}  # the frame of 20 s: still the first
    assert set(in_force[times > 20.0 + 1e-9]) == {1}
    result = _result(record)
    assert result["plan_tracking_m"]["max"] == 3.0 and result["plan_tracking_m"]["median"] == 3.0
    # The first plan judged (2.1 ... 20 s: 180 frames at 0) and the second (20.1 ... 60 s: 400 frames at 3).
    distances = np.concatenate(
        [
            plan_cross_track_m(record.plans[k], record.truth[in_force == k][:, 1:3])
            for k in (0, 1)  # pos_x, pos_y are the columns after t_s
        ]
    )
    assert np.count_nonzero(np.abs(distances) < 1e-9) == 180 and np.count_nonzero(np.abs(distances - 3.0) < 1e-9) == 400


def test_a_track_10_deg_off_the_commanded_course_has_a_10_deg_course_error():
    off = math.radians(10.0)
    record = _record(_truth(lambda t: (t * math.cos(off), t * math.sin(off))), [_plan(HOLD_S, (0, 0), (300, 0))])
    result = _result(record)
    assert result["course_error_deg"]["median"] == pytest.approx(10.0, abs=1e-6)
    assert result["course_error_deg"]["p95"] == pytest.approx(10.0, abs=1e-6)
    # And the boat drifts off the plan by sin(10 deg) a metre: 58 s after the release, 10 m.
    assert result["plan_tracking_m"]["max"] == pytest.approx(58.0 * math.sin(off), abs=1e-3)


def test_a_run_without_plans_has_neither_the_baseline():
    track, _ = EAST
    result = _result(_record(_truth(track), []))
    assert result["plan_tracking_m"] is None and result["course_error_deg"] is None


def test_the_commanded_course_follows_the_plans_clock_not_the_boats_place():
    # A plan East for 10 m then North, at 1 m/s: its clock turns North 10 s after its start.
    plan = _plan(HOLD_S, (0, 0), (10, 0), (10, 50))
    course = plan_course_rad(plan, np.array([0.0, 9.9, 10.0, 30.0, 100.0]))
    assert course is not None
    np.testing.assert_allclose(course, [0.0, 0.0, math.pi / 2, math.pi / 2, math.pi / 2])
    assert plan_course_rad(PlannedPath(t_s=0.0, xy_m=plan.xy_m), np.array([1.0])) is None  # untimed
    # A boat that lags (0.5 m/s) is told North at 10 s while it is 5 m short of the corner: 90 deg off then.
    record = _record(_truth(lambda t: (0.5 * t, 0.0)), [plan])
    result = _result(record)
    assert result["course_error_deg"]["median"] == pytest.approx(90.0, abs=1e-6)


def test_the_path_goes_round_its_corners_and_on_past_its_last_point():
    plan = _plan(0.0, (0, 0), (10, 0), (10, 10))
    points = np.array([[5.0, 1.0], [11.0, 5.0], [12.0, 12.0], [10.5, 30.0], [-3.0, 4.0]])
    # Beside the first leg, beside the second, by the last point, on along its course (North), behind the start.
    np.testing.assert_allclose(plan_cross_track_m(plan, points), [1.0, 1.0, 2.0, 0.5, 5.0], atol=1e-12)


def test_a_plan_ends_at_its_leg_its_own_end_or_the_next_plan():
    record = _record(_truth(lambda t: (t, 0.0)), [_plan(HOLD_S, (0, 0), (300, 0))], reached=[(30.0, 1)])
    times = record.truth[:, 0]
    in_force = plans_in_force(record, times)
    # The waypoint reached at 30 s: its frame is the next leg's (no plan yet), so is every later one.
    assert set(in_force[(times > HOLD_S + 1e-9) & (times < 30.0 - 1e-9)]) == {0}
    assert set(in_force[times >= 30.0 - 1e-9]) == {-1}
    # A plan is known until its clock reaches the last point its message carried: 10 m at 1 m/s. That is
    # its end (the vehicle drops it then) or, with PLAN_POINTS points, maybe a corner beyond which the
    # record does not know it: not judged either way.
    short = _record(_truth(lambda t: (t, 0.0)), [_plan(HOLD_S, (0, 0), (10, 0))])
    in_force = plans_in_force(short, times)
    assert set(in_force[(times > HOLD_S + 1e-9) & (times <= 12.0 + 1e-9)]) == {0}
    assert set(in_force[times > 12.0 + 1e-6]) == {-1}
    long = _record(_truth(lambda t: (t, 0.0)), [_plan(HOLD_S, *[(2.0 * k, 0.0) for k in range(PLAN_POINTS)])])
    in_force = plans_in_force(long, times)
    assert set(in_force[times > HOLD_S + 1e-9]) == {0, -1}
    assert times[in_force == 0].max() == pytest.approx(HOLD_S + 2.0 * (PLAN_POINTS - 1))
    # A plan without its speeds (untimed) is flown until the next plan or the run's end.
    untimed = _record(_truth(lambda t: (t, 0.0)), [PlannedPath(t_s=HOLD_S, xy_m=np.array([(0.0, 0.0), (10, 0)]))])
    assert set(plans_in_force(untimed, times)[times > HOLD_S + 1e-9]) == {0}


def test_the_course_over_ground_is_measured_over_a_wave_period():
    assert course_window_s(parse_scenario(BASE, source="u.toml")) == 1.0  # flat water
    waves = BASE.replace('wind = "5@90"', 'wind = "5@90"\nwaves = "0.5@0:20"')
    period = math.sqrt(2 * math.pi * 20.0 / 9.81)
    assert course_window_s(parse_scenario(waves, source="u.toml")) == pytest.approx(period, rel=1e-3)
    # A boat going East at 1 m/s, swung North and South by a 0.5 m/s orbital motion of that period: over the
    # period the swing drops out, so the course is East however big the swing.
    times = np.arange(0.0, 60.0, FRAME_S)
    xy = np.stack([times, 0.5 * period / (2 * math.pi) * np.sin(2 * math.pi * times / period)], axis=1)
    instantaneous = course_over_ground_rad(times, xy, FRAME_S * 2)
    measured = course_over_ground_rad(times, xy, course_window_s(parse_scenario(waves, source="u.toml")))
    middle = (times > period) & (times < 60.0 - period)
    assert np.max(np.abs(instantaneous[middle])) > math.radians(20.0)
    assert np.max(np.abs(measured[middle])) < math.radians(2.0)


def _result_row(planner: str, time_s: float | None, tracking_p95: float | None, course_p95: float | None) -> dict:
    return {
        "file": "unit.toml",
        "planner": planner,
        "reached": time_s is not None,
        "time_to_target_s": time_s,
        "waypoints_reached": int(time_s is not None),
        "waypoints_total": 1,
        "final_distance_m": None if time_s is not None else 12.0,
        "min_clearance_m": None,
        "tacks": 0,
        "path_length_m": 100.0,
        "planner_solve_ms": None,
        "first_plan_ms": None,
        "planner_fallbacks": 0,
        "plan_tracking_m": None if tracking_p95 is None else {"median": 1.0, "p95": tracking_p95, "max": 5.0},
        "course_error_deg": None if course_p95 is None else {"median": 2.0, "p95": course_p95},
    }


def test_the_results_tables_have_plan_tracking_course_error_and_times_optimal(monkeypatch):
    import sys
    import types

    from runner import results

    scenario = parse_scenario(BASE, source="unit.toml")
    asked: list[str] = []
    fake = types.ModuleType("runner.optimal_route")
    fake.optimal_time_s = lambda s: asked.append(s.source) or 80.0
    monkeypatch.setitem(sys.modules, "runner.optimal_route", fake)
    optimal = results.optimal_times([scenario])
    assert optimal == {"unit.toml": 80.0} and asked == ["unit.toml"]  # once a scenario, not once a run
    runs = [_result_row("polar", t, p, c) for t, p, c in ((100.0, 2.0, 10.0), (120.0, 3.0, 20.0), (110.0, 2.5, 15.0))]
    runs += [_result_row("baseline", 90.0, None, None)]
    text = results.render([scenario], runs, seeds=3, wall_s=math.nan, optimal=optimal)
    header = next(line for line in text.splitlines() if line.startswith("| planner |"))
    names = [cell.strip() for cell in header.strip("|").split("|")]
    rows = {
        line.split("|")[1].strip(): line for line in text.splitlines() if line.startswith(("| polar", "| baseline"))
    }
    cells = {
        planner: dict(zip(names, (c.strip() for c in line.strip("|").split("|")), strict=True))
        for planner, line in rows.items()
    }
    assert cells["polar"]["x optimal"] == "1.38"  # the median time, 110 s, over 80 s
    assert cells["polar"]["plan tracking p95, m"] == "2.50 (2.00–3.00)"
    assert cells["polar"]["course error p95, deg"] == "15.0 (10.0–20.0)"
    assert cells["baseline"]["plan tracking p95, m"] == "–" and cells["baseline"]["course error p95, deg"] == "–"
    assert cells["baseline"]["x optimal"] == "1.12"
    # No optimum (a gusty wind), or none reached: "–".
    unsteady = results.render([scenario], runs, seeds=3, wall_s=math.nan, optimal={"unit.toml": None})
    assert "| polar | 3/3 | 1 of 1 | 110.0 (100.0–120.0) | – |" in unsteady
    missed = results.render(
        [scenario], [_result_row("polar", None, 4.0, 9.0)], seeds=1, wall_s=math.nan, optimal=optimal
    )
    assert "| polar | 0/1 | 0 of 1 | – | – | 12.0 |" in missed


def test_a_sweep_row_has_the_plan_following_figures_as_columns_and_the_report_shows_them(tmp_path):
    from runner.sweep_report import write_report
    from runner.sweep_table import flat_statistics

    polar = _result_row("polar", 100.0, 2.0, 10.0)
    assert flat_statistics(polar) == {
        "plan_tracking_median_m": 1.0,
        "plan_tracking_p95_m": 2.0,
        "plan_tracking_max_m": 5.0,
        "course_error_median_deg": 2.0,
        "course_error_p95_deg": 10.0,
    }
    baseline = flat_statistics(_result_row("baseline", 90.0, None, None))
    assert set(baseline.values()) == {None} and len(baseline) == 5
    assert flat_statistics({"reached": True}) == {}  # a result without them (a crashed run has no result)
    rows = [
        {"run_id": f"seed={k}", "status": "ok", "seed": k} | _result_row("polar", 100.0 + k, 2.0 + k, 10.0 + k)
        for k in range(4)
    ]
    report = write_report(rows, tmp_path, spec="sweep.toml").read_text()
    assert (
        "| plan tracking median, m | plan tracking p95, m | course error median, deg | course error p95, deg |"
        in report
    )
    # Each run's p95 over the runs: the median and the interquartile range.
    assert "| 1.0 (1.0–1.0) | 3.5 (2.2–4.8) | 2.0 (2.0–2.0) | 11.5 (10.2–12.8) |" in report
