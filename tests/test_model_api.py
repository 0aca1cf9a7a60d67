"""The model's public API: shapes, validation of bad input, determinism, backends."""

import math

import numpy as np
import pytest

from sailcommon.boat import reference_boat_params
from sitl.model import CALM_WATER, BoatModel, Wave

BEAM = dict(rudder_ref_rad=0.0, sail_ref_rad=0.8, wind_xy_m_s=(0.0, -5.0))


def beam_reach_state():
    state = np.zeros(14)
    state[6] = 0.5
    state[13] = 0.8
    return state


def test_step_returns_a_new_state_and_leaves_the_input_alone(model):
    state = beam_reach_state()
    before = state.copy()
    after = model.step(0.0, state, 0.1, **BEAM)
    assert after.shape == (14,)
    assert np.array_equal(state, before)
    assert after[0] > state[0]  # moving forward along +x


def test_step_accepts_lists(model):
    after = model.step(0.0, beam_reach_state().tolist(), 0.1, **BEAM)
    assert np.array_equal(after, model.step(0.0, beam_reach_state(), 0.1, **BEAM))


def test_zero_interval_is_the_identity(model):
    state = beam_reach_state()
    assert np.array_equal(model.step(3.0, state, 0.0, **BEAM), state)


def test_repeated_runs_are_bit_identical(model):
    def run():
        state, result = beam_reach_state(), None
        for i in range(200):
            result = model.advance(
                0.1 * i,
                state,
                0.1,
                **BEAM,
                wave=Wave(length_m=20, direction_rad=0.3, amplitude_m=0.4),
                boom_side=None if result is None else result.boom_side,
                first_step_s=None if result is None else result.next_step_s,
            )
            state = result.state
        return state

    assert run().tobytes() == run().tobytes()


def test_a_fresh_model_gives_the_same_numbers(model):
    other = BoatModel(backend=model.backend)
    state = beam_reach_state()
    assert model.step(0.0, state, 1.0, **BEAM).tobytes() == other.step(0.0, state, 1.0, **BEAM).tobytes()


def test_backends_agree(model, vm_model):
    state = beam_reach_state()
    np.testing.assert_allclose(
        model.step(0.0, state, 5.0, **BEAM), vm_model.step(0.0, state, 5.0, **BEAM), rtol=1e-10, atol=1e-12
    )


def test_default_backend_compiles_when_a_compiler_exists(model):
    import shutil

    if shutil.which("gcc") or shutil.which("cc"):
        assert model.backend == "jit"


def test_unknown_backend_is_refused():
    with pytest.raises(ValueError, match="backend must be"):
        BoatModel(backend="gpu")  # type: ignore[arg-type]


@pytest.mark.parametrize("bad_state", [np.zeros(13), np.zeros((14, 1)), [0.0] * 15])
def test_wrong_state_shape_is_refused(model, bad_state):
    with pytest.raises(ValueError, match=r"state must have shape \(14,\)"):
        model.step(0.0, bad_state, 0.1, **BEAM)
    with pytest.raises(ValueError, match=r"state must have shape \(14,\)"):
        model.derivatives(0.0, bad_state, **BEAM)


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(rudder_ref_rad=math.nan), "rudder_ref_rad must be finite"),
        (dict(sail_ref_rad=math.inf), "sail_ref_rad must be finite"),
        (dict(wind_xy_m_s=(math.nan, 0.0)), r"wind_xy_m_s\[0\] must be finite"),
    ],
)
def test_non_finite_inputs_are_named(model, change, message):
    inputs = {**BEAM, **change}
    with pytest.raises(ValueError, match=message):
        model.step(0.0, beam_reach_state(), 0.1, **inputs)
    with pytest.raises(ValueError, match=message):
        model.derivatives(0.0, beam_reach_state(), **inputs)


def test_non_finite_state_is_named(model):
    state = beam_reach_state()
    state[11] = math.nan
    with pytest.raises(ValueError, match=r"state\[11\] \(yaw_rate\) must be finite"):
        model.step(0.0, state, 0.1, **BEAM)


@pytest.mark.parametrize("dt_s", [-0.1, math.nan, math.inf])
def test_bad_interval_is_refused(model, dt_s):
    with pytest.raises(ValueError, match="dt_s must be a finite number >= 0"):
        model.step(0.0, beam_reach_state(), dt_s, **BEAM)


def test_bad_boom_side_is_refused(model):
    with pytest.raises(ValueError, match="boom_side must be"):
        model.advance(0.0, beam_reach_state(), 0.1, **BEAM, boom_side=0)


def test_wind_must_be_a_pair(model):
    with pytest.raises(ValueError, match="wind_xy_m_s must be"):
        model.step(0.0, beam_reach_state(), 0.1, rudder_ref_rad=0.0, sail_ref_rad=0.8, wind_xy_m_s=(1.0, 2.0, 3.0))


@pytest.mark.parametrize(
    "kwargs", [dict(length_m=0.0), dict(length_m=-5.0), dict(amplitude_m=-0.1), dict(direction_rad=math.nan)]
)
def test_bad_wave_is_refused(kwargs):
    with pytest.raises(ValueError, match="Wave"):
        Wave(**kwargs)


def test_calm_water_is_flat():
    assert CALM_WATER.amplitude_m == 0.0


def test_another_boat_gives_other_numbers(model):
    heavy = BoatModel(reference_boat_params().replace(mass_kg=700.0))
    state = beam_reach_state()
    assert not np.allclose(heavy.derivatives(0.0, state, **BEAM), model.derivatives(0.0, state, **BEAM))


def test_positive_rudder_turns_to_starboard(model):
    """Sign convention: rudder > 0 makes the yaw (counter-clockwise) rate negative."""
    state = beam_reach_state()
    state[6] = 1.0
    state[12] = 0.2
    xdot = model.derivatives(0.0, state, rudder_ref_rad=0.2, sail_ref_rad=0.8, wind_xy_m_s=(0.0, 0.0))
    assert xdot[11] < 0


def test_auto_backend_falls_back_to_the_interpreter_without_a_compiler(monkeypatch):
    import sitl.model as model_module

    monkeypatch.setattr(model_module, "_find_c_compiler", lambda: None)
    assert BoatModel().backend == "vm"
    with pytest.raises(RuntimeError, match="needs a C compiler"):
        BoatModel(backend="jit")


def test_jit_leaves_no_files_behind(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.chdir(tmp_path)
    BoatModel()
    assert list(tmp_path.iterdir()) == []
