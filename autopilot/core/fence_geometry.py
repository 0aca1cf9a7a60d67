"""The fence in the local frame as the planners and the safety layer take it: obstacles, a capsule table,
zones. Each is built once per fence (the fence changes only on upload; the guard asks at every frame)."""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np

from autopilot.core.state import VehicleState
from autopilot.mission import LocalFence
from autopilot.planner.problem import CircleObstacle, Obstacle, WallObstacle, capsule_table
from autopilot.safety import Zones

__all__ = ["INCLUSION_CIRCLE_SIDES", "fence_obstacles", "fence_table", "fence_zones"]

INCLUSION_CIRCLE_SIDES = 16
"""an inclusion circle is kept by the walls of its inscribed polygon (conservative by 2 % of its radius)"""


def fence_obstacles(state: VehicleState) -> tuple[Obstacle, ...]:
    """The fence as planner obstacles: exclusion circles as circles, every polygon edge (inclusion or
    exclusion) as a wall, inclusion circles by the walls of their inscribed polygon. The boat starts on
    the allowed side of each wall and a plan never comes within the margin of one, so it stays there."""
    return () if state.fence_local is None else _obstacles_of(state.fence_local)


@functools.lru_cache(maxsize=4)
def fence_table(local: LocalFence) -> np.ndarray:
    """The fence's obstacles as bare capsules (autopilot.planner.problem.capsule_table)."""
    return capsule_table(_obstacles_of(local))


@functools.lru_cache(maxsize=4)
def fence_zones(local: LocalFence) -> Zones:
    return Zones.of(circles=local.circles, polygons=local.polygons)


@functools.lru_cache(maxsize=4)
def _obstacles_of(local: LocalFence) -> tuple[Obstacle, ...]:
    obstacles: list[Obstacle] = []
    for x, y, radius, inclusion in local.circles:
        if not inclusion:
            obstacles.append(CircleObstacle(x, y, radius))
            continue
        angles = np.linspace(0.0, 2 * math.pi, INCLUSION_CIRCLE_SIDES + 1)
        corners = [(x + radius * math.cos(a), y + radius * math.sin(a)) for a in angles]
        obstacles.extend(WallObstacle(*a, *b) for a, b in itertools.pairwise(corners))
    for vertices, _ in local.polygons:
        obstacles.extend(WallObstacle(*vertices[i], *vertices[(i + 1) % len(vertices)]) for i in range(len(vertices)))
    return tuple(obstacles)
