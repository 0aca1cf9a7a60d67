"""The runner's pure parts against oracles: geometry by hand, tacks on made-up headings,
statistics of a hand-made record; scenario files, good and bad."""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from runner.metrics import _fallbacks, count_tacks, path_length_m, signed_clearances, summarise
from runner.record import TRUTH_COLUMNS, RunRecord
from runner.scenario import ScenarioError, parse_scenario
from runner.setup import HOLD_S, sitl_arguments, vehicle_parameters
from sailcommon.gcslink import PlanReport
from sitl.environment import WindParams
from sitl.model import BoatModel
from sitl.sensors import NORMALS_PER_FRAME, SensorParams
from sitl.world import advance, initial_world

BASE = """
name = "unit"
[environment]
wind = "5@-90"
[[waypoints]]
x_m = 0.0
y_m = 50.0
"""


def test_circle_and_polygon_clearances_are_the_distances_to_their_edges():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    zones = [("circle", False, np.array([30.0, 0.0, 5.0])), ("polygon", False, square)]
    points = np.array([[5.0, 5.0], [5.0, -3.0], [30.0, 2.0], [20.0, 0.0], [13.0, 14.0]])
    expected = [-5.0, 3.0, -3.0, 5.0, 5.0]  # inside the square by 5; 3 below it; inside the circle by 3; ...
    np.testing.assert_allclose(signed_clearances(points, zones), expected, atol=1e-12)
    # An inclusion zone is the other way round: inside is allowed.
    inclusion = [("polygon", True, square)]
    np.testing.assert_allclose(signed_clearances(points[:2], inclusion), [5.0, -3.0], atol=1e-12)
    assert signed_clearances(points, []).tolist() == [math.inf] * 5


def test_a_concave_polygon_is_inside_where_the_even_odd_rule_says():
    u_shape = np.array([[0, 0], [30, 0], [30, 30], [20, 30], [20, 10], [10, 10], [10, 30], [0, 30]], dtype=float)
    clearance = signed_clearances(np.array([[15.0, 20.0], [15.0, 5.0], [5.0, 25.0]]), [("polygon", False, u_shape)])
    assert clearance[0] == pytest.approx(5.0)  # in the notch: outside the polygon, 5 m from its arms
    assert clearance[1] == pytest.approx(-5.0) and clearance[2] == pytest.approx(-5.0)


def _headings(*degrees: float, per: int = 20) -> np.ndarray:
    """A heading history that moves smoothly through the given headings (degrees, ENU)."""
    knots = np.radians(np.array(degrees, dtype=float))
    return np.concatenate([np.linspace(a, b, per, endpoint=False) for a, b in itertools.pairwise(knots)])


def test_tacks_and_gybes_are_counted_by_where_the_bow_crosses_the_wind():
    def count(yaw):
        wind = np.tile([0.0, -5.0], (len(yaw), 1))  # toward the south: from the north (yaw 90 deg)
        return count_tacks(yaw, wind)

    assert count(_headings(45, 135, 45)) == (2, 0)  # close-hauled on one side, then the other: two tacks
    assert count(_headings(-45, -135, -45)) == (0, 2)  # broad reaches through dead downwind: two gybes
    assert count(_headings(80, 100, 80, 100, 80)) == (0, 0)  # a wobble about head to wind is no tack
    assert count(_headings(-80, -100, -80)) == (0, 0)  # nor about dead downwind
    assert count(_headings(0, 180)) == (1, 0)  # from a reach on one side to the other, through the wind
    assert count(np.radians([60.0, 60.0, 120.0, 120.0])) == (1, 0)  # straight across in one frame: the near way


def test_path_length_and_fallback_episodes():
    assert path_length_m(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0]])) == pytest.approx(9.0)
    assert path_length_m(np.zeros((1, 2))) == 0.0
    assert _fallbacks([True, False, False, True, False, True]) == 2
    assert _fallbacks([False, True]) == 1 and _fallbacks([]) == 0


def _record(*, reached_at: float | None) -> RunRecord:
    times = np.arange(0.0, 60.0, 0.1)
    truth = np.zeros((len(times), len(TRUTH_COLUMNS)))
    truth[:, 0] = times
    truth[:, 2] = np.clip(times - HOLD_S, 0.0, None)  # 1 m/s north after the release
    truth[:, 6] = math.pi / 2
    truth[:, TRUTH_COLUMNS.index("wind_y")] = -5.0
    reports = [
        PlanReport(t_s=2.1 + 5 * k, solve_ms=float(k + 1), first_of_leg=k == 0, success=k != 3) for k in range(10)
    ]
    end = reached_at if reached_at is not None else float(times[-1])
    return RunRecord(
        backend="test",
        truth=truth,
        release_s=HOLD_S,
        end_s=end,
        reached=[(reached_at, 1)] if reached_at is not None else [],
        plan_reports=reports,
    )


def test_the_result_of_a_hand_made_run():
    scenario = parse_scenario(BASE + "[[obstacles]]\nx_m = 4.0\ny_m = 20.0\nradius_m = 1.0\n", source="unit.toml")
    result = summarise(scenario, _record(reached_at=47.0))
    assert result["reached"] and result["time_to_target_s"] == pytest.approx(45.0)
    assert result["sim_time_s"] == pytest.approx(45.0) and result["path_length_m"] == pytest.approx(45.0)
    assert result["final_distance_m"] == pytest.approx(5.0, abs=0.01)  # items carry 1e-7 deg: ~1 cm
    assert result["min_clearance_m"] == pytest.approx(3.0, abs=0.01)
    # Re-plans up to the end (t = 2.1 ... 42.1: 9 of them); solve times 1..9 ms, the fourth failed.
    assert result["replans"] == 9 and result["planner_solve_ms"]["median"] == 5.0
    assert result["planner_solve_ms"]["max"] == 9.0 and result["first_plan_ms"] == 1.0
    assert result["planner_failures"] == 1 and result["planner_fallbacks"] == 1
    assert result["passed"] and result["failures"] == []
    missed = summarise(scenario, _record(reached_at=None))
    assert not missed["reached"] and missed["time_to_target_s"] is None and not missed["passed"]
    assert "not reached" in missed["failures"][0]


def test_a_scenario_file_with_defaults_and_overrides():
    scenario = parse_scenario(BASE, source="unit.toml")
    assert scenario.planner == "polar" and scenario.environment.seed == 1 and scenario.max_sim_time_s == 600
    assert scenario.waypoints_xy_m[0] == pytest.approx((0.0, 50.0), abs=0.01) and scenario.target_seq == 1
    paper = scenario.with_changes(planner="paper", seed=9)
    assert paper.environment.seed == 9 and dict(vehicle_parameters(paper)) == {"NAV_PLANNER": 1.0, "NAV_REPLAN_S": 50.0}
    arguments = sitl_arguments(paper)
    assert arguments[arguments.index("--seed") + 1] == "9" and "--lockstep" in arguments
    assert arguments[arguments.index("--heading") + 1] == "90.0"  # yaw 0 (East, CCW) is compass 90
    with pytest.raises(ScenarioError, match="planner"):
        scenario.with_changes(planner="fast")
    own = parse_scenario(BASE + "[params]\nNAV_REPLAN_S = 10\n", source="unit.toml").with_changes(planner="paper")
    assert dict(vehicle_parameters(own))["NAV_REPLAN_S"] == 10.0  # the file's own parameters win


@pytest.mark.parametrize(
    ("change", "named"),
    [
        (('wind = "5@-90"', "wind = 5"), "environment.wind"),
        (('wind = "5@-90"', 'wind = "-5@0"'), "environment.wind"),
        (("[environment]", "[environment]\nseed = -1"), "environment.seed"),
        (("[environment]", '[environment]\ngusts = "lots"'), "environment.gusts"),
        (("[environment]", '[environment]\nshifts = ["60@5"]'), "environment.shifts[0]"),
        (("[environment]", '[environment]\nwaves = "0.5"'), "environment.waves"),
        (('name = "unit"', 'name = ""'), "name"),
        (('name = "unit"', 'name = "unit"\n[run]\nmax_sim_time_s = 0'), "run.max_sim_time_s"),
        (('name = "unit"', 'name = "unit"\n[run]\nplanner = "fast"'), "run.planner"),
        (('name = "unit"', 'name = "unit"\n[params]\nNOPE = 1'), "params.NOPE"),
        (('name = "unit"', 'name = "unit"\n[pass]\nreached = 1'), "pass.reached"),
        (('name = "unit"', 'name = "unit"\n[pass]\nmax_tacks = -2'), "pass.max_tacks"),
        (('name = "unit"', 'name = "unit"\n[enviroment]\nwind = "1@0"'), "enviroment"),
        (("[[waypoints]]\nx_m = 0.0\ny_m = 50.0", ""), "waypoints"),
        (("y_m = 50.0", "y_m = nan"), "waypoints[0].y_m"),
        (('name = "unit"', 'name = "unit"\n[params]\nNAV_ACCEPT_M = 1e39'), "params.NAV_ACCEPT_M"),
        (('name = "unit"', 'name = "unit"\n[params]\nFS_GCS_ACTION = 2'), "params.FS_GCS_ACTION"),
        (('wind = "5@-90"', 'wind = "1e6@0"'), "environment.wind"),
        (("[environment]", '[environment]\nwaves = "1@0:10"'), "environment.waves"),
        (("[environment]", '[environment]\nshifts = ["10@1e9@0:0"]'), "environment.shifts[0]"),
        (('name = "unit"', 'name = "unit"\n[run]\nmax_sim_time_s = 1e-9'), "run.max_sim_time_s"),
        (("y_m = 50.0", "y_m = 50.0\n[[obstacles]]\nx_m = 0.0\ny_m = 50.0\nradius_m = 3.0"), "would refuse"),
        (("y_m = 50.0", "y_m = 50.0\n[[rally]]\nx_m = 0.0\ny_m = 5.0"), "rally"),
        (("x_m = 0.0\ny_m = 50.0", 'kind = "rtl"'), "waypoints"),
    ],
)
def test_a_bad_scenario_names_the_key(change, named):
    with pytest.raises(ScenarioError) as error:
        parse_scenario(BASE.replace(*change), source="bad.toml")
    assert str(error.value).startswith("bad.toml: ") and named in str(error.value)


def test_a_moored_boat_stays_put_while_the_world_goes_on():
    model = BoatModel()
    state = np.zeros(14)
    state[6] = 1.0  # even moving: held as it is
    world = initial_world(boat_state=state)
    wind = WindParams(speed_m_s=5.0, toward_rad=0.3, gust_sigma_m_s=1.0)
    normals = np.ones(NORMALS_PER_FRAME)
    common = dict(model=model, wind=wind, sensors=SensorParams(), rudder_rad=0.2, sail_rad=0.5, normals=normals)
    held = advance(world, moored=True, **common)
    assert np.array_equal(held.boat, world.boat) and held.time_us > world.time_us
    assert held.gusts != world.gusts  # the wind goes on
    free = advance(world, **common)
    assert free.boat[0] > 0.05


_KEYS = ("name", "environment", "wind", "waves", "gusts", "seed", "shifts", "start", "x_m", "y_m", "yaw_deg", "run")
_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.sampled_from(["5@45", "0.5@45:20", "1e308@0", "nan@1", "5@", "@", "60@5@0:20", "polar"]),
)


@settings(max_examples=300, deadline=None)
@given(
    st.recursive(
        _VALUES,
        lambda children: st.one_of(
            st.lists(children, max_size=4), st.dictionaries(st.sampled_from(_KEYS), children, max_size=5)
        ),
        max_leaves=12,
    ).filter(lambda value: isinstance(value, dict))
)
def test_any_scenario_table_is_run_or_refused_with_a_scenario_error(data):
    document = {"name": "fuzz", "environment": {"wind": "5@0"}, "waypoints": [{"x_m": 1.0, "y_m": 2.0}], **data}
    text = "".join(f"{key} = {_toml(value)}\n" for key, value in document.items() if value is not None)
    try:
        parse_scenario(text, source="fuzz.toml")
    except ScenarioError as err:
        assert str(err).startswith("fuzz.toml: ")


def _toml(value) -> str:
    """A value as TOML (inline tables and arrays): good enough to hand the reader anything."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, list):
        return "[" + ", ".join(_toml(v) for v in value if v is not None) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml(v)}" for k, v in value.items() if v is not None) + "}"
    return '""'


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=300))
def test_garbage_bytes_are_refused_with_a_scenario_error(data):
    with contextlib.suppress(ScenarioError):
        parse_scenario(data.decode("utf-8", errors="replace"), source="garbage.toml")


def test_the_run_ends_at_the_last_waypoint_whatever_follows_it():
    scenario = parse_scenario(BASE + '[[waypoints]]\nkind = "rtl"\n', source="unit.toml")
    assert scenario.target_seq == 1 and len(scenario.plan.mission) == 3
    result = summarise(scenario, _record(reached_at=47.0))
    assert result["reached"] and result["waypoints_total"] == 1


def test_the_true_distance_at_a_reached_report_is_the_same_for_both_backends_time_stamps():
    """The processes backend stamps a report with whole milliseconds (152.8), the in-process one with the
    frame's sum of steps (152.79999999999998): both name the same frame of the truth log."""
    scenario = parse_scenario(BASE, source="unit.toml")
    record = _record(reached_at=None)
    frame = 470
    accumulated = float(np.nextafter(47.0, 0.0) - 1e-14)  # the clock a sum of steps, a hair below 47.0
    record.truth[frame, 0] = accumulated
    distances = []
    for stamp in (accumulated, round(accumulated, 3)):
        record.reached = [(stamp, 1)]
        record.end_s = stamp
        distances.append(summarise(scenario, record)["reached_true_distance_m"])
    assert distances[0] == distances[1]
    expected = abs(50.0 - float(record.truth[frame, 2]))
    assert distances[0] == [pytest.approx(expected, abs=0.02)]


def test_the_in_process_world_is_the_one_sitl_reads_from_its_arguments():
    """runner.setup.world_config builds the world directly (issue 23: no argument strings parsed back in
    process); sitl builds it from sitl_arguments. Equal field for field, floats to the bit, for every
    scenario shipped and for the variations a sweep makes."""
    from pathlib import Path

    from runner.results import scenario_files
    from runner.scenario import load_scenario
    from runner.setup import sitl_arguments, world_config
    from sitl.run_cli import build_parser, config_from_args

    root = Path(__file__).resolve().parents[1] / "scenarios"
    scenarios = [load_scenario(path) for path in scenario_files(root)]
    base = scenarios[0]
    environment = base.environment
    scenarios += [
        dataclasses.replace(
            base,
            start_yaw_rad=yaw,
            environment=dataclasses.replace(
                environment, seed=seed, gusts_m_s=gusts, waves=waves, shifts=shifts, wind="3.7@-171.3"
            ),
        )
        for yaw, seed, gusts, waves, shifts in [
            (0.123456789, 7, 1.3, "0.4@12.5:33.3", ("60@6.5@-100:20", "10@4@33.3")),
            (-3.0, 2**31, 0.0, None, ()),
            (2.9, 0, 2.0, "0.5@0:100", ("1e-3@2@179:0.5",)),
        ]
    ]
    for scenario in scenarios:
        assert world_config(scenario) == config_from_args(build_parser().parse_args(sitl_arguments(scenario))), (
            scenario.source
        )


def test_a_long_run_keeps_its_newest_plans_and_counts_the_rest():
    """Issue 25: a day-long run's record stays bounded; a run under about 3 h keeps every plan."""
    import numpy as np

    from runner.record import MAX_KEPT_PLANS, PlannedPath, RunRecord

    record = RunRecord(backend="test")
    for index in range(MAX_KEPT_PLANS):
        record.add_plan(PlannedPath(t_s=float(index), xy_m=np.zeros((2, 2))))
    assert len(record.plans) == MAX_KEPT_PLANS and record.plans_dropped == 0
    for index in range(MAX_KEPT_PLANS, 5 * MAX_KEPT_PLANS):
        record.add_plan(PlannedPath(t_s=float(index), xy_m=np.zeros((2, 2))))
    assert MAX_KEPT_PLANS <= len(record.plans) <= 2 * MAX_KEPT_PLANS
    assert record.plans_dropped + len(record.plans) == 5 * MAX_KEPT_PLANS
    assert record.plans[-1].t_s == 5 * MAX_KEPT_PLANS - 1  # the newest kept, in order
    assert [p.t_s for p in record.plans] == sorted(p.t_s for p in record.plans)
