"""Receding-horizon planners: the seed paper's (constant speed) and the wind-aware polar planners.

All are pure: `plan(request) -> Plan`, a function of the start state, the wind estimate, the goal and the
obstacles (and of the caller's clock, only when given a budget), with what they solve with built once per
planner and called repeatedly. They import sailcommon and the helm envelope (autopilot.envelope) only.
"""

from __future__ import annotations

from typing import Any

from autopilot.envelope import HelmEnvelope
from sailcommon.polar import Polar

__all__ = ["PLANNER_NAMES", "build_planner"]

PLANNER_NAMES = {0: "baseline", 1: "paper", 2: "polar", 3: "polar-ipopt"}
"""NAV_PLANNER's values by name (the scenario files, the runner's --planner and the recordings use them)"""


def build_planner(kind: int, polar: Polar, envelope: HelmEnvelope | None = None) -> Any:
    """The planner for NAV_PLANNER = kind (None: the baseline guidance, no planner). Building one takes up
    to a second or two (CasADi), so callers keep it. envelope: the helm's (None: the reference boat's); the
    bounded polar planner keeps to it, the others plan without (the paper's at constant speed, the IPOPT
    one on the whole polar: its spline is built once, for every plan)."""
    if kind == 0:
        return None
    if kind == 1:
        from autopilot.planner.paper import PaperPlanner

        return PaperPlanner()
    if kind == 3:
        from autopilot.planner.polar_planner import PolarPlanner

        return PolarPlanner(polar)
    from autopilot.envelope import reference_envelope
    from autopilot.planner.bounded import BoundedPlanner

    return BoundedPlanner(polar, envelope=envelope if envelope is not None else reference_envelope())
