"""What one run leaves behind, whichever backend ran it: the truth at every frame, the
vehicle's reports (waypoints reached, re-plans, its plans and texts), how it ended."""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np

from sailcommon.frames import yaw_enu_from_ned
from sailcommon.gcslink import PlanReport
from sailcommon.simlink import TRUTH_FIELDS

__all__ = ["RunRecord", "TRUTH_COLUMNS", "column", "read_truth_log", "PlannedPath", "planned_path"]

TRUTH_COLUMNS = ("t_s", *TRUTH_FIELDS)
_INDEX = {name: index for index, name in enumerate(TRUTH_COLUMNS)}


def column(truth: np.ndarray, name: str) -> np.ndarray:
    return truth[:, _INDEX[name]]


@dataclasses.dataclass(frozen=True, slots=True)
class PlannedPath:
    t_s: float
    """sensor time of the plan's start"""
    xy_m: np.ndarray
    """(K, 2) where the plan starts (where the vehicle put itself when it asked), then the corners ahead and,
    when the message had room (autopilot.telemetry.plan_corners: PLAN_POINTS points), the plan's end; local
    metres East, North of the scenario's home"""
    course_rad: np.ndarray | None = None
    """(K,) the course the plan holds leaving each point (world frame, counter-clockwise from East); None:
    the direction to the next point (the last point's: that of the last leg)"""
    speed_m_s: np.ndarray | None = None
    """(K,) the plan's speed over the leg leaving each point, which times its corners; None: not known"""


MAX_KEPT_PLANS = 2000
"""plans a run record keeps at least (every one of a run under about 3 h at 5-s re-plans)"""


@dataclasses.dataclass(slots=True, kw_only=True)
class RunRecord:
    backend: str
    truth: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, len(TRUTH_COLUMNS))))
    """(frames, len(TRUTH_COLUMNS)) rows of sitl's truth log, simulated time from the start of the world"""
    release_s: float = 0.0
    """when the boat was released (armed): the run's time zero"""
    end_s: float | None = None
    """when the run ended: the target reached, or the time limit"""
    reached: list[tuple[float, int]] = dataclasses.field(default_factory=list)
    """(sensor time s, mission seq) of every MISSION_ITEM_REACHED"""
    plan_reports: list[PlanReport] = dataclasses.field(default_factory=list)
    plans: list[PlannedPath] = dataclasses.field(default_factory=list)
    """the plans flown, the newest MAX_KEPT_PLANS of them (add_plan)"""
    plans_dropped: int = 0
    """plans flown before those: a run over a few hours keeps only its newest (the record stays bounded)"""
    texts: list[str] = dataclasses.field(default_factory=list)
    vessel_truth: np.ndarray = dataclasses.field(default_factory=lambda: np.empty((0, 6)))
    """the other vessels' truth (runner.traffic_metrics.VESSEL_TRUTH_COLUMNS), when the scenario has any"""
    vehicle_origin_xy_m: tuple[float, float] = (0.0, 0.0)
    """the origin of the vehicle's local frame (its first GPS fix) in the scenario's frame"""
    error: str | None = None
    wall_time_s: float = 0.0

    def add_plan(self, plan: PlannedPath) -> None:
        """Keep a plan flown. Past MAX_KEPT_PLANS (about 3 h of 5-s re-plans) the oldest goes: a day-long soak
        keeps a bounded record, and the plan-tracking metrics and the figure cover its newest plans."""
        self.plans.append(plan)
        if len(self.plans) > 2 * MAX_KEPT_PLANS:  # trimmed in halves: a list's front is slow to pop
            self.plans_dropped += len(self.plans) - MAX_KEPT_PLANS
            del self.plans[: len(self.plans) - MAX_KEPT_PLANS]


def read_truth_log(path: Path) -> np.ndarray:
    """sitl --truth-log FILE.csv -> the rows (values written with repr: exact)."""
    with path.open(newline="", encoding="utf-8") as file:
        rows = list(csv.reader(file))
    if not rows or tuple(rows[0]) != TRUTH_COLUMNS:
        raise ValueError(f"{path}: not a sitl truth log (header {rows[0] if rows else None!r})")
    return np.array([[float(v) for v in row] for row in rows[1:]], dtype=float).reshape(-1, len(TRUTH_COLUMNS))


def read_traffic_truth(path: Path, mmsis: tuple[int, ...]) -> np.ndarray:
    """sitl --traffic-truth FILE.csv -> rows (t_s, vessel index, x_m, y_m, course_rad, speed_m_s), the index
    by each MMSI's place in mmsis (the scenario's order)."""
    index = {mmsi: i for i, mmsi in enumerate(mmsis)}
    with path.open(newline="", encoding="utf-8") as file:
        rows = list(csv.reader(file))
    if not rows or rows[0][:6] != ["t_s", "mmsi", "x_m", "y_m", "course_rad", "speed_m_s"]:
        raise ValueError(f"{path}: not a sitl traffic truth log (header {rows[0] if rows else None!r})")
    table = [
        (float(r[0]), float(index[int(r[1])]), float(r[2]), float(r[3]), float(r[4]), float(r[5]))
        for r in rows[1:]
        if int(r[1]) in index
    ]
    return np.array(table, dtype=float).reshape(-1, 6)


def planned_path(message, *, offset_xy_m: tuple[float, float]) -> PlannedPath:
    """TRAJECTORY_REPRESENTATION_WAYPOINTS (local NED of the vehicle's origin) -> the scenario's frame."""
    count = int(message.valid_points)
    xy = np.array(
        [(message.pos_y[i] + offset_xy_m[0], message.pos_x[i] + offset_xy_m[1]) for i in range(count)], dtype=float
    ).reshape(-1, 2)
    course = np.array([yaw_enu_from_ned(message.pos_yaw[i]) for i in range(count)])  # pos_yaw: compass rad
    speed = np.array([math.hypot(message.vel_x[i], message.vel_y[i]) for i in range(count)])
    return PlannedPath(t_s=message.time_usec * 1e-6, xy_m=xy, course_rad=course, speed_m_s=speed)
