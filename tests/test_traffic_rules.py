"""The vehicle's side of other vessels: tracking AIS reports (autopilot.traffic), the rules of the road
(autopilot.colregs), planning round a moving vessel (autopilot.planner) and the safety layer's check
(autopilot.traffic_guard)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from autopilot.colregs import OwnShip, Role, classify, held_course, movers_for_plan, update_encounters
from autopilot.params import VehicleParams
from autopilot.planner import build_planner
from autopilot.planner.problem import MovingObstacle, PlanRequest, mover_clearances, mover_table
from autopilot.polar import reference_polar
from autopilot.safety import Motion, SafetyLimits
from autopilot.traffic import MAX_TARGETS, Target, Traffic, age_out, closest_approach, take_reports
from autopilot.traffic_guard import check_traffic
from sailcommon.ais import AisReport, VesselKind
from sailcommon.frames import LocalFrame

ORIGIN = LocalFrame(47.6, -122.3, 0.0)
VEHICLE = VehicleParams()
WIND_FROM_WEST = math.pi  # ENU: the wind comes from the west (blows east)


def report_at(
    east_m: float,
    north_m: float,
    *,
    mmsi: int = 235000001,
    cog_deg: float = 270.0,
    sog: float = 2.0,
    ship_type: int = 70,
    status: int = 0,
    age_s: float = 0.0,
) -> AisReport:
    lat, lon, _ = ORIGIN.to_geodetic(east_m, north_m, 0.0)
    return AisReport(
        mmsi=mmsi,
        lat_deg=lat,
        lon_deg=lon,
        cog_ned_rad=math.radians(cog_deg),
        sog_m_s=sog,
        heading_ned_rad=math.radians(cog_deg),
        ship_type=ship_type,
        navigational_status=status,
        length_m=10.0,
        beam_m=3.0,
        age_s=age_s,
    )


def tracked(*reports: AisReport | str, t_s: float = 0.0, traffic: Traffic = Traffic()) -> Traffic:
    return take_reports(traffic, reports, t_s=t_s, origin=ORIGIN, own_xy_m=(0.0, 0.0), range_m=5000.0)


def target(
    x: float,
    y: float,
    vx: float,
    vy: float,
    *,
    kind: VesselKind = VesselKind.POWER,
    heading: float | None = None,
    mmsi: int = 235000001,
) -> Target:
    return Target(
        mmsi=mmsi,
        kind=kind,
        length_m=10.0,
        name="",
        heard_s=0.0,
        xy_m=(x, y),
        velocity_xy_m_s=(vx, vy),
        heading_rad=heading if heading is not None else math.atan2(vy, vx),
    )


# --- tracking ----------------------------------------------------------------------------------------------


def test_report_becomes_a_track_in_local_metres_and_is_dead_reckoned() -> None:
    traffic = tracked(report_at(300.0, 100.0, cog_deg=270.0, sog=2.0))
    (t,) = traffic.targets
    assert t.xy_m == pytest.approx((300.0, 100.0), abs=0.01)
    assert t.velocity_xy_m_s == pytest.approx((-2.0, 0.0), abs=1e-9)  # 270 compass = west
    assert t.position_at(10.0) == pytest.approx((280.0, 100.0), abs=0.01)
    assert t.kind == VesselKind.POWER


def test_report_age_moves_the_track_back_in_time() -> None:
    (t,) = tracked(report_at(300.0, 100.0, age_s=5.0), t_s=20.0).targets
    assert t.heard_s == 15.0


def test_impossible_reports_are_counted_and_ignored() -> None:
    first = tracked(report_at(300.0, 100.0))
    jumped = tracked(report_at(50_000.0, 100.0), t_s=1.0, traffic=first)
    assert jumped.targets == first.targets and "jump" in dict(jumped.refused).popitem()[0]
    bad = dataclasses.replace(report_at(0.0, 0.0), mmsi=12)
    counted = tracked(bad, "speed over ground flagged above 52 m/s", traffic=jumped)
    assert counted.refused_total() == 3 and len(counted.targets) == 1


def test_no_own_position_no_tracks() -> None:
    traffic = take_reports(Traffic(), [report_at(0.0, 0.0)], t_s=0.0, origin=None, own_xy_m=(0, 0), range_m=1e4)
    assert not traffic.targets and traffic.refused_total() == 1


def test_out_of_range_is_not_tracked() -> None:
    traffic = take_reports(Traffic(), [report_at(9000.0, 0.0)], t_s=0.0, origin=ORIGIN, own_xy_m=(0, 0), range_m=5000.0)
    assert not traffic.targets and traffic.refused_total() == 0


def test_age_out() -> None:
    traffic = tracked(report_at(300.0, 100.0))
    kept, dropped = age_out(traffic, t_s=75.0, timeout_s=75.0)
    assert kept.targets and not dropped
    kept, dropped = age_out(traffic, t_s=75.1, timeout_s=75.0)
    assert not kept.targets and len(dropped) == 1


def test_a_flood_of_vessels_keeps_the_nearest() -> None:
    reports = [report_at(10.0 * i + 10.0, 0.0, mmsi=235000000 + i) for i in range(3 * MAX_TARGETS)]
    traffic = tracked(*reports)
    assert len(traffic.targets) == MAX_TARGETS
    assert max(t.xy_m[0] for t in traffic.targets) == pytest.approx(10.0 * MAX_TARGETS, abs=0.1)


def test_static_data_kept_when_a_position_report_has_none() -> None:
    first = tracked(report_at(300.0, 0.0, ship_type=36, status=8))
    bare = dataclasses.replace(report_at(298.0, 0.0), ship_type=0, navigational_status=15, length_m=None)
    (t,) = tracked(bare, t_s=1.0, traffic=first).targets
    assert t.kind == VesselKind.SAILING and t.length_m == 10.0 and t.reports == 2


# --- the rules ---------------------------------------------------------------------------------------------


def own(heading_deg: float = 90.0, speed: float = 1.0) -> OwnShip:
    heading = math.radians(heading_deg)
    return OwnShip(
        xy_m=(0.0, 0.0),
        velocity_xy_m_s=(speed * math.cos(heading), speed * math.sin(heading)),
        heading_rad=heading,
        wind_from_rad=WIND_FROM_WEST,
        course_rad=heading,
    )


@pytest.mark.parametrize(
    ("own_heading_deg", "other", "role", "rule"),
    [
        # wind from the west. Heading north (90 ENU): the wind comes over the port side: port tack.
        (
            90.0,
            target(100.0, 100.0, 0.0, -1.0, kind=VesselKind.SAILING),
            Role.GIVE_WAY,
            "12(a)(i)",
        ),  # it: south, wind on its starboard
        (-90.0, target(100.0, -100.0, 0.0, 1.0, kind=VesselKind.SAILING), Role.STAND_ON, "12(a)(i)"),  # we: starboard
        # same tack (both port, heading north): it is to the west (upwind) of us: we are to leeward
        (90.0, target(-60.0, 100.0, 0.45, 1.2, kind=VesselKind.SAILING), Role.STAND_ON, "12(a)(ii)"),
        (
            90.0,
            target(60.0, 100.0, 0.45, 1.2, kind=VesselKind.SAILING, heading=math.radians(80)),
            Role.GIVE_WAY,
            "12(a)(ii)",
        ),
        (90.0, target(0.0, -80.0, 0.0, 3.0), Role.STAND_ON, "13"),  # power coming up astern, faster
        (90.0, target(0.0, 80.0, 0.0, 0.3, kind=VesselKind.SAILING), Role.GIVE_WAY, "13"),  # we overtake
        (90.0, target(0.0, 300.0, 0.0, -3.0), Role.STAND_ON, "18(a)(iv)"),  # power head-on
        (90.0, target(300.0, 100.0, -3.0, 0.0, kind=VesselKind.UNKNOWN), Role.GIVE_WAY, "7"),
    ],
)
def test_classify(own_heading_deg: float, other: Target, role: Role, rule: str) -> None:
    assert classify(own(own_heading_deg), other, t_s=0.0)[:2] == (role, rule)


def test_encounter_begins_latches_acts_and_ends() -> None:
    # a power vessel from the east, crossing our bow on a collision course: we stand on (rule 18)
    crossing = target(120.0, 120.0, -1.0, 0.0)
    traffic = Traffic((crossing,))
    encounters, events = update_encounters((), traffic, own(), t_s=0.0, vehicle=VEHICLE)
    (e,) = encounters
    assert e.role == Role.STAND_ON and not e.acting and e.held_course_rad == pytest.approx(math.pi / 2)
    assert "18(a)(iv)" in events[0][1] and "235000001" in events[0][1]
    assert held_course(encounters) == pytest.approx(math.pi / 2)
    assert not movers_for_plan(encounters, traffic, own(), t_s=0.0, vehicle=VEHICLE)  # stood on: not planned round
    # 90 s later it has not given way: TCPA 30 s, CPA 0 -> act
    later = own()
    moved = dataclasses.replace(later, xy_m=(0.0, 90.0))
    encounters, events = update_encounters(encounters, traffic, moved, t_s=90.0, vehicle=VEHICLE)
    assert encounters[0].acting and "17(a)(ii)" in events[0][1]
    assert held_course(encounters) is None
    (mover,) = movers_for_plan(encounters, traffic, moved, t_s=90.0, vehicle=VEHICLE)
    assert mover.radius_m == pytest.approx(
        VEHICLE.ais_pass_m + VEHICLE.ais_grow_m_s * 90.0
    )  # acting: the pass it wants
    # past and opening: ended
    gone = Traffic((dataclasses.replace(crossing, xy_m=(-400.0, 120.0)),))
    encounters, events = update_encounters(encounters, gone, moved, t_s=91.0, vehicle=VEHICLE)
    assert not encounters and "clear of" in events[0][1]


def test_give_way_mover_has_the_bow_zone() -> None:
    other = target(50.0, 100.0, -0.5, -0.5, kind=VesselKind.SAILING)  # starboard tack, CPA 16 m in 70 s
    encounters, _ = update_encounters((), Traffic((other,)), own(), t_s=0.0, vehicle=VEHICLE)
    assert encounters[0].role == Role.GIVE_WAY
    (mover,) = movers_for_plan(encounters, Traffic((other,)), own(), t_s=0.0, vehicle=VEHICLE)
    assert mover.radius_m == VEHICLE.ais_pass_m and mover.ahead_m == pytest.approx(VEHICLE.ais_ahead_s * math.sqrt(0.5))
    (guard,) = movers_for_plan(encounters, Traffic((other,)), own(), t_s=0.0, vehicle=VEHICLE, close_only=True)
    assert guard.radius_m == VEHICLE.ais_close_m and guard.ahead_m == 0.0


# --- planning round a vessel -------------------------------------------------------------------------------


def test_mover_clearance_is_exact_against_dense_sampling() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        t = np.arange(11) * 3.0
        path = np.cumsum(rng.normal(0.0, 3.0, (11, 2)), axis=0)
        m = MovingObstacle(
            mmsi=1,
            x_m=rng.normal(0, 20),
            y_m=rng.normal(0, 20),
            vx_m_s=rng.normal(0, 2),
            vy_m_s=rng.normal(0, 2),
            radius_m=4.0,
            growth_m_s=0.0,
            ahead_m=rng.uniform(0, 30),
        )
        exact = mover_clearances(path, t, mover_table((m,)))[0]
        fine_t = np.linspace(0.0, 30.0, 30001)
        own_xy = np.stack([np.interp(fine_t, t, path[:, 0]), np.interp(fine_t, t, path[:, 1])], axis=1)
        centre = np.stack([m.x_m + m.vx_m_s * fine_t, m.y_m + m.vy_m_s * fine_t], axis=1)
        speed = math.hypot(m.vx_m_s, m.vy_m_s)
        ahead = np.array([m.vx_m_s, m.vy_m_s]) / speed * m.ahead_m
        relative = own_xy - centre
        s = np.clip(relative @ ahead / max(ahead @ ahead, 1e-12), 0.0, 1.0)
        sampled = np.min(np.hypot(*(relative - s[:, None] * ahead).T)) - 4.0
        assert exact == pytest.approx(sampled, abs=0.02)


@pytest.fixture(scope="module")
def planner():
    return build_planner(2, reference_polar())


def request(**changes) -> PlanRequest:
    base = dict(
        x_m=0.0,
        y_m=0.0,
        yaw_rad=math.pi / 2,
        surge_m_s=1.0,
        sway_m_s=0.0,
        wind_xy_m_s=(5.0, 0.0),
        goal_xy_m=(0.0, 300.0),
        no_go_rad=math.radians(40),
    )
    base.update(changes)
    return PlanRequest(**base)


def test_plan_passes_astern_of_a_vessel_crossing_from_starboard(planner) -> None:
    # heading north on a beam reach; a vessel from the east heading west meets us at (0, 60) at t = 60 s
    vessel = MovingObstacle(
        mmsi=1, x_m=120.0, y_m=60.0, vx_m_s=-2.0, vy_m_s=0.0, radius_m=30.0, growth_m_s=0.1, ahead_m=60.0
    )
    plain = planner.plan(request())
    assert mover_clearances(plain.xy_m, plain.t_s, mover_table((vessel,)))[0] < 0.0  # straight on: a collision
    plan = planner.plan(request(movers=(vessel,)))
    assert plan.success
    assert mover_clearances(plan.xy_m, plan.t_s, mover_table((vessel,)))[0] >= 0.0
    # astern: where the plan crosses the vessel's track (y = 60), the vessel is already west of it
    beyond = plan.xy_m[:, 1] >= 60.0
    assert np.all(plan.xy_m[beyond, 0] > 120.0 - 2.0 * plan.t_s[beyond])
    # a substantial change at once, to starboard: toward the vessel's stern
    assert math.degrees(math.pi / 2 - plan.course_rad[0]) >= 20.0


def test_plan_refuses_non_finite_movers(planner) -> None:
    vessel = MovingObstacle(mmsi=1, x_m=math.nan, y_m=60.0, vx_m_s=-2.0, vy_m_s=0.0, radius_m=30.0)
    plan = planner.plan(request(movers=(vessel,)))
    assert not plan.success and "movers" in plan.status


def test_fifty_vessels_still_plan(planner) -> None:
    rng = np.random.default_rng(7)
    movers = tuple(
        MovingObstacle(
            mmsi=i,
            x_m=float(rng.uniform(-800, 800)),
            y_m=float(rng.uniform(-800, 800)),
            vx_m_s=float(rng.normal(0, 2)),
            vy_m_s=float(rng.normal(0, 2)),
            radius_m=25.0,
            growth_m_s=0.2,
        )
        for i in range(50)
    )
    plan = planner.plan(request(movers=movers[: VEHICLE.ais_max_plan]))
    assert np.all(np.isfinite(plan.xy_m))


# --- the safety layer against vessels ----------------------------------------------------------------------


def test_guard_steers_off_a_vessel_and_leaves_a_clear_course() -> None:
    motion = Motion(position_xy_m=(0.0, 0.0), heading_rad=math.pi / 2, speed_m_s=1.0, leeway_rad=0.0)
    limits = SafetyLimits(margin_m=25.0, horizon_s=15.0)
    head_on = MovingObstacle(mmsi=9, x_m=0.0, y_m=60.0, vx_m_s=0.0, vy_m_s=-3.0, radius_m=25.0)
    verdict = check_traffic(
        motion=motion,
        course_rad=math.pi / 2,
        movers=(head_on,),
        wind_from_rad=WIND_FROM_WEST,
        no_go_rad=math.radians(40),
        limits=limits,
    )
    assert verdict.changed and verdict.mmsi == 9
    assert abs(math.remainder(verdict.course_rad - math.pi / 2, 2 * math.pi)) >= math.radians(5)
    far = dataclasses.replace(head_on, y_m=600.0)
    assert not check_traffic(
        motion=motion,
        course_rad=math.pi / 2,
        movers=(far,),
        wind_from_rad=WIND_FROM_WEST,
        no_go_rad=math.radians(40),
        limits=limits,
    ).changed


def test_closest_approach_of_a_track() -> None:
    rng, cpa, tcpa = closest_approach(
        target(1000.0, 0.0, -4.0, 0.0), t_s=0.0, own_xy_m=(0, 0), own_velocity_xy_m_s=(1.0, 0.0)
    )
    assert (rng, cpa, tcpa) == pytest.approx((1000.0, 0.0, 200.0))
