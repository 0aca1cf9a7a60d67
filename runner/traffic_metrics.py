"""What a run with other vessels shows, from the truth: each vessel's least range and the independent rule
monitor's verdicts (runner.colregs_monitor), for the result (docs/scenarios.md) and the sweeps.

The vessels' truth is a table of rows (t_s, vessel index, x_m, y_m, course_rad ENU, speed_m_s), as the
simulator logs it (sitl --traffic-truth) and the in-process backend keeps it. Both tracks are sampled every
SAMPLE_S from the run's start to its end.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from runner.colregs_monitor import MonitorLimits, Track, Vessel, judge
from runner.record import column
from runner.scenario import Scenario
from sailcommon.boat import reference_boat_params

__all__ = ["MONITOR_LIMITS", "SAMPLE_S", "VESSEL_TRUTH_COLUMNS", "rule_failures", "vessel_results"]

SAMPLE_S = 1.0
SETTLE_S = 30.0
"""the monitor judges from this long after the release: from rest the vehicle takes about 20 s to reach its
speed and settle on its course, and a course or speed "held" from a standing start means nothing (the least
range and a collision are taken over the whole run)"""
VESSEL_TRUTH_COLUMNS = ("t_s", "vessel", "x_m", "y_m", "course_rad", "speed_m_s")
MONITOR_LIMITS = MonitorLimits(
    risk_cpa_m=30.0, risk_tcpa_s=180.0, failed_tcpa_s=55.0, failed_range_m=90.0, ahead_range_m=100.0
)
"""The monitor's thresholds for a slow boat (about 1 m/s, 4 m) among small craft (4-30 m), where they differ
from its defaults:

- a risk of collision is a closest approach under 30 m (3 lengths of a 10 m vessel; its default 40 m) within
  180 s (its default: any time; two boats on nearly parallel courses 50 m apart have TCPAs of thousands of
  seconds, which predict nothing). The vehicle sees a risk sooner, under 50 m within 180 s (AIS_CPA_M,
  AIS_TCPA_S), and passes at 35 m (AIS_PASS_M): what it does about a risk never makes one;
- a give-way vessel's action has failed 55 s before the closest approach (its default 30 s), or once it is 90 m
  off, with the CPA still under 30 m: to open a closest approach of 0 to two lengths of a 10 m vessel the
  vehicle needs 20-25 s of sailing across its track and a 10-15 s turn, so its autopilot acts at 50 s or 80 m
  (AIS_STANDON_S, AIS_STANDON_M) with a predicted CPA under 25 m (AIS_CLOSE_M): an act the monitor must not
  call early, with 5 s, 10 m and 5 m to spare for the autopilot's estimates;
- crossing a vessel's course line more than 100 m ahead of it is keeping well out of its way, not crossing its
  bow (its default counts any distance)."""


def vessel_results(
    scenario: Scenario, truth: np.ndarray, vessel_truth: np.ndarray, *, release_s: float, end_s: float
) -> list[dict[str, Any]]:
    """Per vessel, in the scenario's order: its MMSI, kind, least range (min_cpa_m) and the verdicts."""
    if not scenario.vessels or not len(truth):
        return []
    t1 = max(end_s, release_s)
    whole = np.arange(release_s, t1 + 1e-9, SAMPLE_S / 10.0)
    t0 = min(release_s + SETTLE_S, t1)
    times = np.arange(t0, t1 + 1e-9, SAMPLE_S)
    if len(times) < 2:
        times = np.array([t0, t0 + SAMPLE_S])
    t_truth = column(truth, "t_s")
    own_xy = np.stack(
        [np.interp(times, t_truth, column(truth, "pos_x")), np.interp(times, t_truth, column(truth, "pos_y"))], axis=1
    )
    yaw = np.unwrap(column(truth, "yaw"))
    own = Track(
        t_s=times,
        xy_m=own_xy,
        heading_rad=np.interp(times, t_truth, yaw),
        velocity_xy_m_s=np.gradient(own_xy, times, axis=0),
    )
    wind = np.stack(
        [np.interp(times, t_truth, column(truth, "wind_x")), np.interp(times, t_truth, column(truth, "wind_y"))], axis=1
    )
    whole_x = np.interp(whole, t_truth, column(truth, "pos_x"))
    whole_y = np.interp(whole, t_truth, column(truth, "pos_y"))
    others = []
    least: dict[int, float] = {}  # the least range over the whole run, the standing start included
    for index, spec in enumerate(scenario.vessels):
        rows = vessel_truth[vessel_truth[:, 1] == index] if len(vessel_truth) else np.zeros((0, 6))
        if len(rows) < 2:
            continue
        t = rows[:, 0]
        gap = np.hypot(np.interp(whole, t, rows[:, 2]) - whole_x, np.interp(whole, t, rows[:, 3]) - whole_y)
        least[spec.mmsi] = float(np.min(gap))
        xy = np.stack([np.interp(times, t, rows[:, 2]), np.interp(times, t, rows[:, 3])], axis=1)
        course = np.interp(times, t, np.unwrap(rows[:, 4]))
        speed = np.interp(times, t, rows[:, 5])
        velocity = np.stack([speed * np.cos(course), speed * np.sin(course)], axis=1)
        track = Track(t_s=times, xy_m=xy, heading_rad=course, velocity_xy_m_s=velocity)
        others.append(Vessel(mmsi=spec.mmsi, kind=spec.kind, length_m=spec.length_m, track=track))
    own_length_m = reference_boat_params().length_m
    verdicts = judge(own, own_length_m, others, wind_xy_m_s=wind, limits=MONITOR_LIMITS)
    results: list[dict[str, Any]] = []
    by_mmsi = {v.mmsi: v for v in verdicts}
    for spec in scenario.vessels:
        verdict = by_mmsi.get(spec.mmsi)
        if verdict is None:
            continue
        results.append(
            {
                "mmsi": spec.mmsi,
                "kind": spec.kind.name.lower(),
                "min_cpa_m": round(least.get(spec.mmsi, verdict.min_cpa_m), 3),
                "collision": verdict.collision
                or least.get(spec.mmsi, math.inf) < MONITOR_LIMITS.collision_lengths * max(own_length_m, spec.length_m),
                "encounter": verdict.encounter,
                "vehicle_role": verdict.vehicle_role,
                "rule": verdict.rule,
                "action_tcpa_s": None if verdict.action_tcpa_s is None else round(verdict.action_tcpa_s, 2),
                "action_in_time": verdict.action_in_time,
                "passed_astern": verdict.passed_astern,
                "held_until_failed": verdict.held_until_failed,
                "other_failed_at_s": None
                if verdict.other_failed_at_s is None
                else round(verdict.other_failed_at_s - release_s, 2),
                "notes": verdict.notes,
                "encounter_s": None
                if verdict.encounter_s is None
                else [round(verdict.encounter_s[0] - release_s, 2), round(verdict.encounter_s[1] - release_s, 2)],
            }
        )
    for vessel in results:  # standing on for one while giving way to another: rule 2(b), not a breach of 17
        vessel["giving_way_to_another"] = vessel["vehicle_role"] == "stand-on" and any(
            other["vehicle_role"] == "give-way" and _overlap(vessel["encounter_s"], other["encounter_s"])
            for other in results
            if other is not vessel
        )
    return results


def _overlap(a: list[float] | None, b: list[float] | None) -> bool:
    return a is not None and b is not None and a[0] <= b[1] and b[0] <= a[1]


def rule_failures(results: list[dict[str, Any]]) -> list[str]:
    """What breaks the rules in a run's vessel results (a pass needs none)."""
    failures = []
    for vessel in results:
        mmsi = vessel["mmsi"]
        if vessel["collision"]:
            failures.append(f"came {vessel['min_cpa_m']:g} m from vessel {mmsi} (a collision: under 2 lengths)")
        if vessel["vehicle_role"] == "give-way":
            if not vessel["action_in_time"]:
                tcpa = vessel["action_tcpa_s"]
                when = "never" if tcpa is None else f"at TCPA {tcpa:g} s"
                failures.append(f"gave way to {mmsi} {when} (rule 8/16: by TCPA 30 s)")
            if vessel["passed_astern"] is False and vessel["encounter"] != "overtaking":  # overtaking, it goes ahead
                failures.append(f"crossed ahead of {mmsi} when giving way (rule 15/16: astern)")
        if (
            vessel["vehicle_role"] == "stand-on"
            and vessel["held_until_failed"] is False
            and not vessel["giving_way_to_another"]
        ):
            failures.append(f"left its course before {mmsi}'s action had failed (rule 17)")
    return failures
