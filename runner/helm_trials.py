"""Helm trials: the closed loop's manoeuvres, measured the same way by the benchmark and the tests.

A boat settles for `settle_s` on a course with the true wind `from_twa_deg` off its port bow (5 m/s by
default, waves travelling with the wind), then the course reference steps to the new course. What is
judged is the course through the water (heading plus leeway: what the helm holds and the planner plans):

- settle: the time after the step from which the course stays within `tolerance_deg` for good
  (inf when it never does);
- RMS course error over the last `rms_window_s` of the trial;
- the share of the time the rudder command sits at or past its normal limit (CTL_RUDMAX_RAD, within
  0.1 deg; past it only while the rudder boost is on);
- the boom crossings (tacks and gybes) during the trial.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from autopilot.control.params import ControlParams
from runner.closed_loop import ClosedLoop, LoopState, Trajectory, start_state
from runner.polar_tool import wind_for
from sitl.model import CALM_WATER, BoatModel, Wave

__all__ = [
    "Sea",
    "SEAS",
    "TrialResult",
    "course_error_deg",
    "settle_time_s",
    "manoeuvre",
    "hold_course",
    "new_course_rad",
]


@dataclasses.dataclass(frozen=True, slots=True)
class Sea:
    name: str
    amplitude_m: float
    length_m: float

    def wave(self, wind_xy_m_s: tuple[float, float]) -> Wave:
        if self.amplitude_m <= 0.0:
            return CALM_WATER
        return Wave(
            length_m=self.length_m,
            direction_rad=math.atan2(wind_xy_m_s[1], wind_xy_m_s[0]),
            amplitude_m=self.amplitude_m,
        )


SEAS = (
    Sea("calm", 0.0, 100.0),
    Sea("0.5 m x 100 m (the paper's)", 0.5, 100.0),
    Sea("0.5 m x 20 m (steep)", 0.5, 20.0),
)


@dataclasses.dataclass(frozen=True, slots=True)
class TrialResult:
    settle_s: float
    rms_course_error_deg: float
    rudder_at_limit: float
    """share of the trial's control intervals with the rudder command at its limit"""
    boom_crossings: int
    final_speed_m_s: float
    trajectory: Trajectory


def course_error_deg(states: np.ndarray, ref_rad: float) -> np.ndarray:
    """|course through the water - ref| in degrees, wrapped to [0, 180]."""
    course = states[:, 5] + np.arctan2(states[:, 7], states[:, 6])
    return np.degrees(np.abs(np.remainder(course - ref_rad + math.pi, 2 * math.pi) - math.pi))


def new_course_rad(from_twa_deg: float, to_twa_deg: float, *, other_side: bool) -> float:
    """The course that puts the wind to_twa_deg off the bow, from a boat on yaw 0 with the wind
    from_twa_deg off its port bow: on the same side (bear away or head up), or on the other (a tack
    when both are below 90 deg, a gybe when both are above)."""
    wind_from = math.radians(from_twa_deg)
    to = math.radians(to_twa_deg)
    return wind_from + to if other_side else wind_from - to


def _start_sail_rad(twa_deg: float) -> float:
    """A sheet near the trim for the course (half the true wind angle), so the start settles quickly."""
    return min(max(math.radians(twa_deg) / 2.0, 0.3), 1.4)


def settle_time_s(trajectory: Trajectory, ref_rad: float, tolerance_deg: float = 5.0) -> float:
    """From the trajectory's start, when the course through the water is within tolerance_deg of ref_rad
    for good (inf: it is not at the end)."""
    error = course_error_deg(trajectory.states, ref_rad)
    outside = np.flatnonzero(error >= tolerance_deg)
    if outside.size == 0:
        return 0.0
    if outside[-1] == len(error) - 1:
        return math.inf
    return float(trajectory.t_s[outside[-1] + 1] - trajectory.t_s[0])


def _settled(
    model: BoatModel, *, from_twa_deg: float, tws_m_s: float, sea: Sea, control: ControlParams | None, settle_s: float
) -> tuple[ClosedLoop, LoopState]:
    wind = wind_for(twa_rad=math.radians(from_twa_deg), tws_m_s=tws_m_s)
    loop = ClosedLoop(model, wind_xy_m_s=wind, wave=sea.wave(wind), control=control)
    start = loop.initial(start_state(speed_m_s=0.5, sail_rad=_start_sail_rad(from_twa_deg)))
    return loop, loop.run(start, duration_s=settle_s, heading_ref_rad=0.0).final


def manoeuvre(
    model: BoatModel,
    *,
    from_twa_deg: float,
    to_twa_deg: float,
    other_side: bool = False,
    sea: Sea = SEAS[0],
    tws_m_s: float = 5.0,
    control: ControlParams | None = None,
    settle_s: float = 100.0,
    duration_s: float = 90.0,
    rms_window_s: float = 30.0,
    tolerance_deg: float = 5.0,
) -> TrialResult:
    loop, settled = _settled(
        model, from_twa_deg=from_twa_deg, tws_m_s=tws_m_s, sea=sea, control=control, settle_s=settle_s
    )
    ref = new_course_rad(from_twa_deg, to_twa_deg, other_side=other_side)
    trajectory = loop.run(settled, duration_s=duration_s, heading_ref_rad=ref)
    return _result(loop, trajectory, ref, rms_window_s=rms_window_s, tolerance_deg=tolerance_deg)


def hold_course(
    model: BoatModel,
    *,
    twa_deg: float,
    sea: Sea,
    tws_m_s: float = 5.0,
    control: ControlParams | None = None,
    duration_s: float = 150.0,
    rms_window_s: float = 60.0,
) -> TrialResult:
    """Start on the course and hold it; RMS error over the last rms_window_s."""
    wind = wind_for(twa_rad=math.radians(twa_deg), tws_m_s=tws_m_s)
    loop = ClosedLoop(model, wind_xy_m_s=wind, wave=sea.wave(wind), control=control)
    sail = min(max(math.radians(twa_deg) / 2.0, 0.3), 1.4)
    trajectory = loop.run(
        loop.initial(start_state(speed_m_s=0.5, sail_rad=sail)), duration_s=duration_s, heading_ref_rad=0.0
    )
    return _result(loop, trajectory, 0.0, rms_window_s=rms_window_s, tolerance_deg=10.0)


def _result(
    loop: ClosedLoop, trajectory: Trajectory, ref_rad: float, *, rms_window_s: float, tolerance_deg: float
) -> TrialResult:
    error = course_error_deg(trajectory.states, ref_rad)
    window = trajectory.t_s >= trajectory.t_s[-1] - rms_window_s
    at_limit = np.abs(trajectory.rudder_ref_rad[:-1]) >= loop.control.rudder_limit_rad - math.radians(0.1)
    final = trajectory.states[-1]
    return TrialResult(
        settle_s=settle_time_s(trajectory, ref_rad, tolerance_deg),
        rms_course_error_deg=float(np.sqrt(np.mean(error[window] ** 2))),
        rudder_at_limit=float(np.mean(at_limit)),
        boom_crossings=len(trajectory.boom_flip_times_s),
        final_speed_m_s=float(math.hypot(final[6], final[7])),
        trajectory=trajectory,
    )
