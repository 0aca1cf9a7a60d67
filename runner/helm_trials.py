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
from sailcommon import state as S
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
    "Authority",
    "yaw_authority",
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
    course = states[:, S.YAW] + np.arctan2(states[:, S.SWAY], states[:, S.SURGE])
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
        final_speed_m_s=float(math.hypot(final[S.SURGE], final[S.SWAY])),
        trajectory=trajectory,
    )


@dataclasses.dataclass(frozen=True, slots=True)
class Authority:
    """Whether the helm could have stopped the boat's yaw, sample by sample along a trial."""

    beyond_share: float
    """share of the samples at which no rudder within the boost's limit, with the sheet where it is, eased
    out or hauled in, gives zero yaw acceleration: the sea and the sail turn the boat whatever the helm does"""
    demand_ratio_p95: float
    """95th percentile of |yaw acceleration with the rudder centred| over half the rudder's range of it"""


def yaw_authority(
    model: BoatModel,
    trajectory: Trajectory,
    *,
    wind_xy_m_s: tuple[float, float],
    wave: Wave,
    control: ControlParams | None = None,
    from_s: float = 30.0,
) -> Authority:
    """The yaw moment the sea needs against the most the rudder and sheet can give (issue 22, goal 2):
    at each sample after from_s, the model's yaw acceleration (its state as sailed, the rudder and the sail
    set to each of their extremes: the rudder at +-the boost's limit, the sheet where it is, hauled in
    and eased out to CTL's largest) is evaluated; the helm can hold the heading there only when zero lies
    between the least and the most of them. The rudder and sail are states of the model (their servos
    lag), so this is the authority the helm would have if it could set them at once: an upper bound."""
    control = control if control is not None else ControlParams()
    limit = max(control.rudder_limit_rad, control.rudder_boost_limit_rad)
    beyond, ratios = 0, []
    later = np.flatnonzero(trajectory.t_s >= from_s)
    for i in later:
        state = trajectory.states[i].copy()
        t_s = float(trajectory.t_s[i])
        sail_now = float(state[S.SAIL])
        side = 1.0 if sail_now >= 0 else -1.0

        def yaw_accel(rudder_rad: float, sail_rad: float, state=state, t_s=t_s) -> float:
            trial = state.copy()
            trial[S.RUDDER], trial[S.SAIL] = rudder_rad, sail_rad
            xdot = model.derivatives(
                t_s, trial, rudder_ref_rad=rudder_rad, sail_ref_rad=sail_rad, wind_xy_m_s=wind_xy_m_s, wave=wave
            )
            return float(xdot[11])

        centred = yaw_accel(0.0, sail_now)
        sails = (sail_now, 0.0, side * control.sail_max_rad)
        extremes = [yaw_accel(rudder, sail) for rudder in (-limit, limit) for sail in sails]
        if not min(extremes) <= 0.0 <= max(extremes):
            beyond += 1
        # extremes[0] and [3]: the rudder's two stops with the sheet where it is
        half_range = 0.5 * abs(extremes[3] - extremes[0])
        ratios.append(abs(centred) / max(half_range, 1e-9))
    return Authority(
        beyond_share=beyond / max(len(later), 1),
        demand_ratio_p95=float(np.percentile(ratios, 95)) if ratios else 0.0,
    )
