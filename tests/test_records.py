"""sailcommon.records.replacer: the same copies as dataclasses.replace (its oracle), for the records the
vehicle copies at every frame, and the same refusals."""

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.core.state import VehicleState, replace_state
from autopilot.estimation import Estimate
from sailcommon.gcslink import Mode
from sailcommon.records import replacer

VALUES = {
    "mode": st.sampled_from(list(Mode)),
    "armed": st.booleans(),
    "current_seq": st.integers(0, 1000),
    "course_ref_rad": st.none() | st.floats(allow_nan=False),
    "target_xy": st.none() | st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
    "failsafe": st.none() | st.text(max_size=10),
    "last_frame_s": st.none() | st.floats(0, 1e6),
}


@settings(max_examples=200, deadline=None)
@given(st.fixed_dictionaries({}, optional=VALUES), st.fixed_dictionaries({}, optional=VALUES))
def test_a_copy_is_what_dataclasses_replace_gives(first, changes):
    state = dataclasses.replace(VehicleState(), **first)
    copied = replace_state(state, **changes)
    assert copied == dataclasses.replace(state, **changes) and type(copied) is VehicleState
    assert state == dataclasses.replace(VehicleState(), **first)  # the original is untouched
    with pytest.raises(dataclasses.FrozenInstanceError):
        copied.armed = True  # type: ignore[misc]


def test_an_estimate_copy_and_every_field_carried():
    estimate = Estimate(yaw_rad=1.0, true_wind_xy_m_s=(1.0, 2.0), gps_time_s=3.0)
    copy = replacer(Estimate)(estimate, roll_rad=0.5)
    for field in dataclasses.fields(Estimate):
        expected = 0.5 if field.name == "roll_rad" else getattr(estimate, field.name)
        assert getattr(copy, field.name) == expected or math.isnan(expected)


def test_an_unknown_field_is_refused_as_dataclasses_replace_refuses_it():
    with pytest.raises(TypeError, match="no field 'armd'"):
        replace_state(VehicleState(), armd=True)


def test_records_it_cannot_copy_faithfully_are_refused():
    @dataclasses.dataclass(frozen=True)
    class Unslotted:
        x: float = 0.0

    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        x: float = 0.0

        def __post_init__(self) -> None:
            pass

    for cls in (Unslotted, Checked):
        with pytest.raises(TypeError):
            replacer(cls)
