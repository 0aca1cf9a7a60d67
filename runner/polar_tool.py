"""Measure the boat's polar by sailing the 6-DoF model with the autopilot's inner loop.

For each true wind speed and each true wind angle (0-180 degrees), the boat
starts on that course with the sail trimmed by the sail law, the heading
controller holds the course, and after a settling time the speed, heel and
leeway are averaged over a window. The angle is that of the course through the water (the heading controller
holds the course, heading plus leeway), which is what a planner needs. A
point is

- `stalled` when the boat cannot make way on that course (in irons),
- `unsteady` when the course is not held or the speed still swings,
- `ok` otherwise.

Pure: a function of the model, the control parameters and the grid; the CLI
in `runner.polar_cli` prints and writes the results.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from collections.abc import Iterable, Sequence

import numpy as np

from autopilot.control.params import ControlParams
from autopilot.control.sail_law import sail_reference_rad
from runner.closed_loop import ClosedLoop, start_state
from sailcommon import state as S
from sailcommon.frames import wind_vector_toward_enu
from sailcommon.polar import Polar
from sitl.dynamics import FLOAT_OPS, apparent_wind
from sitl.model import BoatModel

__all__ = ["PolarPoint", "PolarSettings", "measure_point", "measure_polar", "to_polar", "points_to_csv"]

CSV_COLUMNS = (
    "twa_deg",
    "tws_m_s",
    "speed_m_s",
    "heel_deg",
    "leeway_deg",
    "vmg_m_s",
    "course_error_deg",
    "speed_spread_m_s",
    "status",
)


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class PolarSettings:
    settle_s: float = 240.0
    """simulated time before averaging (sail winch and surge are slow: ~10-15 s time constants)"""
    average_s: float = 60.0
    """averaging window"""
    stalled_speed_fraction: float = 0.02
    """a mean speed below this fraction of the true wind speed counts as stalled"""
    course_tolerance_deg: float = 5.0
    """RMS course error above which the course is not held steadily (unsteady)"""
    lost_course_deg: float = 20.0
    """RMS course error above which the boat cannot sail this course at all (stalled: in irons)"""
    speed_spread_fraction: float = 0.05
    """(max - min) / mean speed in the window above which the speed is unsteady"""

    def __post_init__(self) -> None:
        if not (self.settle_s >= 0 and self.average_s > 0):
            raise ValueError("settle_s must be >= 0 and average_s > 0")


@dataclasses.dataclass(frozen=True, slots=True)
class PolarPoint:
    twa_deg: float
    tws_m_s: float
    speed_m_s: float
    heel_deg: float
    leeway_deg: float
    course_error_deg: float
    speed_spread_m_s: float
    status: str

    @property
    def vmg_m_s(self) -> float:
        """Velocity made good toward (positive) or away from (negative) the wind."""
        return self.speed_m_s * math.cos(math.radians(self.twa_deg))


def wind_for(*, twa_rad: float, tws_m_s: float, heading_rad: float = 0.0) -> tuple[float, float]:
    """True wind vector (blowing toward) that comes from twa_rad off the port bow of a boat heading heading_rad."""
    return wind_vector_toward_enu(tws_m_s, heading_rad + twa_rad + math.pi)


def measure_point(
    model: BoatModel, *, twa_deg: float, tws_m_s: float, control: ControlParams, settings: PolarSettings
) -> PolarPoint:
    twa_rad = math.radians(twa_deg)
    wind = wind_for(twa_rad=twa_rad, tws_m_s=tws_m_s)
    loop = ClosedLoop(model, wind_xy_m_s=wind, control=control)
    # Start moving at a fraction of the wind speed with the sail already trimmed,
    # so the settling time is spent converging, not accelerating from rest.
    initial = start_state(speed_m_s=0.1 * tws_m_s)
    _, _, awa, aws = apparent_wind(
        FLOAT_OPS, yaw=0.0, vel_x=initial[S.SURGE], vel_y=0.0, wind_x=wind[0], wind_y=wind[1]
    )
    initial[S.SAIL] = sail_reference_rad(
        apparent_wind_angle_rad=awa,
        apparent_wind_speed_m_s=aws,
        sail_stretching=model.params.sail_stretching,
        params=control,
    )
    state = loop.initial(initial)
    state = loop.run(state, duration_s=settings.settle_s, heading_ref_rad=0.0).final
    window = loop.run(state, duration_s=settings.average_s, heading_ref_rad=0.0).states[1:]
    u, v = window[:, 6], window[:, 7]
    speed = np.hypot(u, v)
    mean_speed = float(speed.mean())
    # The controller holds the course through the water (its integral acts on
    # heading error minus leeway), so the polar is indexed by that course.
    course_rad = window[:, 5] + np.arctan2(v, u)
    course_error = np.remainder(course_rad + math.pi, 2 * math.pi) - math.pi
    course_error_deg = float(np.degrees(np.sqrt(np.mean(course_error**2))))
    made_good_m_s = float(np.mean(speed * np.cos(course_error)))
    spread = float(speed.max() - speed.min())
    # Wind from port: the boat heels to starboard (roll > 0) and slips to starboard (v < 0).
    heel_deg = float(np.degrees(np.mean(window[:, 3])))
    leeway_deg = float(np.degrees(np.mean(-np.arctan2(v, np.maximum(np.abs(u), 1e-9)))))
    if made_good_m_s < settings.stalled_speed_fraction * tws_m_s or course_error_deg > settings.lost_course_deg:
        status = "stalled"
    elif course_error_deg > settings.course_tolerance_deg or spread > settings.speed_spread_fraction * mean_speed:
        status = "unsteady"
    else:
        status = "ok"
    return PolarPoint(
        twa_deg=twa_deg,
        tws_m_s=tws_m_s,
        speed_m_s=mean_speed,
        heel_deg=heel_deg,
        leeway_deg=leeway_deg,
        course_error_deg=course_error_deg,
        speed_spread_m_s=spread,
        status=status,
    )


def measure_polar(
    model: BoatModel,
    *,
    tws_m_s: Sequence[float],
    twa_step_deg: float = 5.0,
    control: ControlParams | None = None,
    settings: PolarSettings | None = None,
) -> list[PolarPoint]:
    control = control if control is not None else ControlParams()
    settings = settings if settings is not None else PolarSettings()
    if not (0 < twa_step_deg <= 90 and math.isclose(180.0 / twa_step_deg, round(180.0 / twa_step_deg))):
        raise ValueError(f"twa_step_deg must divide 180 evenly, got {twa_step_deg}")
    angles = np.linspace(0.0, 180.0, int(round(180.0 / twa_step_deg)) + 1)
    return [
        measure_point(model, twa_deg=float(a), tws_m_s=float(w), control=control, settings=settings)
        for w in tws_m_s
        for a in angles
    ]


def to_polar(points: Iterable[PolarPoint]) -> Polar:
    """The measured points as a Polar table; a stalled point sails at 0 (the no-go zone)."""
    points = list(points)
    twa = sorted({p.twa_deg for p in points})
    tws = sorted({p.tws_m_s for p in points})
    table = np.zeros((len(twa), len(tws)))
    for p in points:
        table[twa.index(p.twa_deg), tws.index(p.tws_m_s)] = 0.0 if p.status == "stalled" else p.speed_m_s
    return Polar(twa_rad=np.radians(twa), tws_m_s=np.array(tws, dtype=float), speed_m_s=table)


def points_to_csv(points: Iterable[PolarPoint]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for p in points:
        writer.writerow(
            [
                f"{p.twa_deg:g}",
                f"{p.tws_m_s:g}",
                f"{p.speed_m_s:.4f}",
                f"{p.heel_deg:.2f}",
                f"{p.leeway_deg:.2f}",
                f"{p.vmg_m_s:.4f}",
                f"{p.course_error_deg:.2f}",
                f"{p.speed_spread_m_s:.4f}",
                p.status,
            ]
        )
    return buffer.getvalue()
