"""The safety layer (autopilot.safety) against fence zones of every shape: a course inside that does not
cross the fence stands and one that does is turned; a boat on the wrong side of a zone is steered back to
the allowed side on a sailable course (and a course that already goes back is not blocked); where no
course is safe, the verdict says so, and the vehicle holds."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.planner.problem import WallObstacle, capsule_table
from autopilot.safety import (
    SAMPLE_S,
    Guard,
    Motion,
    SafetyLimits,
    Zones,
    check_course,
    predicted_paths,
    safe_course,
    zone_clearances,
    zone_path_clearances,
)

D = math.radians
LIMITS = SafetyLimits(margin_m=2.0, horizon_s=15.0, turn_radius_m=8.0)
NO_GO = D(45.0)
FROM_NORTH_WEST = D(135.0)  # ENU: where the wind comes from
FROM_SOUTH = D(-90.0)


def motion(x, y, *, heading_deg=0.0, speed=0.7):
    return Motion(position_xy_m=(x, y), heading_rad=D(heading_deg), speed_m_s=speed, leeway_rad=0.0)


def verdict(zones, m, course_deg, *, wind=FROM_NORTH_WEST, limits=LIMITS, **kwargs):
    return check_course(
        motion=m, course_rad=D(course_deg), zones=zones, wind_from_rad=wind, no_go_rad=NO_GO, limits=limits, **kwargs
    )


def path_of(m, course_rad, *, wind=FROM_NORTH_WEST, limits=LIMITS):
    samples = int(round(limits.horizon_s / SAMPLE_S))
    return predicted_paths(m, np.full((1, samples), course_rad), wind_from_rad=wind, no_go_rad=NO_GO, limits=limits)


def sailable(course_rad, wind=FROM_NORTH_WEST):
    return abs(math.remainder(course_rad - wind, 2 * math.pi)) >= NO_GO - 1e-9


def inclusion(vertices, *, clockwise=False):
    return Zones.of(polygons=[(list(reversed(vertices)) if clockwise else vertices, True)])


SQUARE = [(0.0, 0.0), (60.0, 0.0), (60.0, 60.0), (0.0, 60.0)]
SQUARE_COLLINEAR = [  # the same square with vertices along its edges, one of them twice
    (0.0, 0.0),
    (30.0, 0.0),
    (60.0, 0.0),
    (60.0, 30.0),
    (60.0, 30.0),
    (60.0, 60.0),
    (30.0, 60.0),
    (0.0, 60.0),
    (0.0, 30.0),
]
L_SHAPE = [(0.0, 0.0), (100.0, 0.0), (100.0, 40.0), (40.0, 40.0), (40.0, 100.0), (0.0, 100.0)]
U_SHAPE = [(0.0, 0.0), (90.0, 0.0), (90.0, 90.0), (60.0, 90.0), (60.0, 30.0), (30.0, 30.0), (30.0, 90.0), (0.0, 90.0)]
THIN = [(0.0, 0.0), (200.0, 0.0), (200.0, 6.0), (0.0, 6.0)]
TRIANGLE = [(0.0, 0.0), (80.0, 0.0), (40.0, 70.0)]

# (shape, boat inside, a course there that keeps inside, a course there that crosses the fence, speed); the boat
# heads its course (in the thin one, East along it)
INSIDE_CASES = {
    "square": (SQUARE, (30.0, 30.0), 0.0, None, 0.7),
    "square, crossing": (SQUARE, (45.0, 30.0), None, 0.0, 1.5),
    "collinear vertices": (SQUARE_COLLINEAR, (30.0, 30.0), 0.0, None, 0.7),
    "collinear vertices, crossing": (SQUARE_COLLINEAR, (45.0, 30.0), None, 0.0, 1.5),
    # The L's vertical arm: down the arm, then from the arm across its foot into the horizontal arm (beyond
    # the line of the inner wall y = 40 there, on the other side of it from the boat, yet inside: judged from
    # the boat's side of each wall, that looked crossed); across the arm's side wall it does cross.
    "L, down its arm": (L_SHAPE, (20.0, 90.0), -90.0, None, 2.0),
    "L, from one arm into the other": (L_SHAPE, (8.0, 50.0), -30.0, None, 3.0),
    "L, along the other arm": (L_SHAPE, (90.0, 20.0), 180.0, None, 3.0),
    "L, out of its arm": (L_SHAPE, (8.0, 50.0), None, 0.0, 3.0),
    "U, down its left arm": (U_SHAPE, (15.0, 80.0), -90.0, None, 2.0),
    "U, across the gap between its arms": (U_SHAPE, (15.0, 70.0), None, 0.0, 2.0),
    "thin": (THIN, (20.0, 3.0), 0.0, None, 0.7),
    "thin, crossing": (THIN, (20.0, 3.0), None, 80.0, 0.7),  # heading East, told to turn across
    "triangle": (TRIANGLE, (40.0, 20.0), 0.0, None, 0.7),
    "triangle, crossing": (TRIANGLE, (55.0, 20.0), None, 0.0, 1.5),
}


@pytest.mark.parametrize("clockwise", [False, True], ids=["counter-clockwise", "clockwise"])
@pytest.mark.parametrize("case", list(INSIDE_CASES))
def test_inside_an_inclusion_polygon_a_course_stands_unless_it_crosses_the_fence(case, clockwise):
    vertices, (x, y), clear_deg, crossing_deg, speed = INSIDE_CASES[case]
    zones = inclusion(vertices, clockwise=clockwise)
    course_deg = clear_deg if clear_deg is not None else crossing_deg
    m = motion(x, y, heading_deg=0.0 if vertices is THIN else course_deg, speed=speed)
    result = verdict(zones, m, course_deg)
    if clear_deg is not None:
        assert (result.guard, result.changed, result.course_rad) == (Guard.CLEAR, False, D(clear_deg))
        assert result.clearance_m >= LIMITS.margin_m
    else:
        assert result.changed and result.guard == Guard.STEERED
        assert sailable(result.course_rad)
        # the course given keeps the margin inside the fence all along its predicted path
        assert zone_path_clearances(path_of(m, result.course_rad), zones).min() >= LIMITS.margin_m - 1e-9


def test_judged_from_the_boat_s_side_of_each_wall_the_l_looked_crossed():
    """Finding (b): the same walls as a bare capsule table (no zone, so judged from the boat's side of each
    wall's line) turn the course from one arm of the L into the other that the zone lets stand."""
    walls = capsule_table(tuple(WallObstacle(*a, *b) for a, b in zip(L_SHAPE, L_SHAPE[1:] + L_SHAPE[:1], strict=True)))
    m = motion(8.0, 50.0, heading_deg=-30.0, speed=3.0)
    kwargs = dict(motion=m, course_rad=D(-30.0), wind_from_rad=FROM_NORTH_WEST, no_go_rad=NO_GO, limits=LIMITS)
    assert safe_course(table=walls, **kwargs)[1]
    assert safe_course(zones=inclusion(L_SHAPE), **kwargs) == (D(-30.0), False)


LONG = SafetyLimits(margin_m=2.0, horizon_s=30.0, turn_radius_m=8.0)
"""outside, the boat may first have to turn round on its 8 m circle: the way back is judged over 30 s"""

# (shape, boat outside, its heading: along the fence, not back across it)
OUTSIDE_CASES = {
    "square, west of it": (SQUARE, (-5.0, 30.0), 90.0),
    "square, north of it (back in is upwind)": (SQUARE, (30.0, 65.0), 0.0),
    "collinear vertices": (SQUARE_COLLINEAR, (65.0, 30.0), 90.0),
    "L, in the corner between its arms": (L_SHAPE, (45.0, 47.0), 45.0),
    "U, in the gap between its arms": (U_SHAPE, (42.0, 60.0), 90.0),
    "thin (back in is upwind)": (THIN, (50.0, 8.0), 0.0),
    "triangle": (TRIANGLE, (70.0, 30.0), 120.0),
}


@pytest.mark.parametrize("clockwise", [False, True], ids=["counter-clockwise", "clockwise"])
@pytest.mark.parametrize("case", list(OUTSIDE_CASES))
def test_outside_an_inclusion_polygon_the_boat_is_steered_back_in(case, clockwise):
    """Finding (a): a boat beyond its inclusion fence is steered back across it (judged from the boat's side,
    the wall kept it out before), on a sailable course toward the allowed side; the commanded course, on
    along the fence, is not a way back."""
    vertices, (x, y), heading = OUTSIDE_CASES[case]
    zones = inclusion(vertices, clockwise=clockwise)
    m = motion(x, y, heading_deg=heading, speed=1.0)
    result = verdict(zones, m, heading, wind=FROM_SOUTH, limits=LONG)
    assert result.guard == Guard.RETURNING and result.changed
    _assert_back(zones, m, result.course_rad)


def _assert_back(zones, m, course_rad):
    """The course is sailable, points to the allowed side (within 90 deg of the bearing of its nearest point)
    and its path is back there by the horizon's end."""
    assert sailable(course_rad, FROM_SOUTH)
    start = np.array(m.position_xy_m)
    grid = np.stack(np.meshgrid(np.arange(-20.0, 220.0, 0.25), np.arange(-20.0, 120.0, 0.25)), axis=-1).reshape(-1, 2)
    allowed = grid[zone_clearances(grid, zones).min(axis=1) > 0.0]
    nearest = allowed[np.argmin(np.hypot(*(allowed - start).T))]
    assert math.cos(course_rad - math.atan2(*(nearest - start)[::-1])) > 0.0
    path = path_of(m, course_rad, wind=FROM_SOUTH, limits=LONG)
    assert zone_clearances(path[0, -1:], zones).min() > 0.0


def test_a_course_that_already_goes_back_in_is_not_blocked():
    zones = inclusion(SQUARE)
    back_in = motion(-3.0, 30.0, heading_deg=0.0)
    result = verdict(zones, back_in, 0.0, wind=FROM_SOUTH)
    assert (result.guard, result.changed, result.course_rad) == (Guard.RETURNING, False, 0.0)


def test_an_inclusion_circle_keeps_the_boat_in_and_steers_it_back():
    zones = Zones.of(circles=[(0.0, 0.0, 40.0, True)])
    assert verdict(zones, motion(0.0, 0.0), 0.0).guard == Guard.CLEAR
    assert verdict(zones, motion(25.0, 0.0, speed=1.5), 0.0).guard == Guard.STEERED
    out = motion(45.0, 0.0, heading_deg=90.0, speed=1.0)
    result = verdict(zones, out, 90.0, wind=FROM_SOUTH, limits=LONG)
    assert result.guard == Guard.RETURNING and result.changed
    _assert_back(zones, out, result.course_rad)


@pytest.mark.parametrize("clockwise", [False, True], ids=["counter-clockwise", "clockwise"])
def test_inside_an_exclusion_polygon_the_boat_is_steered_out(clockwise):
    block = [(20.0, 20.0), (40.0, 20.0), (40.0, 40.0), (20.0, 40.0)]
    zones = Zones.of(polygons=[(list(reversed(block)) if clockwise else block, False)])
    m = motion(23.0, 30.0, heading_deg=90.0, speed=1.0)  # 3 m inside its west edge, told to go deeper
    result = verdict(zones, m, 0.0, wind=FROM_SOUTH, limits=LONG)
    assert result.guard == Guard.RETURNING and result.changed
    _assert_back(zones, m, result.course_rad)


def test_inside_an_exclusion_circle_the_boat_is_steered_out():
    zones = Zones.of(circles=[(0.0, 0.0, 10.0, False)])
    m = motion(6.0, 0.0, heading_deg=90.0, speed=1.0)  # 4 m inside, told to go through its centre
    result = verdict(zones, m, 180.0, wind=FROM_SOUTH, limits=LONG)
    assert result.guard == Guard.RETURNING and result.changed
    _assert_back(zones, m, result.course_rad)


CORRIDOR = [(-2.5, -5.0), (2.5, -5.0), (2.5, 9.0), (-2.5, 9.0)]


def test_boxed_in_with_room_to_stop_short_there_is_no_safe_course():
    """Running North up a corridor 5 m wide and 9 m long ahead: held on, the course touches its end; any other
    touches its sides, even turning on a 3 m circle (head to wind too: a half turn). Left to itself the boat
    stops short (3.5 m of way, then a drift of 3 m downwind)."""
    result = verdict(inclusion(CORRIDOR), motion(0.0, 0.0, heading_deg=90.0), 90.0, wind=FROM_SOUTH)
    assert result.guard == Guard.NO_SAFE_COURSE and result.changed and math.isfinite(result.course_rad)


def test_where_holding_would_drift_onto_the_fence_the_farthest_off_course_is_steered():
    wall_ahead = Zones.of(polygons=[([(1.0, -50.0), (100.0, -50.0), (100.0, 50.0), (1.0, 50.0)], False)])
    result = verdict(wall_ahead, motion(0.0, 0.0, speed=1.0), 0.0, wind=FROM_SOUTH)
    assert result.guard == Guard.UNAVOIDABLE and math.isfinite(result.course_rad)


# -- any input: a finite course or a clear refusal -----------------------------------------------

ANY = st.floats(allow_nan=True, allow_infinity=True)
ANGLE = st.one_of(st.floats(-10.0, 10.0), ANY)


@settings(max_examples=300, deadline=None)
@given(
    x=ANY,
    y=ANY,
    heading=ANGLE,
    speed=st.one_of(st.floats(0.0, 5.0), ANY),
    leeway=ANGLE,
    course=ANGLE,
    wind=ANGLE,
    no_go=st.one_of(st.floats(0.0, 1.5), ANY),
    margin=st.one_of(st.floats(0.0, 10.0), ANY),
    horizon=st.one_of(st.floats(0.0, 30.0), ANY),
    held=st.one_of(st.none(), ANGLE),
)
def test_any_input_gives_a_finite_course_or_a_clear_refusal(
    x, y, heading, speed, leeway, course, wind, no_go, margin, horizon, held
):
    zones = Zones.of(polygons=[(L_SHAPE, True), (CORRIDOR, False)], circles=[(60.0, 20.0, 5.0, False)])
    m = Motion(position_xy_m=(x, y), heading_rad=heading, speed_m_s=speed, leeway_rad=leeway)
    kwargs = dict(
        motion=m,
        course_rad=course,
        zones=zones,
        wind_from_rad=wind,
        no_go_rad=no_go,
        limits=SafetyLimits(margin_m=margin, horizon_s=horizon),
        held_course_rad=held,
    )
    result = check_course(**kwargs)
    assert isinstance(result.guard, Guard) and math.isfinite(result.course_rad)
    essentials = (x, y, heading, speed, course, wind, no_go, margin)
    if not all(math.isfinite(v) for v in essentials):
        assert result.guard == Guard.REFUSED and result.reason
    if result.guard != Guard.REFUSED:
        assert not result.reason
    course_out, changed = safe_course(**kwargs)
    assert math.isfinite(course_out) and isinstance(changed, bool)


@settings(max_examples=100, deadline=None)
@given(
    x=st.floats(-20.0, 120.0),
    y=st.floats(-20.0, 120.0),
    heading=st.floats(-math.pi, math.pi),
    speed=st.floats(0.0, 3.0),
    course=st.floats(-math.pi, math.pi),
    clockwise=st.booleans(),
)
def test_a_course_left_standing_keeps_its_margin_inside_a_concave_fence(x, y, heading, speed, course, clockwise):
    zones = inclusion(U_SHAPE, clockwise=clockwise)
    m = Motion(position_xy_m=(x, y), heading_rad=heading, speed_m_s=speed, leeway_rad=0.0)
    result = check_course(
        motion=m, course_rad=course, zones=zones, wind_from_rad=FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS
    )
    assert math.isfinite(result.course_rad)
    now = float(zone_clearances(np.array([[x, y]]), zones).min())
    if result.guard == Guard.CLEAR and now >= 0.0:
        samples = int(round(LIMITS.horizon_s / SAMPLE_S))
        path = predicted_paths(
            m, np.full((1, samples), course), wind_from_rad=FROM_SOUTH, no_go_rad=NO_GO, limits=LIMITS
        )
        assert zone_path_clearances(path, zones).min() >= min(LIMITS.margin_m, now) - 1e-9


# -- in the vehicle ---------------------------------------------------------------------------------


def _vehicle_fenced(polygon_m, *, east_m=0.0, **motion):
    """Sailing 5 s at (east_m, 0) (the mean motion settles), then armed in AUTO for (40, -40) and fenced by
    one inclusion polygon, for 3 s more. -> (state, outputs after the arm, parameters)."""
    from test_autopilot_core import BOAT, GAINS, PARAMS, frame

    from autopilot.core import Mode, VehicleState, request_arm, request_mode, set_fence, set_mission, step
    from autopilot.mission import Fence
    from inprocess import mission_through, polygon

    state = set_mission(VehicleState(), mission_through([(40.0, -40.0)]))
    frames = [frame(0.1 * i, east=east_m, **motion) for i in range(80)]
    for f in frames[:50]:
        state, _ = step(state, f, params=PARAMS, gains=GAINS, boat=BOAT)
    state, _, _ = request_mode(state, Mode.AUTO, PARAMS)
    state, _, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    state = set_fence(state, Fence(polygons=(polygon(polygon_m, inclusion=True),)))
    outputs = []
    for f in frames[50:]:
        state, out = step(state, f, params=PARAMS, gains=GAINS, boat=BOAT)
        outputs.append(out)
    return state, outputs, PARAMS


def test_with_no_safe_course_the_vehicle_holds_and_says_so():
    from autopilot.core import Mode

    # Running South down the corridor (turned round: the wind from the North, astern).
    corridor = [(x, -y) for x, y in CORRIDOR]
    state, outputs, params = _vehicle_fenced(corridor, yaw_ned=math.pi, vn=-0.7, awa_cw=math.pi, aws=4.3)
    texts = [e.text for out in outputs for e in out.events]
    assert "Fence guard: no safe course, holding" in texts
    assert state.mode == Mode.HOLD and state.course_ref_rad is None
    held = outputs[-1]
    assert held.rudder_rad == 0.0 and held.sail_rad == params.control.sail_max_rad  # HOLD's safe state


def test_outside_its_fence_the_vehicle_s_rtl_and_the_layer_agree():
    """Sailing West at 1 m/s, 5 m beyond the fence's east side and on for home at its middle: the breach's RTL
    goes home across the wall, and the layer lets it (judged from the boat's side, that wall was one to keep
    off: the layer turned the boat to 30 deg, away from the fence, against the RTL)."""
    import dataclasses

    from test_autopilot_core import BOAT, GAINS, PARAMS, frame

    from autopilot.core import Mode, VehicleState, request_arm, request_mode, set_fence, set_mission, step
    from autopilot.mission import Fence
    from inprocess import mission_through, polygon

    def west(i):  # on a beam reach, the wind from the North; at x = 55 after 5 s
        return frame(0.1 * i, east=60.0 - 0.1 * i, yaw_ned=-math.pi / 2, ve=-1.0, awa_cw=math.pi / 2)

    state = set_mission(VehicleState(), mission_through([(40.0, 40.0)]))
    for i in range(50):
        state, _ = step(state, west(i), params=PARAMS, gains=GAINS, boat=BOAT)
    state, _, _ = request_mode(state, Mode.AUTO, PARAMS)
    state, _, _ = request_arm(state, arm=True, force=False, params=PARAMS)
    field = [(-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0)]
    home = (-60.0, 0.0)  # the middle of the field, in the vehicle's frame (its origin: the first fix, at x = 60)
    state = set_fence(dataclasses.replace(state, home_xy=home), Fence(polygons=(polygon(field, inclusion=True),)))
    texts = []
    for i in range(50, 60):
        state, out = step(state, west(i), params=PARAMS, gains=GAINS, boat=BOAT)
        texts += [e.text for e in out.events]
        assert state.course_ref_rad is not None and math.cos(state.course_ref_rad) < -0.99  # West, home
    assert texts == ["Fence breach: outside inclusion polygon 1, RTL"] and state.mode == Mode.RTL
    assert state.fence_breach and state.fence_guard_s is None  # the layer left the RTL's course alone


def test_a_negative_horizon_is_refused_not_an_overflow():
    """Found by the property test above: a horizon of -9e307 s overflowed the sample count."""
    for horizon in (-8.98846567431158e307, -1.0, math.nan):
        verdict = check_course(
            motion=Motion(position_xy_m=(0.0, 0.0), heading_rad=0.0, speed_m_s=0.0, leeway_rad=0.0),
            course_rad=0.0,
            table=np.array([[5.0, 0.0, 5.0, 0.0, 1.0]]),
            wind_from_rad=0.0,
            no_go_rad=0.0,
            limits=SafetyLimits(margin_m=0.0, horizon_s=horizon),
        )
        assert verdict.guard == Guard.REFUSED and "horizon" in verdict.reason
