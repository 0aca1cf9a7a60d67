"""The rudder-flow-sign model option (docs/boat-model.md, "The rudder's force follows the flow"):
off, the reference; on, the rudder's force reverses going astern, smoothly through u = 0."""

import math
from importlib import resources

import numpy as np
import pytest

from conftest import case_inputs, load_reference
from sailcommon.boat import ParamsError, load_boat_params, reference_boat_params
from sailcommon.state import STATE_NAMES
from sitl.dynamics import FLOAT_OPS, RUDDER_FLOW_SIGN_SCALE_M_S, DerivedConstants, boat_derivatives
from sitl.model import BoatModel, Wave
from sitl.run_cli import boat_from_args, build_parser

CASES = load_reference("derivatives.json")["cases"]
ASTERN = [case for case in CASES if case["state"][6] < 0]
AHEAD = [case for case in CASES if case["state"][6] >= 0.2]  # tanh(u / 0.01) is exactly 1.0 from 0.191 m/s
RUDDER_FORCE_ROWS = [6, 7, 8, 11]  # surge, sway, heave and yaw accelerations: where the rudder's force enters
ON = reference_boat_params().replace(rudder_flow_sign=1.0)


@pytest.fixture(scope="module")
def on_model() -> BoatModel:
    return BoatModel(ON)


@pytest.fixture(scope="module")
def on_vm_model() -> BoatModel:
    return BoatModel(ON, backend="vm")


def assert_close(actual, expected, what, rtol=1e-9, atol=1e-13):
    bad = np.abs(np.asarray(actual) - np.asarray(expected)) > rtol * np.abs(expected) + atol
    assert not bad.any(), f"{what}: " + ", ".join(
        f"{STATE_NAMES[i]} got {actual[i]!r} want {expected[i]!r}" for i in np.flatnonzero(bad)
    )


def rudder_contribution(model, case, rudder_rad=None):
    """What the rudder's force adds to the accelerations: the derivative minus that with the blade centred
    (rudder_ref is kept, and the rudder-rate row left out, so only the force differs)."""
    state = np.array(case["state"], dtype=float)
    if rudder_rad is not None:
        state[12] = rudder_rad
    centred = state.copy()
    centred[12] = 0.0
    inputs = case_inputs(case)
    with_blade = model.derivatives(case["time"], state, **inputs)
    without = model.derivatives(case["time"], centred, **inputs)
    return (with_blade - without)[RUDDER_FORCE_ROWS]


def oracle(params, case, state=None, boom_side=0):
    return np.array(
        boat_derivatives(
            FLOAT_OPS,
            params,
            DerivedConstants.of(params),
            t=case["time"],
            state=list(case["state"] if state is None else state),
            rudder_ref=case["rudder_ref"],
            sail_ref=case["sail_ref"],
            wind_x=case["wind"]["x"],
            wind_y=case["wind"]["y"],
            wave_length=case["wave"]["length"],
            wave_direction=case["wave"]["direction"],
            wave_amplitude=case["wave"]["amplitude"],
            boom_side=boom_side,
        )
    )


def test_off_in_the_reference_boat():
    assert reference_boat_params().rudder_flow_sign == 0.0


def test_the_sample_states_go_astern_and_ahead():
    """The reference vectors this file leans on include sternway (so the tests below can fail)."""
    assert len(ASTERN) >= 4 and min(case["state"][6] for case in ASTERN) <= -0.2
    assert len(AHEAD) >= 30


@pytest.mark.parametrize("case", ASTERN, ids=[c["name"] for c in ASTERN])
def test_off_is_the_reference_astern(case, model):
    """Off (the shipped boat): the derivative going astern is the original implementation's."""
    expected = np.array(case["derivative"])
    assert_close(model.derivatives(case["time"], case["state"], **case_inputs(case)), expected, case["name"])
    assert_close(oracle(reference_boat_params(), case), expected, case["name"] + " (float)")


@pytest.mark.parametrize("case", ASTERN, ids=[c["name"] for c in ASTERN])
def test_on_the_rudder_force_reverses_astern(case, model, on_model):
    u = case["state"][6]
    off = rudder_contribution(model, case)
    on = rudder_contribution(on_model, case)
    assert np.all(np.abs(off) > 0)
    assert_close(on, math.tanh(u / RUDDER_FLOW_SIGN_SCALE_M_S) * off, case["name"], atol=1e-15)
    if u <= -0.2:
        assert_close(on, -off, case["name"], atol=1e-15)
    # The side force: a positive rudder turns the boat to starboard going ahead (yaw acceleration < 0).
    # Going astern the water meets the blade from behind: off, it still does (the reference); on, the
    # stern goes to starboard and the bow to port.
    plus = rudder_contribution(on_model, case, rudder_rad=0.2)
    assert plus[3] > 0 > rudder_contribution(model, case, rudder_rad=0.2)[3]
    # And the blade's drag opposes the sternway (the reference's pushes the boat further astern).
    assert plus[0] > 0


@pytest.mark.parametrize("case", AHEAD[:12], ids=[c["name"] for c in AHEAD[:12]])
def test_on_changes_nothing_going_ahead(case, on_model, on_vm_model):
    expected = np.array(case["derivative"])
    for boat in (on_model, on_vm_model):
        assert_close(boat.derivatives(case["time"], case["state"], **case_inputs(case)), expected, case["name"])
    assert_close(oracle(ON, case), expected, case["name"] + " (float)")


def test_on_every_forward_reference_vector_is_unchanged(on_model):
    for case in AHEAD:
        actual = on_model.derivatives(case["time"], case["state"], **case_inputs(case))
        assert_close(actual, np.array(case["derivative"]), case["name"])


def _random_states(rng, count):
    """Wide states, a third of them with the surge inside the smooth sign's band (|u| < 5 u0)."""
    states = []
    for index in range(count):
        state = np.array(
            [
                *rng.uniform(-500, 500, 2),
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.8, 0.8),
                rng.uniform(-0.3, 0.3),
                rng.uniform(-2 * math.pi, 2 * math.pi),
                rng.uniform(-1.5, 3.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-0.5, 0.5),
                *rng.uniform(-1.0, 1.0, 3),
                rng.uniform(-0.7, 0.7),
                rng.uniform(0.0, math.pi / 2),
            ]
        )
        if index % 3 == 0:
            state[6] = rng.uniform(-5, 5) * RUDDER_FLOW_SIGN_SCALE_M_S
        states.append(state)
    return states


def test_compiled_model_matches_the_float_oracle_with_the_option_on(on_model, on_vm_model):
    rng = np.random.default_rng(20260415)
    for index, state in enumerate(_random_states(rng, 150)):
        case = {
            "time": float(rng.uniform(0, 500)),
            "state": state.tolist(),
            "rudder_ref": float(rng.uniform(-0.6, 0.6)),
            "sail_ref": float(rng.uniform(0, 1.5)),
            "wind": {"x": float(rng.uniform(-10, 10)), "y": float(rng.uniform(-10, 10))},
            "wave": {
                "length": float(rng.uniform(10, 100)),
                "direction": float(rng.uniform(-math.pi, math.pi)),
                "amplitude": float(rng.uniform(0, 0.5)),
            },
        }
        boom = (0, 1, -1)[index % 3]
        expected = oracle(ON, case, boom_side=boom)
        for boat in (on_model, on_vm_model):
            actual = boat.derivatives(case["time"], state, boom_side=None if boom == 0 else boom, **case_inputs(case))
            assert_close(actual, expected, f"state {index} ({boat.backend})", atol=1e-11)


def test_the_force_is_smooth_through_zero_surge(on_model):
    """No jump at u = 0, and a finite slope there: the smooth sign, not a step."""
    state = np.zeros(14)
    state[7], state[12] = 0.5, 0.5  # drifting sideways at 0.5 m/s with the rudder hard over
    kwargs = {"rudder_ref_rad": 0.5, "sail_ref_rad": 0.0, "wind_xy_m_s": (0.0, 0.0), "wave": Wave()}
    values = []
    for u in (-2e-6, -1e-6, 0.0, 1e-6, 2e-6):
        state[6] = u
        values.append(on_model.derivatives(0.0, state, **kwargs)[11])
    slopes = np.diff(values) / 1e-6
    assert values[2] == pytest.approx((values[1] + values[3]) / 2, abs=1e-9)
    assert np.ptp(slopes) <= 1e-3 * np.max(np.abs(slopes))  # one straight line through 0: tanh is smooth there


def _astern_run(model):
    """Head to wind, 0.3 m/s astern, the rudder hard over for 60 s: on, the boat swings and its surge
    crosses zero several times; off, the reference's rudder drag drives it further astern."""
    state = np.zeros(14)
    state[6], state[12] = -0.3, 0.6
    boom, first_step = None, None
    counts, crossings = [], 0
    for index in range(600):
        result = model.advance(
            0.1 * index,
            state,
            0.1,
            rudder_ref_rad=0.6,
            sail_ref_rad=0.0,
            wind_xy_m_s=(-5.0, 0.0),
            boom_side=boom,
            first_step_s=first_step,
        )
        crossings += (result.state[6] < 0) != (state[6] < 0)
        counts.append(result.substeps + result.rejected)
        state, boom, first_step = result.state, result.boom_side, result.next_step_s
    return np.array(counts), crossings, state


def test_an_astern_run_does_not_crawl(model, on_model):
    counts, crossings, _ = _astern_run(on_model)
    assert crossings >= 3
    # Measured: 1.97 trial steps per 0.1 s interval, 13 at most (a hard sign, u0 = 1e-6 m/s: 17 and 545).
    assert counts.mean() < 3.0 and counts.max() <= 30
    reference_counts, reference_crossings, reference_final = _astern_run(model)
    assert reference_crossings == 0 and reference_final[6] < -0.5  # the reference's rudder drag, astern
    assert reference_counts.mean() < 4.0


def test_the_boat_file_and_the_sitl_flag_set_it(tmp_path):
    reference = resources.files("sailcommon.data").joinpath("reference_boat.toml").read_text()
    assert "rudder_flow_sign = 0\n" in reference
    path = tmp_path / "boat.toml"
    path.write_text(reference.replace("rudder_flow_sign = 0\n", "rudder_flow_sign = 1\n"))
    assert load_boat_params(path).rudder_flow_sign == 1.0
    for bad in ("0.5", "2", "true"):
        path.write_text(reference.replace("rudder_flow_sign = 0\n", f"rudder_flow_sign = {bad}\n"))
        with pytest.raises(ParamsError, match="rudder_flow_sign"):
            load_boat_params(path)

    parser = build_parser()
    assert boat_from_args(parser.parse_args([])).rudder_flow_sign == 0.0
    assert boat_from_args(parser.parse_args(["--rudder-flow-sign"])).rudder_flow_sign == 1.0
    path.write_text(reference.replace("rudder_flow_sign = 0\n", "rudder_flow_sign = 1\n"))
    assert boat_from_args(parser.parse_args(["--boat", str(path)])).rudder_flow_sign == 1.0
    assert boat_from_args(parser.parse_args(["--boat", str(path), "--no-rudder-flow-sign"])).rudder_flow_sign == 0.0
    assert "--rudder-flow-sign" in parser.format_help()
