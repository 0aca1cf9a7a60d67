"""Vessels in scenario and sweep files (runner.scenario, runner.traffic_setup, runner.sweep_spec): an approach
worked out to meet the vehicle, every bad key named, the sweep axes."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from runner.scenario import HOLD_S, ScenarioError, parse_scenario
from runner.sweep_spec import SweepError, load_sweep, parse_sweep
from runner.traffic_setup import expected_track

ROOT = Path(__file__).resolve().parents[1]
BASE = """
name = "t"
[environment]
wind_from = "5@270"
[start]
yaw_deg = 90.0
[[waypoints]]
x_m = 0.0
y_m = 300.0
"""


def scenario(vessels: str):
    return parse_scenario(BASE + vessels, source="t.toml")


POWER = """
[[vessels]]
mmsi = 235000001
kind = "power"
length_m = 10.0
[vessels.approach]
course_rel_deg = 90.0
speed_m_s = 3.0
meet_s = 120.0
offset_m = 15.0
"""


def test_an_approach_meets_the_vehicle_where_it_says():
    s = scenario(POWER)
    (table,) = s.vessel_tables
    course, speed = expected_track(
        start_xy_m=(0.0, 0.0),
        start_yaw_rad=math.pi / 2,
        goal_xy_m=(0.0, 300.0),
        wind_toward_rad=0.0,
        wind_speed_m_s=5.0,
    )
    assert course == pytest.approx(math.pi / 2)  # a beam reach north: straight for the mark
    t = HOLD_S + 120.0
    heading = math.radians(table["course_deg"])
    assert table["course_deg"] == pytest.approx(0.0, abs=1e-9)  # 90 deg clockwise of north: east
    vessel = (table["x_m"] + 3.0 * t * math.cos(heading), table["y_m"] + 3.0 * t * math.sin(heading))
    own = (0.0 + 15.0, speed * 120.0)  # 15 m to the vehicle's starboard (east) of where it would be
    assert vessel == pytest.approx(own, abs=1e-6)


def test_a_sailing_approach_sails_at_the_polar_speed_and_the_wind_axis_works_it_out_again():
    sailing = POWER.replace('kind = "power"', 'kind = "sailing"').replace("speed_m_s = 3.0\n", "")
    s = scenario(sailing)
    assert "speed_m_s" not in s.vessel_tables[0] and s.vessels[0].speed_m_s is None
    sweep_text = f"""
[base]
scenario = "{(ROOT / "scenarios" / "encounters" / "crossing_opposite_tacks.toml").as_posix()}"
[axes]
wind_direction_offset_deg = [0, 180]
"vessels[0].approach.offset_m" = [0, 30]
"""
    runs = parse_sweep(sweep_text, source=str(ROOT / "x.toml"), directory=ROOT).runs
    places = {(r.scenario.vessel_tables[0]["x_m"], r.scenario.vessel_tables[0]["y_m"]) for r in runs}
    assert len(places) == 4  # each wind and each offset puts the vessel somewhere else


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (("course_rel_deg = 90.0", "course_rel = 90.0"), "approach.course_rel: unknown key"),
        (("meet_s = 120.0", "meet_s = -1.0"), "approach.meet_s: must be > 0"),
        (("speed_m_s = 3.0\n", ""), "approach.speed_m_s: required for a power vessel"),
        (("offset_m = 15.0", "offset_m = nan"), "approach.offset_m: must be a finite number"),
        (("length_m = 10.0", "length_m = 10.0\nx_m = 5.0"), "give an approach or x_m, not both"),
        (("mmsi = 235000001", "mmsi = 12"), "vessels[0].mmsi"),
        (("length_m = 10.0", "length_m = 10.0\ncolour = 1"), "vessels[0].colour: unknown key"),
    ],
)
def test_bad_vessels_are_named_with_the_key(change, words):
    with pytest.raises(ScenarioError, match=None) as caught:
        scenario(POWER.replace(*change))
    assert words in str(caught.value) and "t.toml" in str(caught.value)


def test_the_encounter_sweeps_expand_to_over_500_runs():
    counts = {
        name: len(load_sweep(ROOT / "scenarios" / "sweeps" / f"encounters_{name}.toml").runs)
        for name in ("sailing", "power", "overtaking")
    }
    assert counts == {"sailing": 192, "power": 288, "overtaking": 48} and sum(counts.values()) >= 500


def test_vessel_axes_are_checked():
    head = f'[base]\nscenario = "{(ROOT / "scenarios" / "encounters" / "power_head_on.toml").as_posix()}"\n[axes]\n'
    for axis, why in (
        ('"vessels[3].approach.meet_s" = [100]', "has 1 [[vessels]]"),
        ('"vessels[0].follows_rules" = [1, 0]', "true/false"),
        ('"vessels[0].colour" = [1]', "not an axis"),
    ):
        with pytest.raises(SweepError) as caught:
            parse_sweep(head + axis + "\n", source=str(ROOT / "x.toml"), directory=ROOT)
        assert why in str(caught.value)
    runs = parse_sweep(
        head + '"vessels[0].follows_rules" = [true, false]\n', source=str(ROOT / "x.toml"), directory=ROOT
    ).runs
    assert [r.scenario.vessels[0].follows_rules for r in runs] == [True, False]
