"""An independent judge of the rules of the road (issue 26): from the sailed tracks (truth) of the vehicle and
of each vessel it met, what the encounter was, what the vehicle had to do, and whether it did it.

Written from the text of the COLREGs, not from the autopilot's code, so that a mistake in the autopilot's
reading of the rules shows up as a breach here instead of being copied. Pure: arrays in, a `Verdict` per
vessel out.

Definitions (every threshold is a `MonitorLimits` field, documented there):

Smoothed motion. A vessel's course is the direction of its mean velocity over ground over the trailing
`course_window_s` (its heading's mean when it is too slow for a course over ground to mean anything), its
speed the mean of its speed, its heading the mean of its bow's direction. Trailing, not centred: rule 8(b)
asks for an action "readily apparent to another vessel observing visually or by radar", and an observer (or
an ARPA's tracker) sees a change only after it. Predictions (CPA, TCPA) use these velocities, so a wave's
surge or yaw does not move them; they come from `sailcommon.cpa.cpa_tcpa`.

Risk of collision (rule 7). At a sample, the vessels are at risk when the range is at most
`encounter_range_m`, they are closing (TCPA > 0) and the CPA predicted from both present velocities is below
`risk_cpa_m`. The encounter begins at the first such sample: everything is classified there. It ends at the
first later sample at which the vessels are opening (TCPA <= 0) beyond `encounter_range_m` (or at the end of
the run); its closest approach is the sample of least range between. Only the first encounter with each
vessel is judged.

Relative bearing (of the other from the vehicle) and aspect (of the vehicle from the other) are measured from
each one's heading, positive to port; they are in the notes.

Overtaking (rule 13(b)). A vessel is overtaking when it comes up with another (the encounter's closing
condition) from a direction more than 22.5 deg abaft the other's beam: its bearing from the other, relative to
the other's heading, is more than 112.5 deg either side of the bow (where only the sternlight is seen). Rule 13
overrides 12 and 18 (13(a), 18's opening words), so it is tested first: the vehicle overtaking ("overtaking")
gives way, the vehicle overtaken ("overtaken") stands on, whatever the other is. Were each abaft the other's
beam (possible only while moving astern or drifting), the vehicle is taken as the overtaking one (13(c): when in
doubt, assume you are overtaking).

Power-driven vessels (rule 18(a)(iv)). Otherwise a power-driven vessel keeps out of the way of the sailing
vehicle: the vehicle stands on, rule "18(a)(iv)" (18(b) is the sailing vessel's own list: not under command,
restricted, constrained by draught, fishing, none of which the simulator has). "power head-on" when the courses
are reciprocal within `head_on_rad` and each is within `head_on_rad` of the other's bow (rule 14's "reciprocal
or nearly reciprocal courses", "sees the other ahead or nearly ahead"); "power crossing" otherwise. The label
changes nothing in the role; it tells the report what was met.

Tack (rule 12(b)). A sailing vessel is on the starboard tack when the true wind comes over its starboard side:
the wind's direction of origin relative to its heading is clockwise from the bow, between 0 and 180 deg;
between 0 and 180 deg counter-clockwise it is on the port tack. Within `tack_doubt_rad` of the bow (head to
wind, in stays) or of the stern (running, the boom on either side), or in a calm (below `_CALM_M_S`), the tack
cannot be told from the wind: it is "in doubt". The wind is the trailing mean over the course window.

Windward (rule 12(b)). The windward side is the side the wind comes from; of two vessels on the same tack the
one to windward is the one further up the wind: the relative position's projection on the wind's direction of
origin. The projection, rather than "on the other's windward side", because the side test can make each vessel
to leeward of the other (a close-hauled boat and a boat running down on it from ahead); on an exact tie the
vehicle is taken as to windward.

Rule 12(a) between two sailing vessels: (i) on opposite tacks the port-tack vessel keeps clear
("crossing, opposite tacks"); (ii) on the same tack the windward vessel keeps clear ("same tack, vehicle to
windward" / "... to leeward"); (iii) a port-tack vessel that sees one to windward and cannot tell its tack keeps
clear (rule "12(a)(iii)", labelled "crossing, opposite tacks": the tack it must assume). A tack in doubt in any
other case is resolved by trying both tacks: when both give the vehicle the same role, that role; when they
disagree, give-way (12(a)(iii)'s reasoning: a vessel that cannot be sure it may stand on keeps clear), said in
the notes.

Give-way (rules 8, 16). The vehicle's reference course is its smoothed course at the encounter's start. Its
action is the first excursion of the course, between the start and the closest approach, that reaches
`substantial_change_rad` from the reference (8(b): large enough to be readily apparent); the moment of action
is the excursion's last sample still within `held_course_rad` (where the change began, as near as the smoothed
course tells: a half-turned velocity would predict for a path nobody sails), and `action_tcpa_s` is the TCPA
predicted then from both vessels' smoothed velocities. `action_in_time`: `action_tcpa_s >= giveway_tcpa_s` (no action:
False). `passed_astern`: within the encounter the vehicle never crossed the other's course line ahead of the
other (the line through the other's position along its smoothed course; a crossing is a change of side of that
line, ahead when the crossing point is forward of the other, within `ahead_range_m`). A speed change alone is not counted as the
action (a sailing vessel's speed is the wind's to give).

Stand-on (rule 17). The other's action has failed (17(a)(ii): "apparent ... not taking appropriate action";
17(b): collision no longer avoidable by the give-way vessel alone) at the first sample of the encounter, up to
its closest approach, at which 0 < TCPA <= `failed_tcpa_s` (or the range is at most `failed_range_m`) and the
predicted CPA is still below `risk_cpa_m`.
`held_until_failed`: from the encounter's start to that sample (to the closest approach when it never failed)
the vehicle's smoothed course stayed within `held_course_rad` and its speed within `held_speed_fraction` of
those at the start (17(a)(i): keep course and speed). Whether it acted after the failure is in the notes.

Collision: the least range of the run, with positions taken as straight between samples, below
`collision_lengths` times the larger length.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from sailcommon.ais import VesselKind
from sailcommon.angles import wrap_pi, wrap_pi_array
from sailcommon.cpa import cpa_tcpa

__all__ = [
    "Track",
    "Vessel",
    "MonitorLimits",
    "Verdict",
    "ENCOUNTERS",
    "judge",
]

ENCOUNTERS: Final = (
    "crossing, opposite tacks",
    "same tack, vehicle to windward",
    "same tack, vehicle to leeward",
    "overtaking",
    "overtaken",
    "power head-on",
    "power crossing",
    "none",
)

_ABAFT_BEAM_RAD: Final = math.radians(90.0 + 22.5)
"""rule 13(b): more than 22.5 deg abaft the beam, measured from the bow"""
_CALM_M_S: Final = 0.5
"""below 1 kn of true wind there is no wind direction to tell a tack by"""
_AHEAD_EPS_M: Final = 1e-6
"""a crossing this close to the other's position is through it, not ahead of it"""


@dataclass(frozen=True, slots=True, kw_only=True)
class Track:
    """A vessel's sailed track, sampled at increasing times (ENU metres, radians CCW from East)."""

    t_s: np.ndarray
    xy_m: np.ndarray
    heading_rad: np.ndarray
    velocity_xy_m_s: np.ndarray

    def __post_init__(self) -> None:
        t_s = np.asarray(self.t_s, dtype=float).reshape(-1)
        n = len(t_s)
        arrays = {
            "xy_m": (np.asarray(self.xy_m, dtype=float), (n, 2)),
            "heading_rad": (np.asarray(self.heading_rad, dtype=float), (n,)),
            "velocity_xy_m_s": (np.asarray(self.velocity_xy_m_s, dtype=float), (n, 2)),
        }
        if n == 0:
            raise ValueError("a track needs at least one sample")
        if not np.all(np.diff(t_s) > 0.0):
            raise ValueError("a track's times must increase")
        for name, (array, shape) in arrays.items():
            if array.shape != shape:
                raise ValueError(f"{name} has shape {array.shape}, expected {shape}")
            object.__setattr__(self, name, array)
        object.__setattr__(self, "t_s", t_s)
        for name in ("t_s", "xy_m", "heading_rad", "velocity_xy_m_s"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"{name} is not finite")


@dataclass(frozen=True, slots=True, kw_only=True)
class Vessel:
    mmsi: int
    kind: VesselKind
    length_m: float
    track: Track


@dataclass(frozen=True, slots=True, kw_only=True)
class MonitorLimits:
    encounter_range_m: float = 400.0
    """an encounter can begin within this range: about 1 min at two sailing vessels' closing speed (6-8 m/s),
    so a give-way vehicle has time to act by TCPA 30 s; from further away a prediction on present velocities
    says little (a sailing vessel's course wanders with the wind)"""
    risk_cpa_m: float = 40.0
    """a predicted CPA below this is a risk of collision (rule 7): a few lengths of the boats simulated
    (10-20 m), more than the CPA prediction's noise from the smoothed velocities"""
    collision_lengths: float = 2.0
    """a collision: least range below this many times the larger length. Positions are reference points, so
    hulls may touch below (L1 + L2) / 2 <= max(L); twice that allows for hull shape, yaw and the sampling"""
    substantial_change_rad: float = math.radians(20.0)
    """rule 8(b): a course change large enough to be readily apparent on the other's radar; a succession of
    small changes is to be avoided, and under 20 deg an ARPA's course takes minutes to show it"""
    held_course_rad: float = math.radians(10.0)
    """rule 17(a)(i): keeping course = the smoothed course within this of its course at the encounter's start;
    wider than a sailing vessel's smoothed wander with the wind's shifts, half a substantial change"""
    held_speed_fraction: float = 0.3
    """rule 17(a)(i): keeping speed = smoothed speed within this fraction of the speed at the start; a sailing
    vessel's speed moves with every gust, so only a large change counts as changing speed"""
    failed_tcpa_s: float = 30.0
    """rule 17(a)(ii)/(b): the give-way vessel has failed when, with TCPA at most this, the CPA predicted from
    present velocities is still below risk_cpa_m: at 30 s a power vessel at 10 m/s is 300 m off, about the
    last moment the stand-on vessel's own turn (a sailing vessel turns 90 deg in 10-15 s) still clears"""
    risk_tcpa_s: float = math.inf
    """rule 7: a closest approach this far off in time or farther is no risk yet (inf: any; two boats on nearly
    parallel courses 50 m apart have TCPAs of thousands of seconds, which predict nothing)"""
    failed_range_m: float = 0.0
    """rule 17(a)(ii): it has also failed once it is this near with the CPA still below risk_cpa_m (0: by
    TCPA alone). A slow approach (a vessel overtaking at 0.7 m/s) is 30 m off at TCPA 45 s: by then a small
    sailing vessel can no longer get clear, so "apparent" must come by range too"""
    ahead_range_m: float = math.inf
    """passing astern: a crossing of the other's course line counts as ahead of it when it is within this far
    forward of it (inf: at any distance); a crossing far ahead of a slow vessel is keeping well out of its way"""
    giveway_tcpa_s: float = 30.0
    """the issue's goal: the give-way vehicle acts by TCPA 30 s (rule 8(a) and 16: early action)"""
    head_on_rad: float = math.radians(10.0)
    """rule 14: "nearly reciprocal" courses and the other "nearly ahead": within this; about the spread of a
    masthead light pair seen in line, and half a substantial change, so a crossing at 20 deg is not head-on"""
    tack_doubt_rad: float = math.radians(5.0)
    """rule 12(a)(iii): within this of head to wind or dead downwind the boom can be on either side, so the
    tack cannot be told from the wind; about a smoothed heading's wander on a run"""
    course_window_s: float = 10.0
    """the trailing window of the smoothed course, speed, heading and wind: longer than a wave's period (so
    yaw and surge do not count as changes), short enough that a turn shows within a few seconds"""
    min_course_speed_m_s: float = 0.3
    """below this a course over ground is noise (drifting, in irons): the heading stands for the course"""

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            name, value = field.name, getattr(self, field.name)
            unbounded = name in ("ahead_range_m", "risk_tcpa_s")  # inf: no such limit
            if not (value >= 0.0 and (unbounded or math.isfinite(value))):
                raise ValueError(f"MonitorLimits.{name} = {value}: must be {'' if unbounded else 'finite and '}>= 0")
        if self.course_window_s <= 0.0:
            raise ValueError("MonitorLimits.course_window_s must be positive")


@dataclass(frozen=True, slots=True, kw_only=True)
class Verdict:
    mmsi: int
    encounter: str
    vehicle_role: str
    rule: str
    min_cpa_m: float
    collision: bool
    action_tcpa_s: float | None
    action_in_time: bool | None
    passed_astern: bool | None
    held_until_failed: bool | None
    other_failed_at_s: float | None
    notes: str
    encounter_s: tuple[float, float] | None = None
    """(start, end) of the encounter on the tracks' clock (None: none)"""


@dataclass(frozen=True, slots=True)
class _Motion:
    """A track's smoothed motion (see the module's docstring), on the vehicle's sample times."""

    xy_m: np.ndarray
    velocity_m_s: np.ndarray
    course_rad: np.ndarray
    speed_m_s: np.ndarray
    heading_rad: np.ndarray


def judge(
    vehicle: Track,
    vehicle_length_m: float,
    others: Sequence[Vessel],
    *,
    wind_xy_m_s: np.ndarray,
    limits: MonitorLimits = MonitorLimits(),
) -> tuple[Verdict, ...]:
    """A verdict for each vessel in `others`, in order. wind_xy_m_s: the true wind blowing toward (ENU), (2,)
    or (N, 2) on the vehicle's times. Another vessel's track on other times is interpolated onto the vehicle's
    (only where both exist)."""
    wind = np.asarray(wind_xy_m_s, dtype=float)
    n = len(vehicle.t_s)
    if wind.shape == (2,):
        wind = np.broadcast_to(wind, (n, 2))
    if wind.shape != (n, 2) or not np.all(np.isfinite(wind)):
        raise ValueError(f"wind_xy_m_s has shape {wind.shape}, expected (2,) or ({n}, 2), finite")
    return tuple(_judge_one(vehicle, vehicle_length_m, other, wind, limits) for other in others)


def _judge_one(
    vehicle: Track, vehicle_length_m: float, other: Vessel, wind_all: np.ndarray, limits: MonitorLimits
) -> Verdict:
    if other.kind not in (VesselKind.POWER, VesselKind.SAILING):
        raise ValueError(f"vessel {other.mmsi}: the monitor judges truth, whose kind is POWER or SAILING")
    lengths_m = max(float(vehicle_length_m), float(other.length_m))
    common = (vehicle.t_s >= other.track.t_s[0]) & (vehicle.t_s <= other.track.t_s[-1])
    if not np.any(common):
        return _no_encounter(other.mmsi, math.inf, False, "no common time with the vehicle's track")
    t_s = vehicle.t_s[common]
    own = _motion(vehicle.t_s[common], _restricted(vehicle, common), limits)
    theirs = _motion(t_s, _resampled(other.track, t_s), limits)
    wind = _trailing_mean(t_s, wind_all[common], limits.course_window_s)

    relative_xy = theirs.xy_m - own.xy_m
    range_m = np.hypot(relative_xy[:, 0], relative_xy[:, 1])
    min_range_m = _least_range_m(relative_xy)
    collision = min_range_m < limits.collision_lengths * lengths_m
    cpa_m, tcpa_s = _predictions(relative_xy, theirs.velocity_m_s - own.velocity_m_s)

    at_risk = (
        (range_m <= limits.encounter_range_m)
        & (tcpa_s > 0.0)
        & (tcpa_s <= limits.risk_tcpa_s)
        & (cpa_m < limits.risk_cpa_m)
    )
    if not np.any(at_risk):
        return _no_encounter(other.mmsi, min_range_m, collision, "never a risk of collision")
    k0 = int(np.argmax(at_risk))
    opened = (np.arange(len(t_s)) > k0) & (tcpa_s <= 0.0) & (range_m > limits.encounter_range_m)
    k_end = int(np.argmax(opened)) if np.any(opened) else len(t_s) - 1
    k_cpa = k0 + int(np.argmin(range_m[k0 : k_end + 1]))

    encounter, role, rule, notes = _classify(own, theirs, other.kind, wind[k0], k0, limits)
    notes.append(
        f"encounter t={t_s[k0]:.1f}..{t_s[k_end]:.1f} s from range {range_m[k0]:.0f} m at TCPA {tcpa_s[k0]:.1f} s, "
        f"closest {range_m[k_cpa]:.1f} m at t={t_s[k_cpa]:.1f} s"
    )
    if collision:
        notes.append(f"collision: least range {min_range_m:.1f} m < {limits.collision_lengths:g} x {lengths_m:g} m")

    deviation_rad = np.abs(wrap_pi_array(own.course_rad - own.course_rad[k0]))
    action_tcpa_s = action_in_time = passed_astern = held = failed_at_s = None
    if role == "give-way":
        k_action = _action_index(deviation_rad, k0, k_cpa, limits)
        if k_action is not None:
            action_tcpa_s = float(tcpa_s[k_action])
            notes.append(f"acted at t={t_s[k_action]:.1f} s")
        action_in_time = action_tcpa_s is not None and action_tcpa_s >= limits.giveway_tcpa_s
        if tcpa_s[k0] < limits.giveway_tcpa_s:
            notes.append("the encounter began under giveway_tcpa_s: action in time was impossible")
        passed_astern = not _crossed_ahead(
            own.xy_m - theirs.xy_m, theirs.course_rad, k0, k_end, within_m=limits.ahead_range_m
        )
    elif role == "stand-on":
        failing = (
            (tcpa_s > 0.0)
            & ((tcpa_s <= limits.failed_tcpa_s) | (range_m <= limits.failed_range_m))
            & (cpa_m < limits.risk_cpa_m)
        )
        failing[:k0] = False
        failing[k_cpa + 1 :] = False
        k_failed = int(np.argmax(failing)) if np.any(failing) else None
        k_hold = k_cpa if k_failed is None else k_failed
        speed_limit_m_s = limits.held_speed_fraction * max(own.speed_m_s[k0], limits.min_course_speed_m_s)
        held = bool(
            np.all(deviation_rad[k0 : k_hold + 1] <= limits.held_course_rad)
            and np.all(np.abs(own.speed_m_s[k0 : k_hold + 1] - own.speed_m_s[k0]) <= speed_limit_m_s)
        )
        if k_failed is not None:
            failed_at_s = float(t_s[k_failed])
            k_action = _action_index(deviation_rad, k_failed, k_cpa, limits)
            notes.append(
                f"the other failed at TCPA {tcpa_s[k_failed]:.1f} s; "
                + (
                    "the vehicle did not act after (rule 17(b))"
                    if k_action is None
                    else f"the vehicle acted at TCPA {tcpa_s[k_action]:.1f} s"
                )
            )
    return Verdict(
        mmsi=other.mmsi,
        encounter=encounter,
        vehicle_role=role,
        rule=rule,
        min_cpa_m=min_range_m,
        collision=collision,
        action_tcpa_s=action_tcpa_s,
        action_in_time=action_in_time,
        passed_astern=passed_astern,
        held_until_failed=held,
        other_failed_at_s=failed_at_s,
        notes="; ".join(notes),
        encounter_s=(float(t_s[k0]), float(t_s[k_end])),
    )


def _no_encounter(mmsi: int, min_range_m: float, collision: bool, note: str) -> Verdict:
    return Verdict(
        mmsi=mmsi,
        encounter="none",
        vehicle_role="none",
        rule="",
        min_cpa_m=min_range_m,
        collision=collision,
        action_tcpa_s=None,
        action_in_time=None,
        passed_astern=None,
        held_until_failed=None,
        other_failed_at_s=None,
        notes=note,
    )


def _classify(
    own: _Motion, theirs: _Motion, kind: VesselKind, wind_xy_m_s: np.ndarray, k: int, limits: MonitorLimits
) -> tuple[str, str, str, list[str]]:
    """(encounter, vehicle's role, rule, notes) at the encounter's start, sample k."""
    relative_xy = theirs.xy_m[k] - own.xy_m[k]
    bearing_rad = wrap_pi(math.atan2(relative_xy[1], relative_xy[0]) - own.heading_rad[k])
    aspect_rad = wrap_pi(math.atan2(-relative_xy[1], -relative_xy[0]) - theirs.heading_rad[k])
    notes = [f"the other bears {_side(bearing_rad)}, aspect {_side(aspect_rad)}"]
    if abs(aspect_rad) > _ABAFT_BEAM_RAD:
        return "overtaking", "give-way", "13", notes
    if abs(bearing_rad) > _ABAFT_BEAM_RAD:
        return "overtaken", "stand-on", "13", notes
    if kind == VesselKind.POWER:
        reciprocal = abs(wrap_pi(theirs.course_rad[k] - own.course_rad[k] - math.pi)) <= limits.head_on_rad
        ahead = abs(bearing_rad) <= limits.head_on_rad and abs(aspect_rad) <= limits.head_on_rad
        return ("power head-on" if reciprocal and ahead else "power crossing"), "stand-on", "18(a)(iv)", notes

    own_tack = _tack(own.heading_rad[k], wind_xy_m_s, limits)
    other_tack = _tack(theirs.heading_rad[k], wind_xy_m_s, limits)
    # further up the wind: the relative position against the wind's direction toward
    own_windward = float(np.dot(relative_xy, wind_xy_m_s)) >= 0.0
    notes.append(
        f"vehicle on {_tack_words(own_tack)}, other on {_tack_words(other_tack)}, "
        f"vehicle to {'windward' if own_windward else 'leeward'}"
    )
    outcomes = [
        _rule_12(own_guess, other_guess, own_windward)
        for own_guess in ([own_tack] if own_tack else ["port", "starboard"])
        for other_guess in ([other_tack] if other_tack else ["starboard", "port"])
    ]
    roles = {role for _, role, _ in outcomes}
    if len(roles) == 1:
        return (*outcomes[0], notes)
    if own_tack == "port" and other_tack is None and not own_windward:
        return "crossing, opposite tacks", "give-way", "12(a)(iii)", notes
    notes.append("a tack in doubt leaves the role open: the vehicle keeps clear")
    encounter, role, rule = next(outcome for outcome in outcomes if outcome[1] == "give-way")
    return encounter, role, rule, notes


def _rule_12(own_tack: str, other_tack: str, own_windward: bool) -> tuple[str, str, str]:
    if own_tack != other_tack:
        return "crossing, opposite tacks", ("give-way" if own_tack == "port" else "stand-on"), "12(a)(i)"
    if own_windward:
        return "same tack, vehicle to windward", "give-way", "12(a)(ii)"
    return "same tack, vehicle to leeward", "stand-on", "12(a)(ii)"


def _tack(heading_rad: float, wind_xy_m_s: np.ndarray, limits: MonitorLimits) -> str | None:
    """ "starboard", "port", or None (in doubt): see the module's docstring."""
    if math.hypot(wind_xy_m_s[0], wind_xy_m_s[1]) < _CALM_M_S:
        return None
    from_rad = wrap_pi(math.atan2(-wind_xy_m_s[1], -wind_xy_m_s[0]) - heading_rad)
    if abs(from_rad) < limits.tack_doubt_rad or abs(from_rad) > math.pi - limits.tack_doubt_rad:
        return None
    # CCW is to port in ENU: a wind from clockwise of the bow comes over the starboard side
    return "starboard" if from_rad < 0.0 else "port"


def _tack_words(tack: str | None) -> str:
    return f"the {tack} tack" if tack else "a tack in doubt"


def _side(angle_rad: float) -> str:
    return f"{abs(math.degrees(angle_rad)):.0f} deg to {'port' if angle_rad >= 0.0 else 'starboard'}"


def _action_index(deviation_rad: np.ndarray, k_from: int, k_to: int, limits: MonitorLimits) -> int | None:
    """The moment, in [k_from, k_to], of the first course excursion that reaches a substantial change: its
    last sample still in the held-course band (see the module's docstring). None: no such excursion."""
    window = deviation_rad[k_from : k_to + 1]
    substantial = window > limits.substantial_change_rad
    if not np.any(substantial):
        return None
    k_substantial = int(np.argmax(substantial))
    held = np.flatnonzero(window[: k_substantial + 1] <= limits.held_course_rad)
    # the band at k_from itself is not guaranteed (the stand-on's action is measured from its failure)
    return k_from + (int(held[-1]) if len(held) else 0)


def _crossed_ahead(
    own_from_other_xy: np.ndarray, other_course_rad: np.ndarray, k_from: int, k_to: int, *, within_m: float = math.inf
) -> bool:
    """Whether, between samples k_from and k_to, the vehicle changed sides of the other's course line at a
    point forward of the other (and within within_m of it)."""
    along = own_from_other_xy[:, 0] * np.cos(other_course_rad) + own_from_other_xy[:, 1] * np.sin(other_course_rad)
    across = own_from_other_xy[:, 1] * np.cos(other_course_rad) - own_from_other_xy[:, 0] * np.sin(other_course_rad)
    for k in range(k_from, k_to):
        a, b = across[k], across[k + 1]
        # signs, not a * b <= 0: the product of two tiny offsets on one side underflows to 0
        if not ((a > 0.0 and b <= 0.0) or (a < 0.0 and b >= 0.0)):
            continue
        along_m = along[k] + (along[k + 1] - along[k]) * (a / (a - b))
        if _AHEAD_EPS_M < along_m <= within_m:
            return True
    return False


def _predictions(relative_xy_m: np.ndarray, relative_velocity_m_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(CPA m, TCPA s) at each sample, from the shared definition."""
    pairs = [
        cpa_tcpa((rx, ry), (vx, vy))
        for (rx, ry), (vx, vy) in zip(relative_xy_m.tolist(), relative_velocity_m_s.tolist(), strict=True)
    ]
    result = np.array(pairs, dtype=float).reshape(-1, 2)
    return result[:, 0], result[:, 1]


def _least_range_m(relative_xy_m: np.ndarray) -> float:
    """The least range with the relative position straight between samples (a closing speed of 10 m/s moves
    10 m between 1 s samples: the sampled least range alone would miss a collision)."""
    start = relative_xy_m[:-1]
    step = relative_xy_m[1:] - start
    step2 = np.sum(step * step, axis=1)
    moving = step2 > 0.0
    fraction = np.zeros(len(step))
    fraction[moving] = np.clip(-np.sum(start[moving] * step[moving], axis=1) / step2[moving], 0.0, 1.0)
    closest = start + fraction[:, None] * step
    ranges = np.concatenate([np.hypot(closest[:, 0], closest[:, 1]), np.array([math.hypot(*relative_xy_m[-1])])])
    return float(np.min(ranges))


def _restricted(track: Track, mask: np.ndarray) -> Track:
    return Track(
        t_s=track.t_s[mask],
        xy_m=track.xy_m[mask],
        heading_rad=track.heading_rad[mask],
        velocity_xy_m_s=track.velocity_xy_m_s[mask],
    )


def _resampled(track: Track, t_s: np.ndarray) -> Track:
    """The track on times t_s (within its span), linear between its samples, the heading unwrapped."""
    if len(t_s) == len(track.t_s) and np.array_equal(t_s, track.t_s):
        return track

    def at(values: np.ndarray) -> np.ndarray:
        return np.interp(t_s, track.t_s, values)

    return Track(
        t_s=t_s,
        xy_m=np.column_stack([at(track.xy_m[:, 0]), at(track.xy_m[:, 1])]),
        heading_rad=at(np.unwrap(track.heading_rad)),
        velocity_xy_m_s=np.column_stack([at(track.velocity_xy_m_s[:, 0]), at(track.velocity_xy_m_s[:, 1])]),
    )


def _motion(t_s: np.ndarray, track: Track, limits: MonitorLimits) -> _Motion:
    window_s = limits.course_window_s
    velocity = _trailing_mean(t_s, track.velocity_xy_m_s, window_s)
    speed = _trailing_mean(t_s, np.hypot(track.velocity_xy_m_s[:, 0], track.velocity_xy_m_s[:, 1]), window_s)
    bow = _trailing_mean(t_s, np.column_stack([np.cos(track.heading_rad), np.sin(track.heading_rad)]), window_s)
    heading = np.arctan2(bow[:, 1], bow[:, 0])
    over_ground = np.hypot(velocity[:, 0], velocity[:, 1]) >= limits.min_course_speed_m_s
    course = np.where(over_ground, np.arctan2(velocity[:, 1], velocity[:, 0]), heading)
    return _Motion(xy_m=track.xy_m, velocity_m_s=velocity, course_rad=course, speed_m_s=speed, heading_rad=heading)


def _trailing_mean(t_s: np.ndarray, values: np.ndarray, window_s: float) -> np.ndarray:
    """The mean of the samples in (t - window_s, t] at each sample t (each includes itself)."""
    first = np.searchsorted(t_s, t_s - window_s, side="right")
    last = np.arange(len(t_s))
    first = np.minimum(first, last)
    sums = np.concatenate([np.zeros((1, *values.shape[1:])), np.cumsum(values, axis=0)])
    count = (last + 1 - first).reshape(-1, *([1] * (values.ndim - 1)))
    return (sums[last + 1] - sums[first]) / count
