"""Gymnasium environments on the faithful model (issue 27): the world `sitl` simulates (`sitl.world`: the
6-DoF boat, wind, gusts, waves, sensor noise), seen through the boat's sensors, steered at one of three levels.

- `SailRaw-v0`: the raw boat. Action (2,) in [-1, 1]: the rudder reference (x the rudder's limit, positive:
  the rudder's positive angle, docs/boat-model.md) and the sheet (-1 hauled in to +1 eased out to the sail's
  limit), held for one step.
- `SailHeading-v0`: a heading reference. Action (1,) in [-1, 1]: the heading x pi rad, ENU (counter-clockwise
  from East); the vehicle's own estimator, heading controller and sail law (autopilot.core) steer to it.
- `SailPlan-v0`: a course plan. Action (3,) in [-1, 1]: three courses (x pi rad, ENU) for the next three
  steps; the first is sailed this step, the safety layer (autopilot.safety) checking the whole plan against the
  scenario's obstacles and fence, and the helm steering the course it leaves.

One step is `step_s` of simulated time (0.1 s, one frame, at the raw level; 1 s and 5 s at the others).

**Observation** (float32, what the sensors give, as the autopilot receives it; units in the names):

| index | name | unit |
|---|---|---|
| 0, 1 | GPS position East, North of home (the last fix; 5 Hz) | m |
| 2, 3 | GPS velocity East, North | m/s |
| 4, 5, 6 | roll, pitch (ENU/FLU), heading (ENU, counter-clockwise from East) | rad |
| 7, 8, 9 | roll, pitch, yaw rates (FLU) | rad/s |
| 10, 11 | apparent wind angle (where it comes from, 0 ahead, positive from port), speed (the last reading; 5 Hz) | rad, m/s |
| 12, 13 | the target: East, North of the boat's GPS position | m |

`info` holds the truth: `state` (the 14-state vector, sailcommon.state), `true_wind_xy_m_s`, `time_s`,
`distance_m` (true, to the target), `clearance_m` (to the nearest obstacle or fence edge; inf without),
`tacks`.

**Scenario**: the constructor's `scenario=` and reset's `options={"scenario": ...}` take a scenario file
(docs/scenarios.md), its text, its keys as a mapping (`{"environment": {"wind_from": "5@270"}, "waypoints":
[{"x_m": 0, "y_m": 100}]}`: checked as a file is) or a runner.scenario.Scenario; reset's `seed` seeds the world
(sensor noise, gusts) as a scenario's seed does.

**Reward** (`SailEnv.reward`; replace it with a gymnasium.Wrapper): the metres made toward the target this
step, less 10 for each metre of clearance below the margin (the constructor's `clearance_margin_m`: by default
the vehicle's FENCE_MARGIN as the scenario's parameters set it, 5 m by default, the margin its safety layer
keeps; or the scenario's `min_clearance_m` where that is larger), less 2 a tack; +100 on reaching it (terminated), -100 on hitting an obstacle or leaving the
fence (terminated). Truncated at the scenario's `max_sim_time_s`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from runner.scenario import Scenario, ScenarioError, load_scenario, parse_scenario
from sailcommon import state as S

__all__ = ["SailEnv", "RawSailEnv", "HeadingSailEnv", "PlanSailEnv", "OBSERVATION_NAMES"]

OBSERVATION_NAMES = (
    "gps_east_m",
    "gps_north_m",
    "gps_velocity_east_m_s",
    "gps_velocity_north_m_s",
    "roll_rad",
    "pitch_rad",
    "heading_enu_rad",
    "roll_rate_rad_s",
    "pitch_rate_rad_s",
    "yaw_rate_rad_s",
    "apparent_wind_angle_rad",
    "apparent_wind_speed_m_s",
    "target_east_m",
    "target_north_m",
)
DEFAULT_SCENARIO = """
name = "beam reach to a mark"
[environment]
wind_from = "5@270"
[start]
yaw_deg = 90.0
[[waypoints]]
x_m = 0.0
y_m = 100.0
acceptance_radius_m = 5.0
[run]
max_sim_time_s = 300
"""
ScenarioLike = str | Path | Scenario | Mapping[str, Any] | None
"""a scenario file, its text, its keys (the file's tables as a mapping), a Scenario, or None (DEFAULT_SCENARIO)"""
_REACHED_BONUS = 100.0
_HIT_PENALTY = 100.0
_CLEARANCE_WEIGHT = 10.0
_TACK_PENALTY = 2.0


class SailEnv(gym.Env):
    """The world of a scenario (a file, its text, or the default beam reach), one boat, a level's action."""

    metadata = {"render_modes": ["rgb_array", "rerun"], "render_fps": 10}  # noqa: RUF012  (Gymnasium's own attribute)
    step_s: float = 0.1
    _world = "WorldLoop"
    """the way through a frame (runner.envs.world_loop): the levels with a helm need the autopilot's frame"""

    def __init__(
        self,
        scenario: ScenarioLike = None,
        *,
        step_s: float | None = None,
        render_mode: str | None = None,
        rerun_sink: str | None = None,
        clearance_margin_m: float | None = None,
    ) -> None:
        """rerun_sink: where render_mode "rerun" records (sailcommon.recording: "save:FILE", "spawn" (the
        default: a viewer), "connect:URL"). clearance_margin_m: the reward's margin (the module's docstring;
        None: FENCE_MARGIN)."""
        if clearance_margin_m is not None and not (math.isfinite(clearance_margin_m) and clearance_margin_m >= 0):
            raise ValueError(f"clearance_margin_m must be a finite number >= 0 m, got {clearance_margin_m!r}")
        self._clearance_margin_m = clearance_margin_m
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._rerun_sink = rerun_sink
        self._scenario = _scenario_of(scenario)
        if step_s is not None:
            if not (math.isfinite(step_s) and step_s >= 0.1 and abs(step_s * 10 - round(step_s * 10)) < 1e-9):
                raise ValueError(f"step_s must be a whole number of 0.1 s frames, got {step_s!r}")
            self.step_s = float(step_s)
        self._frames = int(round(self.step_s / 0.1))
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(OBSERVATION_NAMES),), dtype=np.float32)
        self._sim: Any = None
        self._recorder: Any = None

    # -- Gymnasium ---------------------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """options: {"scenario": a file, its text, its keys (a mapping of the file's tables) or a Scenario} to sail
        another one from this episode on."""
        super().reset(seed=seed)
        if options and "scenario" in options:
            self._scenario = _scenario_of(options["scenario"])
        scenario = self._scenario
        run_seed = int(self.np_random.integers(0, 2**32 - 1)) if seed is None else int(seed) % 2**32
        from runner.envs import world_loop

        self._sim = getattr(world_loop, self._world)(scenario.with_changes(seed=run_seed))
        self._clearance_floor_m = max(self._margin_for(self._sim.params), scenario.passing.min_clearance_m or 0.0)
        self._tacks = self._new_tacks = 0
        self._side = 0
        self._last_distance = self._sim.distance_m()
        self._trail = [self._sim.true_xy()]
        self._reset_level()
        if self.render_mode == "rerun":
            self._start_recording()
        return self._observation(), self._info()

    def step(self, action):
        if self._sim is None:
            raise RuntimeError("call reset() before step()")
        values = self._checked(action)
        sim = self._sim
        self._new_tacks = 0
        for _ in range(self._frames):
            rudder, sail = self._actuators(values)
            sim.advance(rudder_rad=rudder, sail_rad=sail)
            self._count_tack()
            if sim.failed is not None or sim.reached() or sim.hit():
                break
        if self.render_mode == "rgb_array":  # the map's track (kept only to be drawn)
            self._trail.append(sim.true_xy())
        distance = sim.distance_m()
        reward = self.reward(progress_m=self._last_distance - distance)
        self._last_distance = distance
        terminated = sim.failed is not None or sim.reached() or sim.hit()
        truncated = not terminated and sim.time_s >= self._scenario.max_sim_time_s
        if self.render_mode == "rerun":
            self._record()
        return self._observation(), reward, terminated, truncated, self._info()

    @property
    def clearance_margin_m(self) -> float:
        """The reward's margin: the constructor's, or FENCE_MARGIN as the scenario sets it."""
        from runner.setup import scenario_parameter_table

        return self._margin_for(scenario_parameter_table(self._scenario))

    def _margin_for(self, params) -> float:
        return params.vehicle.fence_margin_m if self._clearance_margin_m is None else float(self._clearance_margin_m)

    def reward(self, *, progress_m: float) -> float:
        """The documented reward; a wrapper may replace it (gymnasium.RewardWrapper) with the info's truth."""
        reward = progress_m
        clearance = self._sim.clearance_m()
        floor = self._clearance_floor_m
        if math.isfinite(clearance) and clearance < floor:
            reward -= _CLEARANCE_WEIGHT * (floor - clearance)
        reward -= _TACK_PENALTY * self._new_tacks
        if self._sim.reached():
            reward += _REACHED_BONUS
        if self._sim.hit():
            reward -= _HIT_PENALTY
        return float(reward)

    def render(self):
        if self.render_mode == "rgb_array":
            from runner.envs.drawing import draw_map

            return draw_map(self._scenario, np.array(self._trail), self._sim.true_xy() if self._sim else None)
        return None

    def close(self) -> None:
        if self._recorder is not None:
            self._recorder.close()
            self._recorder = None

    # -- the levels ----------------------------------------------------------------------------------------

    def _reset_level(self) -> None:
        """A level's own state at the start of an episode."""

    def _actuators(self, action: list[float]) -> tuple[float, float]:  # pragma: no cover - each level's
        raise NotImplementedError

    # -- pieces ---------------------------------------------------------------------------------------------

    def _checked(self, action) -> list[float]:
        """The action as floats, each clipped to the Box's [-1, 1] (refused when not finite)."""
        shape = self.action_space.shape
        if type(action) is np.ndarray and action.shape == shape and action.dtype.kind == "f":
            values = action.tolist()  # (the common case, at a tenth of asarray-reshape-clip's cost)
        else:
            try:
                values = np.asarray(action, dtype=np.float64).reshape(shape).tolist()
            except (TypeError, ValueError):
                raise ValueError(f"the action must be {shape} numbers in [-1, 1], got {action!r}") from None
        if not math.isfinite(sum(values)):
            raise ValueError(f"the action must be finite, got {action!r}")
        return [-1.0 if v < -1.0 else 1.0 if v > 1.0 else v for v in values]

    def _count_tack(self) -> None:
        side = self._sim.wind_side()
        if side and self._side and side != self._side:
            self._tacks += 1
            self._new_tacks += 1
        if side:
            self._side = side

    def _observation(self) -> np.ndarray:
        return self._sim.observation(np.float32)

    def _info(self) -> dict[str, Any]:
        return {
            "state": self._sim.state.copy(),
            "true_wind_xy_m_s": np.array(self._sim.true_wind_xy()),  # (an array: a vector env batches it (n, 2))
            "time_s": self._sim.time_s,
            "distance_m": self._sim.distance_m(),
            "clearance_m": self._sim.clearance_m(),
            "tacks": self._tacks,
            "reached": self._sim.reached(),
        }

    def _start_recording(self) -> None:
        """The recording (once an env: its episodes follow on one timeline), with this episode's map."""
        from autopilot.mission import fence_from_items
        from sailcommon.recording import Recorder

        if self._recorder is None:
            sink = self._rerun_sink or "spawn"
            self._recorder = Recorder(sink, application_id="sailsitl", properties={"env": type(self).__name__})
            self._recorded_s = 0.0
        else:  # the next episode 1 s after the last one ended, with a track of its own
            self._recorder.new_track()
            self._recorded_s = self._recorded_until_s + 1.0
        scenario = self._scenario
        self._recorder.mission([(*mark.xy_m, mark.acceptance_m) for mark in self._sim.marks])
        fence = fence_from_items(scenario.plan.fence).localized(scenario.home)
        self._recorder.fence(circles=fence.circles, polygons=fence.polygons)
        self._record()

    def _record(self) -> None:
        """The truth at the end of a step: the pose, the wind, the speed, heel, heading and actuators."""
        from runner.truth_recording import truth_series

        x, y = self._sim.true_xy()
        boat, wind = self._sim.state, self._sim.true_wind_xy()
        self._recorded_until_s = t_s = self._recorded_s + self._sim.time_s
        series = truth_series(
            yaw_rad=float(boat[S.YAW]),
            surge_m_s=float(boat[S.SURGE]),
            sway_m_s=float(boat[S.SWAY]),
            roll_rad=float(boat[S.ROLL]),
            rudder_rad=float(boat[S.RUDDER]),
            sail_rad=float(boat[S.SAIL]),
            wind_xy_m_s=wind,
        )
        self._recorder.sample(t_s, x_m=x, y_m=y, yaw_rad=float(boat[S.YAW]), series=series, true_wind_xy_m_s=wind)


class RawSailEnv(SailEnv):
    """Rudder and sheet references, one frame (0.1 s) a step."""

    _world = "LeanWorld"  # no helm: the same world in plain floats, without the autopilot's frame

    def __init__(self, scenario: ScenarioLike = None, **kwargs: Any) -> None:
        super().__init__(scenario, **kwargs)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def _actuators(self, action: list[float]) -> tuple[float, float]:
        boat = self._sim.boat
        return float(action[0]) * boat.rudder_max_angle_rad, 0.5 * (float(action[1]) + 1.0) * boat.sail_max_angle_rad


class HeadingSailEnv(SailEnv):
    """A heading reference; the vehicle's estimator, helm and sail law inside (1 s a step)."""

    step_s = 1.0

    def __init__(self, scenario: ScenarioLike = None, **kwargs: Any) -> None:
        super().__init__(scenario, **kwargs)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def _reset_level(self) -> None:
        from runner.envs.helm import Helm

        self._helm = Helm(self._sim)

    def _actuators(self, action: list[float]) -> tuple[float, float]:
        return self._helm.steer(math.pi * float(action[0]))


class PlanSailEnv(SailEnv):
    """Three courses, one a step (5 s); the safety layer checks the plan, the helm steers what it leaves."""

    step_s = 5.0
    legs = 3

    def __init__(self, scenario: ScenarioLike = None, **kwargs: Any) -> None:
        super().__init__(scenario, **kwargs)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.legs,), dtype=np.float32)

    def _reset_level(self) -> None:
        from runner.envs.helm import Helm

        self._helm = Helm(self._sim)

    def _actuators(self, action: list[float]) -> tuple[float, float]:
        courses = math.pi * np.asarray(action, dtype=float)
        return self._helm.steer(float(courses[0]), schedule_rad=courses, schedule_step_s=self.step_s)


def _scenario_of(scenario: ScenarioLike) -> Scenario:
    """A Scenario from a file, its text, its keys (a mapping of the file's tables: runner.scenario checks them as
    it checks a file; `name` may be left out) or None (the default beam reach)."""
    if scenario is None:
        return parse_scenario(DEFAULT_SCENARIO, source="<default beam reach>")
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        import tomli_w

        try:
            text = tomli_w.dumps({"name": "scenario keys", **scenario})
        except (TypeError, ValueError) as err:  # a value TOML cannot hold (None, an object)
            raise ScenarioError(f"<scenario keys>: not a scenario's keys: {err}") from None
        return parse_scenario(text, source="<scenario keys>")
    text = str(scenario)
    if "\n" in text or ("=" in text and not Path(text).exists()):
        return parse_scenario(text, source="<scenario text>")
    return load_scenario(scenario)
