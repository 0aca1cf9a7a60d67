"""A bear-away and a gybe through the real processes (sitl and autopilot in lockstep, the polar planner),
judged by the truth: the turns the closed loop measures (tests/test_helm_turns.py, docs/control.md) are
the ones the vehicle sails when its planner asks for them."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from runner.metrics import summarise
from runner.processes import run_processes
from runner.record import column
from runner.scenario import parse_scenario

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

# 5 m/s blowing toward the East (from the West), flat water. A beam reach north, the mark dead downwind.
BEAR_AWAY = """
name = "bear away onto a run"
[environment]
wind = "5@0"
seed = 3
[start]
yaw_deg = 90.0
[[waypoints]]
x_m = 70.0
y_m = 0.0
[run]
max_sim_time_s = 200
"""

# A broad reach north-east with the wind over the port quarter; the mark south-east: the other gybe.
GYBE = """
name = "gybe onto the other broad reach"
[environment]
wind = "5@0"
seed = 4
[start]
yaw_deg = 30.0
[[waypoints]]
x_m = 60.0
y_m = -50.0
[run]
max_sim_time_s = 200
"""


def _twa_deg(truth: np.ndarray) -> np.ndarray:
    wind_from = np.arctan2(-column(truth, "wind_y"), -column(truth, "wind_x"))
    return np.degrees(np.abs(np.remainder(column(truth, "yaw") - wind_from + math.pi, 2 * math.pi) - math.pi))


@pytest.fixture(scope="module")
def runs():
    scenarios = [parse_scenario(text, source=f"{name}.toml") for name, text in (("bear", BEAR_AWAY), ("gybe", GYBE))]
    with ThreadPoolExecutor(max_workers=2) as pool:  # side by side, each on its own free ports
        records = list(pool.map(run_processes, scenarios))
    return {
        name: (scenario, record, summarise(scenario, record))
        for name, scenario, record in zip(("bear", "gybe"), scenarios, records, strict=True)
    }


def _running(record) -> np.ndarray:
    t = column(record.truth, "t_s")
    return record.truth[(t >= record.release_s) & (t <= (record.end_s or t[-1]))]


def test_a_bear_away_onto_a_run_is_made_within_15_s_and_held(runs):
    _, record, result = runs["bear"]
    assert result["error"] is None and result["reached"], result
    truth = _running(record)
    t = column(truth, "t_s") - record.release_s
    twa = _twa_deg(truth)
    assert twa[0] == pytest.approx(90.0, abs=3.0)  # it starts on the beam reach
    turned = np.flatnonzero(twa >= 150.0)
    assert turned.size and t[turned[0]] <= 15.0, "the bear-away to 150 deg TWA took longer than 15 s"
    # Held: from then on the boat never rounds up toward a reach again.
    assert np.min(twa[turned[0] :]) >= 130.0
    assert result["plan_tracking_m"]["p95"] <= 3.0, result["plan_tracking_m"]


def test_a_gybe_brings_the_boom_across_once_and_the_boat_does_not_round_up(runs):
    _, record, result = runs["gybe"]
    assert result["error"] is None and result["reached"], result
    assert result["gybes"] == result["announced_gybes"] == 1 and result["tacks"] == 0, result
    truth = _running(record)
    t = column(truth, "t_s") - record.release_s
    boom = column(truth, "boom_side")
    crossings = np.flatnonzero(np.diff(boom[boom != 0]) != 0)
    assert crossings.size == 1, "the boom came across more than once: it slammed back"
    crossed = int(np.flatnonzero((np.diff(boom) != 0) & (boom[1:] != 0) & (boom[:-1] != 0))[0]) + 1
    twa = _twa_deg(truth)
    # No broach: after the boom came over the boat stays off the wind; 10 s after it, it is steady on its
    # new broad reach (the next 30 s within 15 deg of true wind angle; the plan then eases it down to the mark).
    assert np.min(twa[crossed:]) >= 100.0
    steady = (t >= t[crossed] + 10.0) & (t <= t[crossed] + 40.0)
    assert np.ptp(twa[steady]) <= 15.0, f"true wind angle {np.min(twa[steady]):.0f}-{np.max(twa[steady]):.0f} deg"
    assert np.min(twa[steady]) >= 110.0
