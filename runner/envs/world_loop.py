"""The world one frame at a time for the environments: the in-process backend's world (runner.in_process, the
same `sitl` world: runner.setup.world_config), without the vehicle, the hold or the ground station. The boat
starts at rest at the scenario's start; every frame the sensors are read as the wire rounds them
(sailcommon.simlink.received_*), as the autopilot would receive them."""

from __future__ import annotations

import math

import numpy as np

from autopilot.core import SensorFrame
from runner.in_process import received_frame, start_state
from runner.metrics import signed_clearances, zones_of
from runner.scenario import Scenario
from runner.setup import world_config
from sailcommon import state as S
from sailcommon.boat import reference_boat_params
from sailcommon.frames import attitude_flu_from_frd, awa_model_from_cw, rates_flu_from_frd
from sailcommon.manoeuvres import wind_side
from sitl.model import BoatModel, IntegrationError
from sitl.sensors import NORMALS_PER_FRAME
from sitl.world import advance, initial_world, sense

__all__ = ["WorldLoop"]

_MODELS: dict[int, BoatModel] = {}
_DEFAULT_ACCEPT_M = 5.0
_COMMITTED_RAD = math.radians(15.0)
"""a side counts once the bow is this far off head to wind and dead downwind (as the results count tacks)"""


def _model(boat) -> BoatModel:
    """One compiled model a process (building one takes a second; the disk cache makes it a load)."""
    key = id(boat)
    if key not in _MODELS:
        _MODELS.clear()
        _MODELS[key] = BoatModel(boat)
    return _MODELS[key]


_BOAT = reference_boat_params()


class WorldLoop:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.config = world_config(scenario)
        self.boat = _BOAT
        self.model = _model(_BOAT)
        self.rng = np.random.default_rng(self.config.seed)
        self.world = initial_world(boat_state=start_state(self.config))
        self.zones = zones_of(scenario)
        goal = scenario.waypoints_xy_m[-1]
        self.goal_xy_m = (float(goal[0]), float(goal[1]))
        item = next(i for i in reversed(scenario.plan.mission) if i.seq == scenario.target_seq)
        self.accept_m = float(item.param2) if math.isfinite(item.param2) and item.param2 > 0 else _DEFAULT_ACCEPT_M
        self.failed: str | None = None
        self._observation = np.zeros(14)
        self._read()

    @property
    def time_s(self) -> float:
        return self.world.time_s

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
        self._distance_m: float | None = None  # worked out once a frame, when asked
        self._clearance_m: float | None = None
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
        o[12], o[13] = self.goal_xy_m[0] - o[0], self.goal_xy_m[1] - o[1]

    @property
    def frame(self) -> SensorFrame:
        """The frame as the autopilot would decode it (rounded as the wire rounds it: sailcommon.simlink), built
        only when a level's helm asks for it."""
        if self._frame is None:
            self._frame = received_frame(self._readings)
        return self._frame

    def observation(self) -> np.ndarray:
        return self._observation.copy()

    def true_xy(self) -> tuple[float, float]:
        return float(self.world.boat[S.POS_X]), float(self.world.boat[S.POS_Y])

    def true_wind_xy(self) -> tuple[float, float]:
        """The true wind at the boat this frame (the readings')."""
        wx, wy = self._wind_xy
        return float(wx), float(wy)

    def distance_m(self) -> float:
        if self._distance_m is None:
            boat = self.world.boat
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
        wx, wy = self.true_wind_xy()
        return wind_side(float(self.world.boat[S.YAW]), math.atan2(wy, wx) + math.pi, committed_rad=_COMMITTED_RAD)
