"""What a learner needs beside the heading level (examples/train_heading.py): the observation in the boat's own
frame, the heading relative to the target's bearing, and an evaluation on a scenario's seeds with the figures
docs/results.md gives the planners (reached, time to target, least clearance, tacks, path), so a learned policy,
the polar planner and the baseline compare in one table."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from runner.metrics import path_length_m
from runner.scenario import Scenario
from sailcommon.angles import wrap_pi

__all__ = ["TargetFrame", "FEATURE_NAMES", "evaluate_policy", "toward_target"]

FEATURE_NAMES = (
    "sin_target_off_bow",
    "cos_target_off_bow",
    "target_distance_hm",
    "sin_apparent_wind_angle",
    "cos_apparent_wind_angle",
    "apparent_wind_speed_5m_s",
    "speed_over_ground_2m_s",
    "sin_drift",
    "cos_drift",
    "yaw_rate_rad_s",
)
"""The target's bearing off the bow (counter-clockwise positive), its distance in hundreds of metres (at most
5), the apparent wind (the sensor's angle, where it comes from, positive from port; its speed / 5 m/s), the speed
over ground / 2 m/s, the course over ground off the bow (leeway and current), the yaw rate: the sensors'
readings (runner.envs.sail_env's observation) turned into the boat's frame, each of order one."""

_SPEED_FLOOR_M_S = 0.05  # below this the course over ground is noise: drift reads as none


class TargetFrame(gym.Wrapper):
    """The heading level seen from the boat: observation FEATURE_NAMES (float32), action (1,) in [-1, 1] the
    heading off the bearing to the target as the GPS gives it, x offset_range_rad (0: straight at it, positive
    to port; the default, 90 deg either way, takes in every course a beat or a way round an obstacle needs, and
    keeps a learner from exploring courses away from the target). The reward, termination and info are the
    level's own."""

    def __init__(self, env: gym.Env, *, offset_range_rad: float = math.pi / 2) -> None:
        super().__init__(env)
        if not (math.isfinite(offset_range_rad) and 0.0 < offset_range_rad <= math.pi):
            raise ValueError(f"offset_range_rad must be in (0, pi], got {offset_range_rad!r}")
        self.offset_range_rad = offset_range_rad
        if env.action_space.shape != (1,):
            raise ValueError(f"TargetFrame wraps the heading level (action (1,)), got {env.action_space}")
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(FEATURE_NAMES),), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)
        self._sensed = np.zeros(14)

    def reset(self, **kwargs: Any):
        observation, info = self.env.reset(**kwargs)
        return self._features(observation), info

    def step(self, action):
        try:
            offset = float(np.asarray(action, dtype=np.float64).reshape(1)[0])
        except (TypeError, ValueError):
            raise ValueError(f"the action must be one number in [-1, 1], got {action!r}") from None
        if not math.isfinite(offset):
            raise ValueError(f"the action must be finite, got {action!r}")
        offset = min(1.0, max(-1.0, offset))
        bearing = math.atan2(self._sensed[13], self._sensed[12])
        heading = wrap_pi(bearing + self.offset_range_rad * offset)
        observation, reward, terminated, truncated, info = self.env.step(np.array([heading / math.pi], np.float32))
        return self._features(observation), reward, terminated, truncated, info

    def _features(self, observation: np.ndarray) -> np.ndarray:
        o = self._sensed = np.asarray(observation, dtype=np.float64)
        heading = o[6]
        off_bow = math.atan2(o[13], o[12]) - heading
        speed = math.hypot(o[2], o[3])
        drift = math.atan2(o[3], o[2]) - heading if speed > _SPEED_FLOOR_M_S else 0.0
        features = (
            math.sin(off_bow),
            math.cos(off_bow),
            min(5.0, math.hypot(o[12], o[13]) / 100.0),
            math.sin(o[10]),
            math.cos(o[10]),
            o[11] / 5.0,
            speed / 2.0,
            math.sin(drift),
            math.cos(drift),
            o[9],
        )
        return np.array(features, dtype=np.float32)


def toward_target(_features: np.ndarray) -> np.ndarray:
    """The simplest policy: straight at the target, whatever the wind (the floor a learned one must beat)."""
    return np.zeros(1, dtype=np.float32)


def evaluate_policy(
    policy: Callable[[np.ndarray], np.ndarray],
    scenario: str | Scenario,
    seeds: Iterable[int],
    *,
    env_id: str = "sailsitl/SailHeading-v0",
) -> list[dict[str, Any]]:
    """One episode a seed of policy(features) -> action on the scenario (TargetFrame on env_id): each result as
    runner.metrics.summarise names it (reached, time_to_target_s, final_distance_m, min_clearance_m, tacks,
    path_length_m), from the
    info's truth. The path is sampled once a step (1 s at the heading level)."""
    results = []
    for seed in seeds:
        env = TargetFrame(gym.make(env_id, scenario=scenario))
        features, info = env.reset(seed=int(seed))
        track, clearance, total = [info["state"][:2].copy()], info["clearance_m"], 0.0
        while True:
            features, reward, terminated, truncated, info = env.step(policy(features))
            track.append(info["state"][:2].copy())
            clearance = min(clearance, info["clearance_m"])
            total += reward
            if terminated or truncated:
                break
        env.close()
        results.append(
            {
                "seed": int(seed),
                "reached": bool(info["reached"]),
                "time_to_target_s": round(info["time_s"], 3) if info["reached"] else None,
                "final_distance_m": round(info["distance_m"], 3),
                "min_clearance_m": round(clearance, 3) if math.isfinite(clearance) else None,
                "tacks": int(info["tacks"]),
                "path_length_m": round(path_length_m(np.array(track)), 3),
                "return": round(total, 2),
            }
        )
    return results
