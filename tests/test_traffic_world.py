"""Other vessels on the water (issue 26): sitl.traffic's declarations, motion and AIS reports, and one run of
the real `sitl --traffic --aivdm-out` process."""

from __future__ import annotations

import dataclasses
import itertools
import math
import socket
import textwrap
import time
from typing import Any

import numpy as np
import pytest

from sailcommon.ais import (
    KNOT_M_S,
    AisClass,
    AisReport,
    VesselKind,
    decode_ais_vessel,
    encode_ais_vessel,
    report_interval_s,
)
from sailcommon.aivdm import AivdmReader
from sailcommon.cpa import cpa_tcpa
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import mavlink, new_link, pack
from sailcommon.polar import reference_polar
from sitl.traffic import (
    MAX_VESSELS,
    TrafficError,
    TrafficState,
    VesselSpec,
    advance_traffic,
    due_reports,
    give_way_distance_m,
    initial_traffic,
    load_traffic_file,
    parse_vessels,
    vmg_angles_rad,
)

POLAR = reference_polar()
HOME = LocalFrame(47.2667, 8.6667, 0.0)
FROM_NORTH = (0.0, -5.0)
"""5 m/s blowing toward the south"""
FAR = (1e5, 1e5)
DT = 0.1


def power(**changes: object) -> VesselSpec:
    fields: dict = dict(
        mmsi=211000001,
        kind=VesselKind.POWER,
        length_m=20.0,
        beam_m=5.0,
        ship_type=70,
        ais_class=AisClass.A,
        start_xy_m=(0.0, 0.0),
        course_rad=0.0,
        speed_m_s=5.0,
    )
    fields.update(changes)
    return VesselSpec(**fields)


def sailing(**changes: object) -> VesselSpec:
    fields: dict = dict(
        mmsi=211000002,
        kind=VesselKind.SAILING,
        length_m=3.0,
        beam_m=1.0,
        ship_type=36,
        ais_class=AisClass.B,
        start_xy_m=(0.0, 0.0),
        course_rad=None,
        speed_m_s=None,
    )
    fields.update(changes)
    return VesselSpec(**fields)


def run(
    traffic: TrafficState,
    seconds: float,
    *,
    wind=FROM_NORTH,
    own_xy=FAR,
    own_v=(0.0, 0.0),
    own_length_m: float = 1.0,
) -> list[TrafficState]:
    """Every state of `seconds` of 0.1 s steps; the vehicle moves steadily from own_xy at own_v."""
    states = [traffic]
    for step in range(int(round(seconds / DT))):
        t = step * DT
        own = (own_xy[0] + own_v[0] * t, own_xy[1] + own_v[1] * t)
        traffic = advance_traffic(
            traffic,
            dt_s=DT,
            wind_xy_m_s=wind,
            own_xy_m=own,
            own_velocity_xy_m_s=own_v,
            own_length_m=own_length_m,
            polar=POLAR,
        )
        states.append(traffic)
    return states


def start(*specs: VesselSpec, wind=FROM_NORTH) -> TrafficState:
    return initial_traffic(specs, wind_xy_m_s=wind, polar=POLAR)


# -- parsing ---------------------------------------------------------------------------------------------

GOOD_POWER = {"mmsi": 211000001, "kind": "power", "length_m": 20.0, "x_m": 0.0, "y_m": 0.0, "speed_m_s": 5.0,
              "course_deg": 90.0}  # fmt: skip
GOOD_SAILING = {"mmsi": 211000002, "kind": "sailing", "length_m": 8.0, "x_m": 10, "y_m": -5, "waypoints": [[0, 100]]}


def test_a_declaration_gives_the_documented_defaults():
    power_spec, sailing_spec = parse_vessels([GOOD_POWER, GOOD_SAILING], source="f.toml")
    assert power_spec.kind == VesselKind.POWER and sailing_spec.kind == VesselKind.SAILING
    assert power_spec.course_rad == pytest.approx(math.pi / 2)  # CCW from East: north
    assert (power_spec.beam_m, power_spec.ship_type, power_spec.ais_class) == (5.0, 70, AisClass.A)
    assert (sailing_spec.beam_m, sailing_spec.ship_type, sailing_spec.ais_class) == (8.0 / 3, 36, AisClass.B)
    assert sailing_spec.speed_m_s is None and sailing_spec.waypoints_xy_m == ((0.0, 100.0),)
    assert sailing_spec.start_xy_m == (10.0, -5.0) and not power_spec.follows_rules and power_spec.ais_loss == 0.0


def _with(base: dict, **changes: object) -> dict:
    table = dict(base)
    for key, value in changes.items():
        if value is None:
            table.pop(key, None)
        else:
            table[key] = value
    return table


@pytest.mark.parametrize(
    ("table", "key", "words"),
    [
        (_with(GOOD_POWER, colour="red"), "vessels[0].colour", "unknown key"),
        (_with(GOOD_POWER, mmsi=12345), "vessels[0].mmsi", "nine-digit"),
        (_with(GOOD_POWER, mmsi=211000001.0), "vessels[0].mmsi", "nine-digit"),
        (_with(GOOD_POWER, mmsi=None), "vessels[0].mmsi", "required"),
        (_with(GOOD_POWER, kind="motor"), "vessels[0].kind", '"power" or "sailing"'),
        (_with(GOOD_POWER, name="A" * 21), "vessels[0].name", "20 characters"),
        (_with(GOOD_POWER, name="caf\u00e9"), "vessels[0].name", "AIS's alphabet"),
        (_with(GOOD_POWER, length_m=0), "vessels[0].length_m", "(0, 400]"),
        (_with(GOOD_POWER, length_m=401), "vessels[0].length_m", "(0, 400]"),
        (_with(GOOD_POWER, length_m=float("nan")), "vessels[0].length_m", "finite"),
        (_with(GOOD_POWER, length_m="20"), "vessels[0].length_m", "must be a number"),
        (_with(GOOD_POWER, length_m=True), "vessels[0].length_m", "must be a number"),
        (_with(GOOD_POWER, beam_m=21.0), "vessels[0].beam_m", "its length"),
        (_with(GOOD_POWER, ship_type=100), "vessels[0].ship_type", "1-99"),
        (_with(GOOD_POWER, ship_type=36), "vessels[0].ship_type", "sailing vessel's type"),
        (_with(GOOD_POWER, ais_class="C"), "vessels[0].ais_class", '"A" or "B"'),
        (_with(GOOD_POWER, ais_loss=1.0), "vessels[0].ais_loss", "[0, 1)"),
        (_with(GOOD_POWER, ais_loss=-0.1), "vessels[0].ais_loss", "[0, 1)"),
        (_with(GOOD_POWER, x_m=float("inf")), "vessels[0].x_m", "finite"),
        (_with(GOOD_POWER, y_m=None), "vessels[0].y_m", "required"),
        (_with(GOOD_POWER, course_deg=float("nan")), "vessels[0].course_deg", "finite"),
        (_with(GOOD_POWER, speed_m_s=26), "vessels[0].speed_m_s", "[0, 25]"),
        (_with(GOOD_POWER, speed_m_s=None), "vessels[0].speed_m_s", "required for a power vessel"),
        (_with(GOOD_POWER, course_deg=None), "vessels[0].course_deg", "neither"),
        (_with(GOOD_POWER, waypoints=[[0, 1, 2]]), "vessels[0].waypoints[0]", "[x_m, y_m]"),
        (_with(GOOD_POWER, waypoints=[[0, float("nan")]]), "vessels[0].waypoints[0]", "finite"),
        (_with(GOOD_POWER, waypoints="north"), "vessels[0].waypoints", "array"),
        (_with(GOOD_POWER, follows_rules="yes"), "vessels[0].follows_rules", "true or false"),
        (_with(GOOD_SAILING, speed_m_s=1.0), "vessels[0].speed_m_s", "polar"),
        (_with(GOOD_SAILING, waypoints=None), "vessels[0].course_deg", "neither"),
        (_with(GOOD_SAILING, give_way_s=60.0), "vessels[0].give_way_s", "only a vessel that follows_rules"),
    ],
)
def test_a_bad_declaration_names_the_file_the_key_and_the_rule(table, key, words):
    with pytest.raises(TrafficError) as caught:
        parse_vessels([table], source="f.toml")
    message = str(caught.value)
    assert message.startswith(f"f.toml: {key}: "), message
    assert words in message, message


def test_duplicate_mmsis_too_many_vessels_and_a_non_array_are_refused():
    with pytest.raises(TrafficError, match=r"f.toml: vessels\[1\].mmsi: 211000001 is vessels\[0\]'s already"):
        parse_vessels([GOOD_POWER, _with(GOOD_SAILING, mmsi=211000001)], source="f.toml")
    many = [_with(GOOD_POWER, mmsi=211000000 + i) for i in range(MAX_VESSELS + 1)]
    with pytest.raises(TrafficError, match="at most 500 vessels"):
        parse_vessels(many, source="f.toml")
    assert len(parse_vessels(many[:MAX_VESSELS], source="f.toml")) == MAX_VESSELS
    with pytest.raises(TrafficError, match=r"f.toml: vessels: must be an array of tables"):
        parse_vessels({"mmsi": 1}, source="f.toml")
    with pytest.raises(TrafficError, match=r"f.toml: vessels\[0\]: must be a table"):
        parse_vessels([3], source="f.toml")


def test_a_traffic_file_is_read_from_its_vessels_array_ignoring_other_keys(tmp_path):
    path = tmp_path / "scenario.toml"
    path.write_text(
        textwrap.dedent(
            """
            name = "a scenario with traffic"
            [start]
            yaw_deg = 0.0
            [[vessels]]
            mmsi = 211000001
            kind = "power"
            length_m = 20.0
            x_m = 100.0
            y_m = 0.0
            course_deg = 180.0
            speed_m_s = 4.0
            follows_rules = true
            """
        )
    )
    (spec,) = load_traffic_file(path)
    assert spec.follows_rules and spec.start_xy_m == (100.0, 0.0)
    assert spec.course_rad is not None and abs(spec.course_rad) == pytest.approx(math.pi)
    (tmp_path / "bad.toml").write_text("[[vessels]]\nmmsi = 211000001\nkind = 'power'\nspeed_m_s = -1\n")
    with pytest.raises(TrafficError, match=r"bad.toml: vessels\[0\]\.length_m: required"):
        load_traffic_file(tmp_path / "bad.toml")
    (tmp_path / "none.toml").write_text("name = 'x'\n")
    with pytest.raises(TrafficError, match=r"none.toml: vessels: no \[\[vessels\]\]"):
        load_traffic_file(tmp_path / "none.toml")
    (tmp_path / "broken.toml").write_text("[[vessels]\n")
    with pytest.raises(TrafficError, match="not TOML"):
        load_traffic_file(tmp_path / "broken.toml")
    with pytest.raises(TrafficError, match="cannot read"):
        load_traffic_file(tmp_path / "missing.toml")


# -- power vessels ------------------------------------------------------------------------------------------


def test_a_power_vessel_holds_its_course_and_speed():
    course = math.radians(30.0)
    final = run(start(power(course_rad=course, speed_m_s=4.0, start_xy_m=(10.0, -20.0))), 100.0)[-1].vessels[0]
    assert final.speed_m_s == pytest.approx(4.0, abs=1e-12)
    assert final.course_rad == pytest.approx(course, abs=1e-12)
    assert (final.x_m, final.y_m) == pytest.approx((10.0 + 400.0 * math.cos(course), -20.0 + 400.0 * math.sin(course)))


def test_a_power_vessel_follows_its_waypoints_then_holds_the_last_legs_course():
    spec = power(course_rad=None, waypoints_xy_m=((200.0, 0.0), (200.0, 200.0)), length_m=20.0)
    states = run(start(spec), 150.0)
    legs = [s.vessels[0].leg for s in states]
    assert legs[-1] == 2 and legs == sorted(legs)
    for index, point in enumerate(spec.waypoints_xy_m):
        reached = next(s.vessels[0] for s in states if s.vessels[0].leg > index)
        assert math.hypot(reached.x_m - point[0], reached.y_m - point[1]) <= 20.0 + 5.0 * DT
    final = states[-1].vessels[0]
    assert final.course_rad == pytest.approx(math.pi / 2, abs=1e-9)  # the last leg: north
    assert final.y_m > 300.0


def test_a_power_vessel_turns_at_most_3_deg_a_second():
    states = run(start(power(course_rad=0.0, waypoints_xy_m=((-500.0, 0.0),))), 90.0)
    courses = np.unwrap([s.vessels[0].course_rad for s in states])
    rates = np.abs(np.diff(courses)) / DT
    assert rates.max() <= math.radians(3.0) + 1e-9
    assert rates.max() == pytest.approx(math.radians(3.0))
    turned = np.abs(courses - courses[0])
    assert turned[int(55 / DT)] < math.radians(170.0)  # 180 deg takes at least 60 s
    final = states[-1].vessels[0]
    bearing = math.atan2(0.0 - final.y_m, -500.0 - final.x_m)
    assert abs(math.remainder(final.course_rad - bearing, 2 * math.pi)) < math.radians(1.0)  # on its way


def test_a_power_vessels_speed_changes_with_a_10_s_time_constant():
    slow = with_vessels(start(power(speed_m_s=6.0)), speed_m_s=2.0)
    after = run(slow, 10.0)[-1].vessels[0]
    assert after.speed_m_s == pytest.approx(6.0 - 4.0 * math.exp(-1.0), rel=1e-9)


def with_vessels(traffic: TrafficState, **changes: Any) -> TrafficState:
    """Every vessel's state with these changes."""
    return TrafficState(traffic.specs, tuple(dataclasses.replace(v, **changes) for v in traffic.vessels))


CROSSING_OWN_XY = (0.0, 0.0)
CROSSING_OWN_V = (0.0, 1.0)
"""the vehicle sails north at 1 m/s; the vessel comes from the west on a collision course, the vehicle on its
starboard side"""


def crossing(follows_rules: bool) -> tuple[VesselSpec, list[TrafficState]]:
    spec = power(start_xy_m=(-400.0, 80.0), course_rad=0.0, speed_m_s=5.0, follows_rules=follows_rules)
    states = run(start(spec), 300.0, own_xy=CROSSING_OWN_XY, own_v=CROSSING_OWN_V, own_length_m=1.0)
    return spec, states


def _ranges(states: list[TrafficState]) -> np.ndarray:
    ranges = []
    for step, state in enumerate(states):
        t = step * DT
        vessel = state.vessels[0]
        ranges.append(math.hypot(vessel.x_m - CROSSING_OWN_V[0] * t, vessel.y_m - CROSSING_OWN_V[1] * t))
    return np.array(ranges)


def test_a_rule_following_power_vessel_gives_way_to_starboard_and_resumes():
    spec, states = crossing(follows_rules=True)
    distance = give_way_distance_m(spec, 1.0)
    assert distance == 80.0
    giving = [s.vessels[0].giving_way for s in states]
    first = giving.index(True)
    assert first < 10  # the danger is plain from the start
    altered = states[first + 1].vessels[0].give_way_course_rad
    # To starboard (clockwise) from east: a negative ENU angle, by one of the listed alterations.
    assert any(math.isclose(-altered, math.radians(a)) for a in (30.0, 45.0, 60.0, 90.0)), math.degrees(altered)
    # On its new course the predicted CPA is the give-way distance at least.
    step = next(i for i, s in enumerate(states) if i > first and abs(s.vessels[0].course_rad - altered) < 1e-9)
    steady = states[step].vessels[0]
    t = step * DT
    rel = (CROSSING_OWN_V[0] * t - steady.x_m, CROSSING_OWN_V[1] * t - steady.y_m)
    velocity = (
        CROSSING_OWN_V[0] - steady.speed_m_s * math.cos(steady.course_rad),
        CROSSING_OWN_V[1] - steady.speed_m_s * math.sin(steady.course_rad),
    )
    assert cpa_tcpa(rel, velocity)[0] >= distance
    ranges = _ranges(states)
    _, unruly = crossing(follows_rules=False)
    assert _ranges(unruly).min() < 20.0  # without the rules it would (nearly) hit
    assert ranges.min() >= 0.75 * distance  # the turn itself takes some seconds
    assert ranges.min() > 3.0 * _ranges(unruly).min()
    # Past and opening, it resumes its course (east) and no longer gives way.
    last = giving[::-1].index(True)
    assert last > 0
    final = states[-1].vessels[0]
    assert not final.giving_way and final.course_rad == pytest.approx(0.0, abs=1e-9)


def test_no_give_way_when_the_vehicle_overtakes():
    spec = power(start_xy_m=(0.0, 60.0), course_rad=math.pi / 2, speed_m_s=1.0, follows_rules=True)
    own_v = (0.0, 3.0)
    states = run(start(spec), 60.0, own_xy=(0.0, 0.0), own_v=own_v, own_length_m=1.0)
    assert not any(s.vessels[0].giving_way for s in states)
    assert all(s.vessels[0].course_rad == pytest.approx(math.pi / 2) for s in states)
    # The same geometry with the vessel overtaking the vehicle (the vehicle slower): it gives way.
    overtaken = run(start(spec), 60.0, own_xy=(0.0, 100.0), own_v=(0.0, 0.5), own_length_m=1.0)
    assert any(s.vessels[0].giving_way for s in overtaken)


# -- sailing vessels ----------------------------------------------------------------------------------------


def test_a_rule_following_sailing_vessel_on_port_tack_keeps_clear_of_the_vehicle_on_starboard():
    """The wind from the north. The vehicle sails west (starboard tack), the vessel east toward it (port
    tack), on a collision course: rule 12(a)(i), the vessel gives way, bearing away (south, away from the wind)."""
    vessel = sailing(start_xy_m=(-250.0, 0.0), course_rad=0.0, follows_rules=True)
    states = run(start(vessel), 200.0, own_xy=(0.0, 0.0), own_v=(-1.0, 0.0), own_length_m=4.0)
    giving = [s.vessels[0] for s in states if s.vessels[0].giving_way]
    assert giving and giving[0].give_way_course_rad < 0.0  # clockwise from east: bearing away, to the south
    least = min(math.hypot(s.vessels[0].x_m - (-1.0 * i * DT), s.vessels[0].y_m) for i, s in enumerate(states))
    assert least >= 0.75 * give_way_distance_m(vessel, 4.0)
    # The vehicle on port tack (sailing east) and the vessel on starboard (west): the vehicle keeps clear.
    mirrored = sailing(start_xy_m=(250.0, 0.0), course_rad=math.pi, follows_rules=True)
    states = run(start(mirrored), 200.0, own_xy=(0.0, 0.0), own_v=(1.0, 0.0), own_length_m=4.0)
    assert not any(s.vessels[0].giving_way for s in states)


def _tacks(states: list[TrafficState], wind_from_rad: float) -> int:
    sides = [math.remainder(s.vessels[0].course_rad - wind_from_rad, 2 * math.pi) >= 0 for s in states]
    return sum(1 for a, b in itertools.pairwise(sides) if a != b)


def test_a_sailing_vessel_beats_to_a_waypoint_dead_upwind():
    spec = sailing(waypoints_xy_m=((0.0, 200.0),))
    states = run(start(spec), 900.0)
    reached = next(i for i, s in enumerate(states) if s.vessels[0].leg == 1)
    assert _tacks(states[: reached + 1], math.pi / 2) >= 2
    upwind, _ = vmg_angles_rad(POLAR, 5.0)
    assert math.radians(30.0) < upwind < math.radians(55.0)
    # Beating, it sails the best-VMG angle (never closer to the wind, but in the tacks).
    for state in states[:reached]:
        twa = abs(math.remainder(state.vessels[0].course_rad - math.pi / 2, 2 * math.pi))
        assert twa >= upwind - 1e-9 or state.vessels[0].speed_m_s < 1.2
    assert reached * DT < 800.0


def test_a_sailing_vessel_holds_its_polar_speed_on_a_reach():
    for wind_speed, twa_deg in ((5.0, 90.0), (4.3, 110.0), (7.5, 60.0)):
        wind = (0.0, -wind_speed)
        course = math.pi / 2 + math.radians(twa_deg)  # from the north (ENU 90 deg), twa_deg off it
        states = run(start(sailing(course_rad=course), wind=wind), 60.0, wind=wind)
        expected = POLAR.boat_speed_m_s(twa_rad=math.radians(twa_deg), tws_m_s=wind_speed)
        final = states[-1].vessels[0]
        assert final.speed_m_s == pytest.approx(expected, rel=1e-9)
        assert final.course_rad == pytest.approx(math.remainder(course, 2 * math.pi), abs=1e-12)


def test_a_sailing_vessel_with_a_course_into_the_wind_sails_close_hauled_slowed_in_its_tack():
    upwind, _ = vmg_angles_rad(POLAR, 5.0)
    states = run(start(sailing(course_rad=math.pi / 2 + 0.1)), 60.0)
    final = states[-1].vessels[0]
    assert math.remainder(final.course_rad - math.pi / 2, 2 * math.pi) == pytest.approx(upwind)
    assert final.speed_m_s == pytest.approx(POLAR.boat_speed_m_s(twa_rad=upwind, tws_m_s=5.0), rel=1e-6)
    # Tacking through the wind, it loses its way: the target speed in the no-go zone is 0.
    states = run(start(sailing(waypoints_xy_m=((-300.0, 300.0),), course_rad=math.radians(50.0))), 20.0)
    speeds = [s.vessels[0].speed_m_s for s in states]
    assert min(speeds) < 0.7 * speeds[0]
    rates = np.abs(np.diff(np.unwrap([s.vessels[0].course_rad for s in states]))) / DT
    assert rates.max() <= math.radians(10.0) + 1e-9


# -- reports --------------------------------------------------------------------------------------------------


def reports_over(traffic: TrafficState, seconds: float, uniforms=None) -> tuple[TrafficState, list]:
    """(traffic, [(t, index, report)]) of `seconds` of 0.1 s frames, the vessels moving."""
    heard: list[tuple[float, int, AisReport]] = []
    for step in range(int(round(seconds / DT))):
        t = round(step * DT, 9)
        draws = np.ones(len(traffic.specs)) if uniforms is None else uniforms(step)
        traffic, due = due_reports(traffic, t_s=t, frame=HOME, uniforms=draws)
        heard.extend((t, index, report) for index, report in due)
        traffic = advance_traffic(
            traffic,
            dt_s=DT,
            wind_xy_m_s=FROM_NORTH,
            own_xy_m=FAR,
            own_velocity_xy_m_s=(0.0, 0.0),
            own_length_m=1.0,
            polar=POLAR,
        )
    return traffic, heard


def test_reports_come_at_their_classes_intervals_from_spread_offsets():
    a = power(mmsi=211000001, ais_class=AisClass.A, speed_m_s=5.0)
    b = power(mmsi=211000002, ais_class=AisClass.B, speed_m_s=5.0, start_xy_m=(0.0, 50.0))
    assert report_interval_s(AisClass.A, 5.0) == 10.0 and 5.0 / KNOT_M_S <= 14.0
    _, heard = reports_over(start(a, b), 200.0)
    for index, interval in ((0, 10.0), (1, 30.0)):
        times = np.array([t for t, i, _ in heard if i == index])
        assert times[0] == 0.0  # heard in the first frame: the receiver was on before the run
        assert 0.0 < times[1] <= interval  # then at the vessel's own phase
        assert np.allclose(np.diff(times[1:]), interval, atol=DT + 1e-9), np.diff(times)
        assert abs((times[-1] - times[1]) / (len(times) - 2) - interval) < DT / 2  # no drift
    seconds = {i: [t for t, j, _ in heard if j == i][1] for i in (0, 1)}
    assert len(set(seconds.values())) == 2  # their phases differ: not on the same frames


def test_a_turning_class_a_vessel_reports_faster():
    turning = power(course_rad=0.0, waypoints_xy_m=((-2000.0, 0.0),))
    _, heard = reports_over(start(turning), 40.0)
    times = [t for t, _, _ in heard][1:]  # after the first frame's report, at the vessel's phase
    assert min(np.diff(times)) == pytest.approx(10.0 / 3.0, abs=DT + 1e-9)


def test_the_loss_fraction_is_ais_loss():
    specs = [power(mmsi=211000100 + i, speed_m_s=5.0, ais_loss=0.3, start_xy_m=(0.0, 50.0 * i)) for i in range(100)]
    rng = np.random.default_rng(5)
    traffic, heard = reports_over(start(*specs), 200.0, uniforms=lambda step: rng.random(len(specs)))
    sent = sum(v.reports for v in traffic.vessels)
    lost = sum(v.lost for v in traffic.vessels)
    assert sent >= 1900 and sent - lost == len(heard)
    bound = 4.0 * math.sqrt(0.3 * 0.7 / sent)
    assert abs(lost / sent - 0.3) < bound
    # Lost or heard, the schedule moves on: each vessel still reports every 10 s.
    assert all(abs(v.reports - 20) <= 1 for v in traffic.vessels)


def test_the_same_inputs_give_the_same_traffic():
    specs = (
        power(follows_rules=True, start_xy_m=(-400.0, 80.0)),
        sailing(waypoints_xy_m=((0.0, 200.0), (100.0, 0.0))),
    )
    first = run(start(*specs), 120.0, own_xy=CROSSING_OWN_XY, own_v=CROSSING_OWN_V)
    second = run(start(*specs), 120.0, own_xy=CROSSING_OWN_XY, own_v=CROSSING_OWN_V)
    assert first == second
    rng1, rng2 = np.random.default_rng((3, 26)), np.random.default_rng((3, 26))
    one = reports_over(start(*specs), 100.0, uniforms=lambda s: rng1.random(2))
    two = reports_over(start(*specs), 100.0, uniforms=lambda s: rng2.random(2))
    assert one == two


def test_a_report_survives_the_mavlink_round_trip_to_2_cm():
    spec = sailing(
        mmsi=244123456,
        name="SEA DOG",
        course_rad=math.radians(170.0),
        start_xy_m=(1234.5, -987.6),
        length_m=10.0,
        beam_m=4.0,
    )
    traffic = run(start(spec), 5.0)[-1]
    traffic = with_vessels(traffic, last_report_s=-1e3)  # due now
    _, ((index, report),) = due_reports(traffic, t_s=5.0, frame=HOME, uniforms=np.ones(1))
    vessel = traffic.vessels[index]
    assert report.navigational_status == 8 and report.ship_type == 36 and report.name == "SEA DOG"
    assert report.cog_ned_rad == pytest.approx(math.radians(360.0 - 80.0))  # CCW 170 from East: compass 280
    link = new_link(system_id=1, component_id=1)
    message = link.decode(bytearray(pack(link, encode_ais_vessel(link, report))))
    decoded = decode_ais_vessel(message)
    assert isinstance(decoded, AisReport), decoded
    east, north, _ = HOME.to_local(decoded.lat_deg, decoded.lon_deg, 0.0)
    assert math.hypot(east - vessel.x_m, north - vessel.y_m) < 0.02
    assert decoded.sog_m_s == pytest.approx(vessel.speed_m_s, abs=0.005)
    assert (decoded.mmsi, decoded.kind, decoded.length_m, decoded.beam_m) == (244123456, VesselKind.SAILING, 10.0, 4.0)
    with pytest.raises(ValueError, match="one uniform draw a vessel"):
        due_reports(traffic, t_s=5.0, frame=HOME, uniforms=np.ones(2))


# -- the sitl process -----------------------------------------------------------------------------------------

TRAFFIC_FILE = """
[[vessels]]
mmsi = 211000001
kind = "power"
name = "FERRY"
length_m = 30.0
ais_class = "A"
x_m = 200.0
y_m = 100.0
course_deg = 180.0
speed_m_s = 5.0

[[vessels]]
mmsi = 211000002
kind = "power"
name = "LAUNCH"
length_m = 8.0
ais_class = "B"
x_m = -150.0
y_m = 300.0
course_deg = -90.0
speed_m_s = 5.0
"""


@pytest.mark.e2e
def test_sitl_reports_its_traffic_as_ais_vessel_and_aivdm(tmp_path):
    from sitl_harness import RawClient, running_sitl

    path = tmp_path / "traffic.toml"
    path.write_text(TRAFFIC_FILE)
    nmea = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    nmea.bind(("127.0.0.1", 0))
    nmea.settimeout(0.0)
    began = time.monotonic()
    try:
        port = nmea.getsockname()[1]
        args = ("--traffic", str(path), "--aivdm-out", f"127.0.0.1:{port}", "--lockstep", "--seed", "3")
        with running_sitl(*args, "--noise", "0", "--duration", "62", truth=False) as sitl:
            client = RawClient(sitl.address)
            try:
                client.hello()
                frames = client.lockstep(600, lambda t, m: (0.0, 0.5))
            finally:
                client.close()
            time.sleep(0.2)
            datagrams = []
            while True:
                try:
                    datagrams.append(nmea.recv(65535))
                except BlockingIOError:
                    break
        stderr = sitl.stderr()
    finally:
        nmea.close()
    assert time.monotonic() - began < 15.0
    ais: dict[int, list[tuple[float, mavlink.MAVLink_message]]] = {}
    for _, messages in frames:
        attitude = [m for m in messages if m.get_type() == "ATTITUDE"]
        kinds = [m.get_type() for m in messages]
        assert kinds[-1] == "ATTITUDE"  # the AIS_VESSEL come before the frame's closing ATTITUDE
        t = attitude[-1].time_boot_ms / 1000.0
        for message in messages:
            if message.get_type() == "AIS_VESSEL":
                ais.setdefault(message.MMSI, []).append((t, message))
    assert set(ais) == {211000001, 211000002}
    for mmsi, interval in ((211000001, 10.0), (211000002, 30.0)):
        times = np.array([t for t, _ in ais[mmsi]])
        assert len(times) >= (5 if interval == 10.0 else 1)
        assert times[0] == 0.0  # heard in the first frame (the receiver was on before the run)
        assert np.allclose(np.diff(times[1:]), interval, atol=0.1 + 1e-6), times  # then at its own phase
    ferry = decode_ais_vessel(ais[211000001][0][1])
    assert isinstance(ferry, AisReport) and ferry.name == "FERRY" and ferry.length_m == 30.0
    reader = AivdmReader()
    heard = [report for datagram in datagrams for report in reader.read(datagram)]
    assert not reader.rejected, reader.rejected
    assert {r.mmsi for r in heard} == {211000001, 211000002}
    assert len(heard) == sum(len(v) for v in ais.values())
    # In the order sent, vessel by vessel (sorting by position would pair a rounded latitude with another report
    # of a vessel sailing along a parallel: its latitude the same to 1e-6).
    for mmsi, sent in ais.items():
        nmea_positions = [(r.lat_deg, r.lon_deg) for r in heard if r.mmsi == mmsi]
        for (_, m), (lat, lon) in zip(sent, nmea_positions, strict=True):
            assert abs(m.lat * 1e-7 - lat) < 1e-5 and abs(m.lon * 1e-7 - lon) < 1e-5
    # The static data came with the first report, so every position is a whole report.
    assert all(r.ship_type == 70 and r.length_m is not None for r in heard)
    assert "ais" in stderr.lower()


# -- sitl's options and shell, in process -----------------------------------------------------------------


def test_a_bad_traffic_file_is_refused_with_exit_code_2_naming_the_key(capsys, tmp_path):
    from sitl.run_cli import run_simulator

    path = tmp_path / "bad.toml"
    path.write_text("[[vessels]]\nmmsi = 211000001\nkind = 'power'\nlength_m = 10\nx_m = 0\ny_m = 0\ncourse_deg = 0\n")
    assert run_simulator(["--port", "0", "--traffic", str(path)]) == 2
    assert f"sitl: {path}: vessels[0].speed_m_s: required for a power vessel" in capsys.readouterr().err
    assert run_simulator(["--port", "0", "--traffic", str(tmp_path / "missing.toml")]) == 2
    assert "cannot read the traffic file" in capsys.readouterr().err
    assert run_simulator(["--port", "0", "--traffic-truth", str(tmp_path / "no" / "t.csv")]) == 2
    assert "cannot write the traffic truth" in capsys.readouterr().err
    for bad in ("70000", "localhost:0", "nowhere.invalid:10110", "1.2.3.4:"):
        with pytest.raises(SystemExit) as caught:
            run_simulator(["--port", "0", "--aivdm-out", bad])
        assert caught.value.code == 2
    from sitl.run_cli import parse_aivdm_out

    assert parse_aivdm_out("10110") == ("127.0.0.1", 10110)
    assert parse_aivdm_out("localhost:10110") == ("127.0.0.1", 10110)


def _simulate(config, frames: int, io) -> list[bytes]:
    """frames of the Simulator's shell without its sockets' peer: each frame's bytes, the world stepped."""
    from sitl.server import Simulator

    simulator = Simulator(config, status_stream=io)
    try:
        sent = []
        for _ in range(frames):
            sent.append(simulator._frame_bytes())
            simulator._send_truth()
            simulator._step_world()
        return sent
    finally:
        simulator.close()


def test_the_shell_sends_heard_reports_counts_losses_and_logs_the_vessels_truth(tmp_path):
    import io

    from sitl.server import SimConfig, Simulator

    (path := tmp_path / "traffic.toml").write_text(
        TRAFFIC_FILE.replace("speed_m_s = 5.0\n", "speed_m_s = 5.0\nais_loss = 0.5\n")
    )
    specs = load_traffic_file(path)
    truth = tmp_path / "traffic.csv"
    config = SimConfig(port=0, seed=4, traffic=specs, traffic_truth=truth, sensors=SimConfig().sensors.scaled(0.0))
    status = io.StringIO()
    simulator = Simulator(config, status_stream=status)
    parser = new_link(system_id=255, component_id=0)
    ais: list[mavlink.MAVLink_message] = []
    try:
        for _ in range(1200):
            frame = simulator._frame_bytes()
            simulator._send_truth()
            ais.extend(m for m in parser.parse_buffer(frame) or [] if m.get_type() == "AIS_VESSEL")
            simulator._step_world()
        counters = simulator.counters
        simulator._status(final=True)
    finally:
        simulator.close()
    assert counters.ais_sent == len(ais) and counters.ais_lost > 0
    assert f"ais {counters.ais_sent} sent, {counters.ais_lost} lost" in status.getvalue()
    rows = truth.read_text().splitlines()
    assert rows[0] == "t_s,mmsi,x_m,y_m,course_rad,speed_m_s,giving_way"
    assert len(rows) == 1 + 2 * 1200
    t, mmsi, x, y, course, speed, giving = rows[-2].split(",")
    assert (float(t), int(mmsi), int(giving)) == (pytest.approx(119.9), 211000001, 0)
    assert (abs(float(course)), float(speed)) == (pytest.approx(math.pi), 5.0)
    assert (float(x), float(y)) == pytest.approx((200.0 - 5.0 * 119.9, 100.0), abs=1e-6)  # west at 5 m/s
    # The same seed, the same reports and losses; the sensors' draws untouched by the traffic's.
    quiet = SimConfig(port=0, seed=4, sensors=SimConfig().sensors.scaled(0.0))
    busy = dataclasses.replace(quiet, traffic=specs)
    with_traffic = [_without_ais(f) for f in _simulate(busy, 50, io.StringIO())]
    assert with_traffic == [_without_ais(f) for f in _simulate(quiet, 50, io.StringIO())]


def _without_ais(frame: bytes) -> bytes:
    """The frame's bytes less its AIS_VESSEL messages (their sequence numbers aside: compared by payload)."""
    link = new_link(system_id=255, component_id=0)
    messages = link.parse_buffer(frame) or []
    return b"".join(m.get_payload() for m in messages if m.get_type() != "AIS_VESSEL")
