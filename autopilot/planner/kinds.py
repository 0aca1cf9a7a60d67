"""The planner kinds, defined once: NAV_PLANNER's numbers and the names the scenario files, the runner's
--planner, the results and the recordings use."""

from __future__ import annotations

import enum

__all__ = ["PlannerKind", "PLANNER_NAMES", "PLANNER_ORDER"]


class PlannerKind(enum.IntEnum):
    BASELINE = 0
    """line-of-sight guidance with tacking: no planner"""
    PAPER = 1
    """the seed paper's planner (constant speed)"""
    POLAR = 2
    """the bounded polar planner (issue 15)"""
    POLAR_IPOPT = 3
    """the multi-start IPOPT polar planner it replaced, for comparison"""


PLANNER_NAMES: dict[int, str] = {
    PlannerKind.BASELINE: "baseline",
    PlannerKind.PAPER: "paper",
    PlannerKind.POLAR: "polar",
    PlannerKind.POLAR_IPOPT: "polar-ipopt",
}
"""NAV_PLANNER's values by name"""
PLANNER_ORDER = ("polar", "paper", "baseline", "polar-ipopt")
"""the order the results and the runner's choices list them in (the default first)"""
