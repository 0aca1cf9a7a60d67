"""The world one frame at a time for the environments: the in-process backend's world (runner.in_process, the
same `sitl` world: runner.setup.world_config), without the vehicle, the hold or the ground station. The boat
starts at rest at the scenario's start.

Two ways through a frame, with the same numbers:
- `WorldLoop` steps `sitl.world` itself (advance, then sense) and builds the frame the autopilot would decode
  (rounded as the wire rounds it: sailcommon.simlink) when a level's helm asks for it;
- `LeanWorld` (the raw level, which has no helm) steps the same transition in plain floats: the GPS fix kept in
  local metres (no geodesy: the observation is local), no battery monitor, the standard-normal draws taken many
  frames at a time from the same generator (the same stream). It is what makes a raw step fast (benchmarks/
  env.py), and tests/test_envs.py holds it to `WorldLoop`'s observations and truth over a gusty, wavy run."""

from __future__ import annotations

import functools
import math

import numpy as np

from autopilot.core import SensorFrame
from runner.in_process import received_frame, start_state
from runner.metrics import signed_clearances, zones_of
from runner.optimal_route import scenario_marks
from runner.scenario import Scenario
from runner.setup import scenario_parameter_table, world_config
from sailcommon import state as S
from sailcommon.angles import wrap_pi
from sailcommon.boat import reference_boat_params
from sailcommon.frames import (
    attitude_flu_from_frd,
    awa_model_from_cw,
    rates_flu_from_frd,
    wind_vector_toward_enu,
    yaw_ned_from_enu,
)
from sailcommon.manoeuvres import wind_side
from sitl.environment import mean_wind
from sitl.model import BoatModel, IntegrationError
from sitl.sensors import NORMALS_PER_FRAME, wind_sensor_reading, world_velocity_enu
from sitl.world import advance, initial_world, sense

__all__ = ["WorldLoop", "LeanWorld"]

_COMMITTED_RAD = math.radians(15.0)
"""a side counts once the bow is this far off head to wind and dead downwind (as the results count tacks)"""
_DRAW_FRAMES = 512
"""the lean world's draws come this many frames at a time (one call to the generator instead of 512)"""


_BOAT = reference_boat_params()


@functools.cache
def _model() -> BoatModel:
    """One compiled model a process (building one takes a second; the disk cache makes it a load)."""
    return BoatModel(_BOAT)


class _ScenarioWorld:
    """What both ways share: the scenario's target, zones and seed, and the truth asked of a frame."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.config = world_config(scenario)
        self.params = scenario_parameter_table(scenario)
        """the vehicle's parameters as the scenario sets them (the helm's, the reward's margin)"""
        self.boat = _BOAT
        self.model = _model()
        self.rng = np.random.default_rng(self.config.seed)
        self.zones = zones_of(scenario)
        self.marks = scenario_marks(scenario)
        """the waypoints up to the target with their acceptance radii (NAV_ACCEPT_M where none is given)"""
        self.goal_xy_m = self.marks[-1].xy_m
        self.accept_m = self.marks[-1].acceptance_m
        self.failed: str | None = None
        self._observation = np.zeros(14)
        self._wind_xy = (0.0, 0.0)
        self._distance_m: float | None = None
        self._clearance_m: float | None = None

    @property
    def state(self) -> np.ndarray:  # pragma: no cover - each way's
        raise NotImplementedError

    def observation(self, dtype: type = np.float64) -> np.ndarray:
        """This frame's observation (a copy, of dtype)."""
        return self._observation.astype(dtype)

    def true_xy(self) -> tuple[float, float]:
        boat = self.state
        return float(boat[S.POS_X]), float(boat[S.POS_Y])

    def true_wind_xy(self) -> tuple[float, float]:
        """The true wind at the boat this frame (the readings')."""
        wx, wy = self._wind_xy
        return float(wx), float(wy)

    def distance_m(self) -> float:
        if self._distance_m is None:  # worked out once a frame, when asked
            boat = self.state
            self._distance_m = math.hypot(boat[S.POS_X] - self.goal_xy_m[0], boat[S.POS_Y] - self.goal_xy_m[1])
        return self._distance_m

    def reached(self) -> bool:
        return self.distance_m() <= self.accept_m

    def clearance_m(self) -> float:
        if not self.zones:
            return math.inf
        if self._clearance_m is None:
            self._clearance_m = float(signed_clearances(np.array([self.true_xy()]), self.zones)[0])
        return self._clearance_m

    def hit(self) -> bool:
        return self.clearance_m() < 0.0

    def wind_side(self) -> int:
        """The side of the wind the bow is on (sailcommon.manoeuvres.wind_side; 0 head to wind or dead
        downwind)."""
        wx, wy = self._wind_xy
        return wind_side(float(self.state[S.YAW]), math.atan2(wy, wx) + math.pi, committed_rad=_COMMITTED_RAD)

    def _target(self) -> None:
        o = self._observation
        o[12], o[13] = self.goal_xy_m[0] - o[0], self.goal_xy_m[1] - o[1]
        self._distance_m = self._clearance_m = None


class WorldLoop(_ScenarioWorld):
    """`sitl.world` frame by frame, and the autopilot's frame of it (for the levels with a helm)."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        self.world = initial_world(boat_state=start_state(self.config))
        self._read()

    @property
    def time_s(self) -> float:
        return self.world.time_s

    @property
    def state(self) -> np.ndarray:
        return self.world.boat

    def advance(self, *, rudder_rad: float, sail_rad: float) -> None:
        if self.failed is not None:
            return
        try:
            self.world = advance(
                self.world,
                model=self.model,
                wind=self.config.wind,
                wave=self.config.wave,
                sensors=self.config.sensors,
                rudder_rad=rudder_rad,
                sail_rad=sail_rad,
                normals=self._normals,
            )
        except IntegrationError as err:
            self.failed = f"the simulation failed at t={self.world.time_s:.1f} s: {err}"
            return
        self._read()

    def _read(self) -> None:
        """The frame's readings (and the draws the next advance uses, as runner.in_process draws them)."""
        self._normals = self.rng.standard_normal(NORMALS_PER_FRAME)
        readings = sense(
            self.world,
            wind=self.config.wind,
            sensors=self.config.sensors,
            frame=self.config.home,
            normals=self._normals,
        )
        self._readings = readings
        self._frame: SensorFrame | None = None
        self._wind_xy = readings.wind_xy_m_s
        o = self._observation
        if readings.gps is not None:
            # The fix in local metres: where the receiver put itself (the boat and its error), which its latitude
            # and longitude say to the wire's 1e-7 deg (about 1 cm): no geodesy back again every frame.
            boat, error = self.world.boat, self.world.gps_error
            o[0], o[1] = boat[S.POS_X] + error.east_m, boat[S.POS_Y] + error.north_m
            o[2], o[3] = readings.gps.east_m_s, readings.gps.north_m_s
        a = readings.attitude
        o[4], o[5], o[6] = attitude_flu_from_frd(a.roll_rad, a.pitch_rad, a.yaw_ned_rad)
        o[7], o[8], o[9] = rates_flu_from_frd(a.roll_rate_rad_s, a.pitch_rate_rad_s, a.yaw_rate_rad_s)
        if readings.wind is not None:
            o[10], o[11] = awa_model_from_cw(readings.wind.awa_cw_rad), readings.wind.aws_m_s
        self._target()

    @property
    def frame(self) -> SensorFrame:
        """The frame as the autopilot would decode it, built only when a level's helm asks for it."""
        if self._frame is None:
            self._frame = received_frame(self._readings)
        return self._frame


class LeanWorld(_ScenarioWorld):
    """`sitl.world`'s advance and sense for the raw level, in plain floats (the module's docstring says what is
    left out). Every formula is sitl's own, in sitl's order of operations, so the numbers are the same."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        config = self.config
        sensors, wind = config.sensors, config.wind
        self._boat = start_state(config)
        self._time_us = 0
        self._frame_index = 0
        self._boom_side: int | None = None
        self._next_step_s: float | None = None
        self._gust_speed_m_s = self._gust_direction_rad = 0.0
        self._gps_east_m = self._gps_north_m = 0.0
        self._period_us = sensors.frame_period_us
        dt_s = self._period_us * 1e-6
        self._dt_s = dt_s
        self._gps_every = sensors.every_frames(sensors.gps_rate_hz)
        self._wind_every = sensors.every_frames(sensors.wind_rate_hz)
        # sitl.environment.step_gusts and sitl.sensors.step_gps_error, their constants once
        decay = math.exp(-dt_s / wind.gust_tau_s)
        spread = math.sqrt(max(0.0, 1.0 - decay * decay))
        self._gust_decay, self._gust_speed_k, self._gust_direction_k = (
            decay,
            wind.gust_sigma_m_s * spread,
            wind.gust_direction_sigma_rad * spread,
        )
        decay = math.exp(-dt_s / sensors.gps_position_tau_s)
        self._gps_decay = decay
        self._gps_k = sensors.gps_position_sigma_m * math.sqrt(max(0.0, 1.0 - decay * decay))
        self._draws: list[list[float]] = []
        self._draw = 0
        self._read()

    @property
    def time_s(self) -> float:
        return self._time_us * 1e-6

    @property
    def state(self) -> np.ndarray:
        return self._boat

    def advance(self, *, rudder_rad: float, sail_rad: float) -> None:
        if self.failed is not None:
            return
        n = self._normals
        t_s = self._time_us * 1e-6
        try:
            result = self.model.advance(
                t_s,
                self._boat,
                self._dt_s,
                rudder_ref_rad=rudder_rad,
                sail_ref_rad=sail_rad,
                wind_xy_m_s=self._wind_xy,  # sense's, at this frame's time and gusts (sitl.world.advance's own)
                wave=self.config.wave,
                boom_side=self._boom_side,
                first_step_s=self._next_step_s,
            )
        except IntegrationError as err:
            self.failed = f"the simulation failed at t={t_s:.1f} s: {err}"
            return
        self._boat, self._boom_side, self._next_step_s = result.state, result.boom_side, result.next_step_s
        self._time_us += self._period_us
        self._frame_index += 1
        decay = self._gust_decay
        self._gust_speed_m_s = decay * self._gust_speed_m_s + self._gust_speed_k * n[0]
        self._gust_direction_rad = decay * self._gust_direction_rad + self._gust_direction_k * n[1]
        decay = self._gps_decay
        self._gps_east_m = decay * self._gps_east_m + self._gps_k * n[2]
        self._gps_north_m = decay * self._gps_north_m + self._gps_k * n[3]
        self._read()

    def _read(self) -> None:
        """sitl.world.sense's readings, straight into the observation."""
        if self._draw == len(self._draws):
            self._draws = self.rng.standard_normal((_DRAW_FRAMES, NORMALS_PER_FRAME)).tolist()
            self._draw = 0
        n = self._normals = self._draws[self._draw]
        self._draw += 1
        sensors, boat, o = self.config.sensors, self._boat, self._observation
        t_s = self._time_us * 1e-6
        speed, toward = mean_wind(self.config.wind, t_s)  # (sitl.environment.true_wind_xy, on the floats)
        speed = max(0.0, speed + self._gust_speed_m_s)
        toward += self._gust_direction_rad
        self._wind_xy = wind_xy = wind_vector_toward_enu(speed, toward)
        index = self._frame_index
        if index % self._gps_every == 0:
            o[0], o[1] = boat[S.POS_X] + self._gps_east_m, boat[S.POS_Y] + self._gps_north_m
            east, north, _ = world_velocity_enu(boat)
            sigma = sensors.gps_velocity_sigma_m_s
            o[2], o[3] = east + sigma * n[5], north + sigma * n[4]
        if index % self._wind_every == 0:
            awa_cw, o[11] = wind_sensor_reading(boat, wind_xy, sensors, n[13], n[14])
            o[10] = awa_model_from_cw(awa_cw)
        a, h, w = sensors.attitude_sigma_rad, sensors.heading_sigma_rad, sensors.rate_sigma_rad_s
        yaw_ned = wrap_pi(yaw_ned_from_enu(boat[S.YAW]) + h * n[9])
        o[4], o[5], o[6] = attitude_flu_from_frd(boat[S.ROLL] + a * n[7], -boat[S.PITCH] + a * n[8], yaw_ned)
        o[7], o[8], o[9] = rates_flu_from_frd(
            boat[S.ROLL_RATE] + w * n[10], -boat[S.PITCH_RATE] + w * n[11], -boat[S.YAW_RATE] + w * n[12]
        )
        self._target()
