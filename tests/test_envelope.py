"""The helm envelope (autopilot.envelope): its file, its prior, the vehicle's evidence, and the polar planner
keeping to it."""

import dataclasses
import math

import numpy as np
import pytest

from autopilot import core
from autopilot.envelope import (
    ENVELOPE_TWA_DEG,
    MOTION_MIN_S,
    PRIOR_WEIGHT_S,
    STEADY_S,
    EnvelopeError,
    EnvelopeState,
    HelmEnvelope,
    SeaRow,
    bin_of,
    course_factors,
    describe_bins,
    format_envelope,
    parse_envelope,
    reference_envelope,
    update_envelope,
)
from autopilot.planner.bounded import BoundedPlanner
from autopilot.planner.problem import Plan, PlanRequest
from autopilot.polar import reference_polar

N = len(ENVELOPE_TWA_DEG)
WIND_FROM_RAD = math.pi  # the wind from the West (ENU): a course of 0 is a dead run, pi/2 a beam reach


def _row(name: str, motion_deg_s: float, error_deg: float, made_good: float) -> SeaRow:
    return SeaRow(
        name=name,
        motion_rad_s=math.radians(motion_deg_s),
        rms_error_rad=(math.radians(error_deg),) * N,
        made_good=(made_good,) * N,
        tack_loss_s=4.0,
        gybe_loss_s=1.0,
    )


TWO_SEAS = HelmEnvelope(rows=(_row("calm", 0.0, 0.0, 1.0), _row("rough", 10.0, 40.0, 0.5)), tws_m_s=5.0)


def test_the_reference_file_round_trips_and_says_what_the_steep_sea_allows():
    envelope = reference_envelope()
    assert parse_envelope(format_envelope(envelope)) == envelope
    roughest = envelope.rows[-1]
    held = [math.degrees(e) <= 10.0 for e in roughest.rms_error_rad]
    # docs/control.md: in 0.5 m x 20 m waves only the beam reaches are held within 10 deg RMS
    assert describe_bins(tuple(held)) == "70-110 deg"
    assert envelope.rows[0].name == "calm" and all(
        f == pytest.approx(1.0, abs=0.02) for f in envelope.rows[0].made_good
    )


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("nonsense = [", "not TOML"),
        ("tws_m_s = 5\ntwa_deg = [40, 60]\n", "twa_deg must be"),
        (format_envelope(TWO_SEAS).replace("made_good", "made_bad"), "missing 'made_good'"),
        (format_envelope(TWO_SEAS).replace("motion_deg_s = 10.000", "motion_deg_s = nan"), "motion must be"),
        (format_envelope(TWO_SEAS).replace("0.500", "7.0", 1), "made-good fractions"),
        (format_envelope(TWO_SEAS).replace("tws_m_s = 5", "tws_m_s = -5"), "wind speed"),
    ],
)
def test_a_bad_envelope_file_is_refused_with_what_is_wrong(text, message):
    with pytest.raises(EnvelopeError, match=message):
        parse_envelope(text, source="test.toml")


def test_the_prior_is_linear_in_motion_between_the_measured_seas():
    error, made_good = TWO_SEAS.prior(math.radians(2.5))
    assert np.allclose(error, math.radians(10.0)) and np.allclose(made_good, 0.875)
    assert np.allclose(TWO_SEAS.prior(math.radians(50.0))[1], 0.5)  # beyond the roughest: the roughest
    assert np.allclose(TWO_SEAS.prior(math.nan)[1], 0.5)  # not a number: the roughest, not the calmest


def test_bins_cover_either_side_of_the_wind():
    assert bin_of(math.radians(45.0)) == 0 and bin_of(math.radians(-45.0)) == 0
    assert bin_of(math.radians(175.0)) == N - 1 and bin_of(math.radians(-179.0)) == N - 1
    assert bin_of(math.radians(91.0)) == 3


def _sail(state: EnvelopeState, *, seconds: float, course_rad: float, sailed_rad: float, speed: float, rate: float):
    for k in range(int(seconds * 10)):
        state = update_envelope(
            state,
            t_s=(state.time_s or 0.0) + 0.1 if k or state.time_s is not None else 0.0,
            roll_rate_rad_s=rate,
            pitch_rate_rad_s=0.0,
            course_ref_rad=course_rad,
            course_rad=sailed_rad,
            wind_from_rad=WIND_FROM_RAD,
            velocity_xy_m_s=(speed * math.cos(sailed_rad), speed * math.sin(sailed_rad)),
        )
    return state


def test_evidence_is_taken_only_once_a_course_has_been_held():
    state = _sail(EnvelopeState(), seconds=STEADY_S - 1.0, course_rad=0.0, sailed_rad=0.2, speed=1.0, rate=0.1)
    assert sum(w for w, _, _ in state.evidence()) == 0.0 and state.motion_rad_s == 0.0
    state = _sail(state, seconds=MOTION_MIN_S + 6.0, course_rad=0.0, sailed_rad=0.2, speed=1.0, rate=0.1)
    seconds, mean_sq, made_good = state.evidence()[bin_of(0.0 - WIND_FROM_RAD)]
    assert seconds == pytest.approx(MOTION_MIN_S + 5.0, abs=0.5)
    assert math.sqrt(mean_sq) == pytest.approx(0.2, rel=1e-6)
    assert made_good == pytest.approx(math.cos(0.2), rel=1e-6)  # along the commanded course
    assert state.motion_rad_s == pytest.approx(0.1, rel=1e-6)
    # A new course starts the wait again; nothing is added to the old bin meanwhile.
    before = state.evidence()
    state = _sail(state, seconds=5.0, course_rad=math.pi / 2, sailed_rad=math.pi / 2, speed=1.0, rate=0.1)
    assert [w for w, _, _ in state.evidence()] == pytest.approx([w for w, _, _ in before], rel=1e-2)


def test_values_that_are_not_numbers_change_nothing_they_feed():
    state = _sail(EnvelopeState(), seconds=30.0, course_rad=0.0, sailed_rad=0.1, speed=1.0, rate=0.1)
    after = update_envelope(
        state,
        t_s=state.time_s + 0.1,
        roll_rate_rad_s=math.nan,
        pitch_rate_rad_s=math.inf,
        course_ref_rad=0.0,
        course_rad=math.nan,
        wind_from_rad=WIND_FROM_RAD,
        velocity_xy_m_s=(math.nan, 0.0),
    )
    assert after.motion_rad_s == pytest.approx(state.motion_rad_s, rel=1e-3)
    assert all(math.isfinite(v) for row in after.evidence() for v in row)
    assert update_envelope(state, t_s=math.nan, **_no_motion()) is state
    assert update_envelope(state, t_s=state.time_s - 1.0, **_no_motion()) is state  # time going back


def _no_motion() -> dict:
    return dict(
        roll_rate_rad_s=0.0,
        pitch_rate_rad_s=0.0,
        course_ref_rad=None,
        course_rad=0.0,
        wind_from_rad=None,
        velocity_xy_m_s=(0.0, 0.0),
    )


def test_own_evidence_outweighs_the_prior_as_it_grows():
    speeds = np.ones(N)
    factors, held = course_factors(TWO_SEAS, motion_rad_s=0.0, evidence=(), polar_speed_m_s=speeds, limit_rad=0.2)
    assert np.allclose(factors, 1.0) and all(held)
    # PRIOR_WEIGHT_S of evidence at half the polar speed, 30 deg off: halfway between
    evidence = ((PRIOR_WEIGHT_S, math.radians(30.0) ** 2, 0.5),) * N
    factors, held = course_factors(
        TWO_SEAS, motion_rad_s=0.0, evidence=evidence, polar_speed_m_s=speeds, limit_rad=math.radians(10.0)
    )
    assert np.allclose(factors, 0.75)
    assert not any(held)  # sqrt((0 + 30^2) / 2) = 21 deg > 10
    bad = ((math.nan, 1.0, 1.0),) * N
    assert np.allclose(
        course_factors(TWO_SEAS, motion_rad_s=0.0, evidence=bad, polar_speed_m_s=speeds, limit_rad=1.0)[0], 1.0
    )


# -- the planner keeping to it ----------------------------------------------------------------------------

STEEP_MOTION_RAD_S = reference_envelope().rows[-1].motion_rad_s


@pytest.fixture(scope="module")
def planner() -> BoundedPlanner:
    return BoundedPlanner(reference_polar(), envelope=reference_envelope())


def _request(goal_xy, **changes) -> PlanRequest:
    base = PlanRequest(
        x_m=0.0,
        y_m=0.0,
        yaw_rad=0.0,
        surge_m_s=0.7,
        sway_m_s=0.0,
        wind_xy_m_s=(5.0, 0.0),  # blowing toward the East: from WIND_FROM_RAD
        goal_xy_m=goal_xy,
        no_go_rad=math.radians(45.0),
    )
    return dataclasses.replace(base, **changes)


def _twa_deg(plan: Plan) -> np.ndarray:
    return np.degrees(np.abs(np.remainder(plan.course_rad - WIND_FROM_RAD + math.pi, 2 * math.pi) - math.pi))


def test_a_run_in_the_steep_sea_is_planned_at_the_speed_the_boat_makes(planner):
    """A straight run to a goal dead downwind and far beyond the horizon: the plan's distance is the polar's
    times the made-good fraction the envelope measured there (a hand check of the curve's scaling)."""
    goal = (2000.0, 0.0)
    whole = planner.plan(_request(goal, yaw_rad=0.0))
    steep = planner.plan(_request(goal, use_envelope=True, sea_motion_rad_s=STEEP_MOTION_RAD_S))
    assert whole.success and steep.success
    travelled = float(whole.xy_m[-1, 0])
    polar_run = reference_polar().boat_speed_m_s(twa_rad=math.pi, tws_m_s=5.0) * float(whole.t_s[-1])
    assert travelled == pytest.approx(polar_run, rel=0.05)
    # still a straight run (the broad reaches make no more toward the goal), at 0.43 of the polar's speed
    assert np.all(_twa_deg(steep) > 179.0)
    made_m_s = float(steep.xy_m[-1, 0]) / float(steep.t_s[-1])
    expected = travelled / float(whole.t_s[-1]) * reference_envelope().rows[-1].made_good[-1]
    assert made_m_s == pytest.approx(expected, rel=0.02)


def test_with_nav_envelope_2_a_plan_keeps_to_the_courses_held(planner):
    for goal in ((200.0, 0.0), (0.0, 200.0), (-200.0, 50.0)):
        plan = planner.plan(
            _request(
                goal,
                yaw_rad=math.pi / 2,  # on a beam reach (a start off the band turns onto it in the first interval)
                use_envelope=True,
                sea_motion_rad_s=STEEP_MOTION_RAD_S,
                hold_limit_rad=math.radians(10.0),
            )
        )
        assert plan.success and plan.held_bins is not None and not plan.envelope_relaxed
        assert describe_bins(plan.held_bins) == "70-110 deg"
        assert np.all((_twa_deg(plan) >= 68.0) & (_twa_deg(plan) <= 112.0)), _twa_deg(plan)


def test_when_no_held_course_leads_on_the_whole_polar_is_planned_and_said(planner):
    plan = planner.plan(
        _request((200.0, 0.0), use_envelope=True, sea_motion_rad_s=STEEP_MOTION_RAD_S, hold_limit_rad=math.radians(1.0))
    )
    assert plan.success and plan.envelope_relaxed
    state, events = core.set_plan(core.VehicleState(), plan, t_s=0.0, target_xy=(200.0, 0.0))
    assert [e.text for e in events] == [
        "Planner: no course the helm holds in this sea leads to the goal; planning with the whole polar"
    ]
    assert core.set_plan(state, plan, t_s=5.0, target_xy=(200.0, 0.0))[1] == ()  # said once


def test_a_request_with_a_limit_that_is_not_a_number_is_refused(planner):
    plan = planner.plan(_request((200.0, 0.0), use_envelope=True, hold_limit_rad=math.nan))
    assert not plan.success and "hold_limit_rad" in plan.status


@pytest.mark.parametrize("value", [1e200, -1e300, math.inf, math.nan])
def test_any_rate_or_velocity_from_a_frame_leaves_a_usable_state(value):
    state = _sail(EnvelopeState(), seconds=30.0, course_rad=0.0, sailed_rad=0.1, speed=1.0, rate=0.1)
    for _ in range(20):
        state = update_envelope(
            state,
            t_s=state.time_s + 0.1,
            roll_rate_rad_s=value,
            pitch_rate_rad_s=value,
            course_ref_rad=0.0,
            course_rad=0.1,
            wind_from_rad=WIND_FROM_RAD,
            velocity_xy_m_s=(value, value),
        )
    factors, held = course_factors(
        reference_envelope(),
        motion_rad_s=state.motion_rad_s,
        evidence=state.evidence(),
        polar_speed_m_s=np.ones(N),
        limit_rad=math.radians(10.0),
    )
    assert np.all(np.isfinite(factors)) and np.all((factors >= 0) & (factors <= 1.5)) and len(held) == N
