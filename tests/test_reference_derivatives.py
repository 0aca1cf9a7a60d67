"""The 48 derivative vectors of the original implementation, to 1e-9 relative error."""

import numpy as np
import pytest

from conftest import case_inputs, load_reference
from sailcommon.boat import reference_boat_params
from sailcommon.state import STATE_NAMES
from sitl.dynamics import FLOAT_OPS, DerivedConstants, boat_derivatives

REFERENCE = load_reference("derivatives.json")
CASES = REFERENCE["cases"]


def assert_matches_reference(actual: np.ndarray, expected: np.ndarray, name: str) -> None:
    # Relative error where the reference is non-zero; zeros must come out zero
    # to rounding (some components are exactly 0 by symmetry).
    tolerance = 1e-9 * np.abs(expected) + 1e-13
    bad = np.abs(actual - expected) > tolerance
    assert not bad.any(), f"{name}: " + ", ".join(
        f"{STATE_NAMES[i]} got {actual[i]!r} want {expected[i]!r}" for i in np.flatnonzero(bad)
    )


def test_reference_file_is_complete():
    assert len(CASES) == 48
    assert tuple(REFERENCE["state_names"]) == STATE_NAMES


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_compiled_model_matches_reference(case, model, vm_model):
    expected = np.array(case["derivative"])
    for boat in (model, vm_model):
        actual = boat.derivatives(case["time"], case["state"], **case_inputs(case))
        assert actual.shape == (14,)
        assert_matches_reference(actual, expected, f"{case['name']} ({boat.backend})")


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_scalar_python_oracle_matches_reference(case):
    params = reference_boat_params()
    actual = np.array(
        boat_derivatives(
            FLOAT_OPS,
            params,
            DerivedConstants.of(params),
            t=case["time"],
            state=case["state"],
            rudder_ref=case["rudder_ref"],
            sail_ref=case["sail_ref"],
            wind_x=case["wind"]["x"],
            wind_y=case["wind"]["y"],
            wave_length=case["wave"]["length"],
            wave_direction=case["wave"]["direction"],
            wave_amplitude=case["wave"]["amplitude"],
            boom_side=0,
        )
    )
    assert_matches_reference(actual, np.array(case["derivative"]), case["name"])


def test_holding_the_boom_on_its_leeward_side_changes_nothing(model):
    """Our boom model agrees with the reference whenever the boom is where the wind puts it."""
    for case in CASES:
        inputs = case_inputs(case)
        side = model.boom_side_for(case["state"], wind_xy_m_s=inputs["wind_xy_m_s"])
        held = model.derivatives(case["time"], case["state"], boom_side=side, **inputs)
        assert_matches_reference(held, np.array(case["derivative"]), case["name"])
