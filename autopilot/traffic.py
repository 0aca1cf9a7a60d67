"""Other vessels as the vehicle knows them: AIS reports folded into tracks (pure).

A track is the vessel's last report in local metres and the velocity its course and speed over ground
give; between reports it is dead-reckoned. A report is refused, counted with its reason and forgotten,
when it is impossible (sailcommon.ais.check_report, or a decode's reason), or when it puts a tracked vessel
where it could not have gone since its last report (faster than AIS's top speed, with 50 m for position
errors). The tracks are bounded: a vessel unheard for AIS_TIMEOUT_S is dropped, one farther than
AIS_RANGE_M is not tracked, and of more than MAX_TARGETS the farthest goes first, so a flood of hundreds of
vessels costs bounded time a frame.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

from sailcommon.ais import MAX_SOG_M_S, AisReport, VesselKind, check_report
from sailcommon.cpa import cpa_tcpa
from sailcommon.frames import LocalFrame, yaw_enu_from_ned

__all__ = ["Target", "Traffic", "MAX_TARGETS", "take_reports", "age_out", "closest_approach"]

MAX_TARGETS = 200
"""the most vessels tracked at once"""
JUMP_SLACK_M = 50.0
"""a report may put a vessel this much farther than it could have sailed since the last (position errors)"""
MAX_REASONS = 32
"""distinct refusal reasons counted (a flood of new reasons lands in one bucket)"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class Target:
    mmsi: int
    kind: VesselKind
    length_m: float | None
    name: str
    heard_s: float
    """vehicle time the report describes (heard, less its age)"""
    xy_m: tuple[float, float]
    """local metres at heard_s"""
    velocity_xy_m_s: tuple[float, float]
    """over ground, ENU"""
    heading_rad: float | None
    """ENU, where its bow points (None: not reported)"""
    reports: int = 1
    report: AisReport | None = None
    """the last report as heard (what the vehicle forwards to its ground station)"""

    def position_at(self, t_s: float) -> tuple[float, float]:
        dt = t_s - self.heard_s
        return self.xy_m[0] + self.velocity_xy_m_s[0] * dt, self.xy_m[1] + self.velocity_xy_m_s[1] * dt


@dataclasses.dataclass(frozen=True, slots=True)
class Traffic:
    targets: tuple[Target, ...] = ()
    """by MMSI, ascending"""
    refused: tuple[tuple[str, int], ...] = ()
    """(reason, count) of the reports refused so far"""
    heard: int = 0
    """reports taken"""

    def refused_total(self) -> int:
        return sum(count for _, count in self.refused)

    def target(self, mmsi: int) -> Target | None:
        return next((t for t in self.targets if t.mmsi == mmsi), None)


def take_reports(
    traffic: Traffic,
    reports: Iterable[AisReport | str],
    *,
    t_s: float,
    origin: LocalFrame | None,
    own_xy_m: tuple[float, float],
    range_m: float,
) -> Traffic:
    """The tracks with a frame's reports (a str: a report the link could not decode, with its reason)."""
    by_mmsi = {t.mmsi: t for t in traffic.targets}
    refused = dict(traffic.refused)
    heard = traffic.heard
    for report in reports:
        why = report if isinstance(report, str) else _impossible(report, origin)
        if not why and isinstance(report, AisReport) and origin is not None:
            tracked = _tracked(report, by_mmsi.get(report.mmsi), t_s=t_s, origin=origin)
            if isinstance(tracked, Target):
                if math.dist(tracked.xy_m, own_xy_m) > range_m:
                    by_mmsi.pop(report.mmsi, None)  # out of range: not tracked (and not bad)
                else:
                    by_mmsi[report.mmsi] = tracked
                heard += 1
                continue
            why = tracked
        key = why if why in refused or len(refused) < MAX_REASONS else "other reasons"
        refused[key] = refused.get(key, 0) + 1
    if len(by_mmsi) > MAX_TARGETS:
        nearest = sorted(by_mmsi.values(), key=lambda t: math.dist(t.position_at(t_s), own_xy_m))[:MAX_TARGETS]
        by_mmsi = {t.mmsi: t for t in nearest}
    return Traffic(tuple(by_mmsi[m] for m in sorted(by_mmsi)), tuple(refused.items()), heard)


def age_out(traffic: Traffic, *, t_s: float, timeout_s: float) -> tuple[Traffic, tuple[Target, ...]]:
    """(the tracks heard within timeout_s, those dropped)."""
    if all(t_s - t.heard_s <= timeout_s for t in traffic.targets):
        return traffic, ()
    kept = tuple(t for t in traffic.targets if t_s - t.heard_s <= timeout_s)
    dropped = tuple(t for t in traffic.targets if t_s - t.heard_s > timeout_s)
    return dataclasses.replace(traffic, targets=kept), dropped


def closest_approach(
    target: Target, *, t_s: float, own_xy_m: tuple[float, float], own_velocity_xy_m_s: tuple[float, float]
) -> tuple[float, float, float]:
    """(range m, CPA m, TCPA s) now, both on steady courses (sailcommon.cpa)."""
    x, y = target.position_at(t_s)
    relative = (x - own_xy_m[0], y - own_xy_m[1])
    cpa, tcpa = cpa_tcpa(
        relative,
        (target.velocity_xy_m_s[0] - own_velocity_xy_m_s[0], target.velocity_xy_m_s[1] - own_velocity_xy_m_s[1]),
    )
    return math.hypot(*relative), cpa, tcpa


def _impossible(report: AisReport, origin: LocalFrame | None) -> str:
    if origin is None:
        return "no position of our own yet"
    return check_report(report)


def _tracked(report: AisReport, last: Target | None, *, t_s: float, origin: LocalFrame) -> Target | str:
    """The track with this report, or why it is refused."""
    heard_s = t_s - report.age_s
    east, north, _ = origin.to_local(report.lat_deg, report.lon_deg, 0.0)
    if not (math.isfinite(east) and math.isfinite(north)):
        return "position not finite in the local frame"
    track = yaw_enu_from_ned(report.cog_ned_rad)
    velocity = (report.sog_m_s * math.cos(track), report.sog_m_s * math.sin(track))
    heading = (
        None if report.heading_ned_rad is None else math.remainder(math.pi / 2 - report.heading_ned_rad, 2 * math.pi)
    )
    kind, length, name = report.kind, report.length_m, report.name
    reports = 1
    if last is not None:
        if heard_s < last.heard_s:
            return "older than the report in hand"
        expected = last.position_at(heard_s)
        reach = MAX_SOG_M_S * (heard_s - last.heard_s) + JUMP_SLACK_M
        if math.dist(expected, (east, north)) > reach:
            return "a jump no vessel could sail since its last report"
        # A position report alone (AIVDM types 1-3, 18) carries no static data: keep what is known.
        if kind == VesselKind.UNKNOWN:
            kind = last.kind
        length = length if length is not None else last.length_m
        name = name or last.name
        reports = last.reports + 1
    return Target(
        mmsi=report.mmsi,
        kind=kind,
        length_m=length,
        name=name,
        heard_s=heard_s,
        xy_m=(east, north),
        velocity_xy_m_s=velocity,
        heading_rad=heading,
        reports=reports,
        report=report,
    )
