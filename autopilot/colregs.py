"""The rules of the road as the vehicle applies them (pure): who gives way, and what each vessel is to a plan.

The vehicle is a sailing vessel. An encounter begins when a tracked vessel's closest approach on steady
courses is nearer than AIS_CPA_M within AIS_TCPA_S (a risk of collision, COLREG rule 7), and the vehicle's
part in it is decided then and kept until the vessels are past and opening (or the vessel is lost):

- a vessel coming up from more than 22.5 deg abaft the vehicle's beam, faster, is overtaking it: it keeps
  clear and the vehicle stands on (rule 13); the vehicle overtaking a vessel so keeps clear of it (13, which
  comes before rules 12 and 18);
- a power-driven vessel keeps clear of a sailing one (18(a)(iv)): the vehicle stands on;
- between sailing vessels (12): on opposite tacks the one on the port tack keeps clear (12(a)(i)); on the same
  tack the one to windward (12(a)(ii)); when the other's tack cannot be told (no heading, barely moving), the
  vehicle keeps clear (12(a)(iii));
- a vessel of unknown kind (no static data heard) is kept clear of.

Giving way (rules 8, 12-16), the vehicle's plans keep AIS_PASS_M from the vessel and from AIS_AHEAD_S of its
track ahead of it, so a path across its bow is not clear: the plan makes a substantial change of course
early and passes astern. Standing on (17), the vehicle holds the course it had when the encounter began,
and plans nothing round the vessel, until the closest approach predicted is nearer than AIS_CLOSE_M within
AIS_STANDON_S (or with the vessel nearer than AIS_STANDON_M: a slow approach gives little time): then the
other's action is not enough, and the vehicle acts (17(a)(ii), (b)), planning round it with AIS_PASS_M. Every
other vessel in range is kept AIS_CLOSE_M off.
"""

from __future__ import annotations

import dataclasses
import enum
import math

from autopilot.params import VehicleParams
from autopilot.planner.problem import MovingObstacle
from autopilot.traffic import Target, Traffic, closest_approach
from sailcommon.ais import VesselKind
from sailcommon.manoeuvres import wind_side

__all__ = ["Role", "Encounter", "OwnShip", "classify", "update_encounters", "movers_for_plan", "held_course"]

ABAFT_BEAM_RAD = math.radians(112.5)
"""more than 22.5 deg abaft the beam (rule 13(b))"""
STILL_M_S = 0.3
"""a vessel slower than this with no heading reported: its tack cannot be told"""


class Role(enum.Enum):
    GIVE_WAY = "give way"
    STAND_ON = "stand on"


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class OwnShip:
    xy_m: tuple[float, float]
    velocity_xy_m_s: tuple[float, float]
    heading_rad: float
    """ENU"""
    wind_from_rad: float | None
    """ENU, where the true wind comes from (None: no estimate yet)"""
    course_rad: float | None = None
    """the course commanded now (None: none)"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Encounter:
    mmsi: int
    role: Role
    rule: str
    why: str
    started_s: float
    held_course_rad: float | None = None
    """standing on: the course held (the one commanded when the encounter began)"""
    acting: bool = False
    """standing on: the other's action is not enough, and the vehicle acts"""


def classify(own: OwnShip, target: Target, *, t_s: float) -> tuple[Role, str, str]:
    """(the vehicle's part, the rule, why in words) toward a vessel it has a risk of collision with."""
    x, y = target.position_at(t_s)
    dx, dy = x - own.xy_m[0], y - own.xy_m[1]
    own_speed = math.hypot(*own.velocity_xy_m_s)
    target_speed = math.hypot(*target.velocity_xy_m_s)
    target_heading = target.heading_rad
    if target_heading is None and target_speed >= STILL_M_S:
        target_heading = math.atan2(target.velocity_xy_m_s[1], target.velocity_xy_m_s[0])
    # Rule 13 first: it applies "notwithstanding anything contained in the Rules of Part B, Sections I and II".
    if abs(math.remainder(math.atan2(dy, dx) - own.heading_rad, 2 * math.pi)) > ABAFT_BEAM_RAD and (
        target_speed > own_speed
    ):
        return Role.STAND_ON, "13", "it is overtaking us"
    if (
        target_heading is not None
        and own_speed > target_speed
        and abs(math.remainder(math.atan2(-dy, -dx) - target_heading, 2 * math.pi)) > ABAFT_BEAM_RAD
    ):
        return Role.GIVE_WAY, "13", "we are overtaking it"
    if target.kind == VesselKind.POWER:
        return Role.STAND_ON, "18(a)(iv)", "a power-driven vessel keeps clear of a sailing one"
    if target.kind == VesselKind.UNKNOWN:
        return Role.GIVE_WAY, "7", "of unknown kind (no static data heard): kept clear of"
    if own.wind_from_rad is None:
        return Role.GIVE_WAY, "12(a)(iii)", "no wind estimate: our tack cannot be told"
    own_starboard = _starboard_tack(own.heading_rad, own.wind_from_rad)
    if target_heading is None:
        if own_starboard:
            return Role.GIVE_WAY, "12(a)(iii)", "its tack cannot be told (kept clear of)"
        return Role.GIVE_WAY, "12(a)(iii)", "we are on port tack and its tack cannot be told"
    other_starboard = _starboard_tack(target_heading, own.wind_from_rad)
    if own_starboard != other_starboard:
        if own_starboard:
            return Role.STAND_ON, "12(a)(i)", "we are on starboard tack, it is on port"
        return Role.GIVE_WAY, "12(a)(i)", "we are on port tack, it is on starboard"
    tack = "starboard" if own_starboard else "port"
    upwind = dx * math.cos(own.wind_from_rad) + dy * math.sin(own.wind_from_rad)
    if upwind > 0.0:
        return Role.STAND_ON, "12(a)(ii)", f"both on {tack} tack, we are to leeward"
    return Role.GIVE_WAY, "12(a)(ii)", f"both on {tack} tack, we are to windward"


def _starboard_tack(heading_rad: float, wind_from_rad: float) -> bool:
    """The wind comes over the starboard side: the heading lies counter-clockwise of where it comes from."""
    return wind_side(heading_rad, wind_from_rad) > 0


def update_encounters(
    encounters: tuple[Encounter, ...], traffic: Traffic, own: OwnShip, *, t_s: float, vehicle: VehicleParams
) -> tuple[tuple[Encounter, ...], list[tuple[int, str]]]:
    """(the encounters after this frame, (severity, text) events): begun, acted on, ended."""
    from sailcommon.mavlink_setup import mavlink as M

    events: list[tuple[int, str]] = []
    risk_m = vehicle.ais_cpa_m
    by_mmsi = {e.mmsi: e for e in encounters}
    kept: list[Encounter] = []
    for target in traffic.targets:
        range_m, cpa_m, tcpa_s = closest_approach(
            target, t_s=t_s, own_xy_m=own.xy_m, own_velocity_xy_m_s=own.velocity_xy_m_s
        )
        encounter = by_mmsi.pop(target.mmsi, None)
        if encounter is None:
            if not (cpa_m < risk_m and 0.0 < tcpa_s <= vehicle.ais_tcpa_s):
                continue
            role, rule, why = classify(own, target, t_s=t_s)
            encounter = Encounter(
                mmsi=target.mmsi,
                role=role,
                rule=rule,
                why=why,
                started_s=t_s,
                held_course_rad=(own.course_rad if own.course_rad is not None else own.heading_rad)
                if role == Role.STAND_ON
                else None,
            )
            verb = "giving way to" if role == Role.GIVE_WAY else "standing on for"
            events.append(
                (
                    M.MAV_SEVERITY_NOTICE,
                    f"COLREG {rule}: {verb} {target.mmsi} ({why}; CPA {cpa_m:.0f} m in {tcpa_s:.0f} s)",
                )
            )
        elif tcpa_s < 0.0 and range_m > risk_m:
            events.append((M.MAV_SEVERITY_INFO, f"COLREG: clear of {target.mmsi} ({range_m:.0f} m, opening)"))
            continue
        if (
            encounter.role == Role.STAND_ON
            and not encounter.acting
            and cpa_m < min(vehicle.ais_close_m, vehicle.ais_pass_m)
            and tcpa_s > 0.0
            and (tcpa_s <= vehicle.ais_standon_s or range_m <= vehicle.ais_standon_m)
        ):
            encounter = dataclasses.replace(encounter, acting=True)
            events.append(
                (
                    M.MAV_SEVERITY_WARNING,
                    f"COLREG 17(a)(ii): {target.mmsi} is not keeping clear (CPA {cpa_m:.0f} m in {tcpa_s:.0f} s): "
                    "acting",
                )
            )
        kept.append(encounter)
    for lost in by_mmsi.values():
        events.append((M.MAV_SEVERITY_INFO, f"COLREG: {lost.mmsi} lost (no AIS report); encounter ended"))
    return tuple(kept), events


def movers_for_plan(
    encounters: tuple[Encounter, ...],
    traffic: Traffic,
    own: OwnShip,
    *,
    t_s: float,
    vehicle: VehicleParams,
    close_only: bool = False,
) -> tuple[MovingObstacle, ...]:
    """The vessels a plan keeps clear of, where each is predicted to be at t_s: the AIS_MAX_PLAN with the
    nearest approaches, less those the vehicle stands on for and has not yet had to act for. close_only: each
    with the close-quarters margin alone (the safety layer's check), no give-way margin or bow zone."""
    roles = {e.mmsi: e for e in encounters}
    close_m = min(vehicle.ais_close_m, vehicle.ais_pass_m)
    ranked = []
    for target in traffic.targets:
        encounter = roles.get(target.mmsi)
        if encounter is not None and encounter.role == Role.STAND_ON and not encounter.acting:
            continue
        range_m, cpa_m, tcpa_s = closest_approach(
            target, t_s=t_s, own_xy_m=own.xy_m, own_velocity_xy_m_s=own.velocity_xy_m_s
        )
        ranked.append((cpa_m if tcpa_s > 0.0 else range_m, target, encounter))
    ranked.sort(key=lambda row: (row[0], row[1].mmsi))  # (a few ms a frame with 200 tracked: bounded)
    movers = []
    for _, target, encounter in ranked[: int(vehicle.ais_max_plan)]:
        # Giving way: AIS_PASS_M and the bow zone; standing on and acting: AIS_PASS_M (the pass it wanted)
        giving_way = not close_only and encounter is not None and encounter.role == Role.GIVE_WAY
        acting = not close_only and encounter is not None and encounter.acting
        x, y = target.position_at(t_s)
        speed = math.hypot(*target.velocity_xy_m_s)
        age_s = max(0.0, t_s - target.heard_s)
        movers.append(
            MovingObstacle(
                mmsi=target.mmsi,
                x_m=x,
                y_m=y,
                vx_m_s=target.velocity_xy_m_s[0],
                vy_m_s=target.velocity_xy_m_s[1],
                radius_m=(vehicle.ais_pass_m if giving_way or acting else close_m) + vehicle.ais_grow_m_s * age_s,
                growth_m_s=vehicle.ais_grow_m_s,
                ahead_m=speed * vehicle.ais_ahead_s if giving_way else 0.0,
            )
        )
    return tuple(movers)


def held_course(encounters: tuple[Encounter, ...]) -> float | None:
    """Standing on and not yet acting, with no vessel to give way to: the course to hold (rule 17(a)(i))."""
    if any(e.role == Role.GIVE_WAY or e.acting for e in encounters):
        return None
    return next((e.held_course_rad for e in encounters if e.held_course_rad is not None), None)
