"""The 3 open-loop reference runs of 60 s, within 5 cm with default step settings."""

import math

import numpy as np
import pytest

from conftest import case_inputs, load_reference

CASES = load_reference("trajectories.json")["cases"]
TOLERANCE_M = 0.05


def run_case(model, case, dt_s):
    inputs = case_inputs(case)
    state = np.array(case["state"], dtype=float)
    t0 = case["time"]
    samples = {round(s["t"], 9): np.array(s["state"]) for s in case["samples"]}
    worst_m = 0.0
    worst_yaw_rad = 0.0
    steps = int(round(60.0 / dt_s))
    for i in range(steps):
        state = model.step(t0 + i * dt_s, state, dt_s, **inputs)
        t = round(t0 + (i + 1) * dt_s, 9)
        if t in samples:
            ref = samples[t]
            worst_m = max(worst_m, math.hypot(*(state[:3] - ref[:3])[:2]), abs(state[2] - ref[2]))
            worst_yaw_rad = max(worst_yaw_rad, abs(math.remainder(state[5] - ref[5], 2 * math.pi)))
    return worst_m, worst_yaw_rad, state, samples[round(t0 + 60.0, 9)]


@pytest.mark.parametrize("dt_s", [1.0, 0.1])
@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_trajectory_within_5_cm(case, dt_s, model):
    worst_m, worst_yaw_rad, final, expected_final = run_case(model, case, dt_s)
    assert worst_m < TOLERANCE_M, f"{case['name']}: position off by {worst_m:.4f} m"
    assert worst_yaw_rad < 1e-3
    assert np.allclose(final[6:12], expected_final[6:12], atol=1e-3)
    # The reference keeps yaw in (-2 pi, 2 pi); the comparison above would hide a wrap bug.
    assert abs(final[5]) < 2 * math.pi


def test_trajectories_agree_across_backends(model, vm_model):
    case = CASES[2]  # waves: the most demanding of the three
    a = run_case(model, case, 1.0)[2]
    b = run_case(vm_model, case, 1.0)[2]
    assert np.allclose(a, b, rtol=1e-9, atol=1e-9)
