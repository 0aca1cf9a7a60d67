"""Receding-horizon planners: the seed paper's (constant speed) and the wind-aware polar planners.

All are pure: `plan(request) -> Plan`, a function of the start state, the wind estimate, the goal and the
obstacles (and of the caller's clock, only when given a budget), with what they solve with built once per
planner and called repeatedly. They import sailcommon and the helm envelope (autopilot.envelope) only.
"""

from __future__ import annotations

from typing import Protocol

from autopilot.envelope import HelmEnvelope
from autopilot.planner.kinds import PLANNER_NAMES, PLANNER_ORDER, PlannerKind
from autopilot.planner.problem import Plan, PlanRequest
from sailcommon.polar import Polar

__all__ = ["PLANNER_NAMES", "PLANNER_ORDER", "PathPlanner", "PlannerKind", "build_planner"]


class PathPlanner(Protocol):
    """What every planner is to the vehicle: a pure function of the request (the previous plan, shifted to
    t_s, to start from; a budget only in real time, read on the planner's own clock)."""

    def plan(
        self,
        request: PlanRequest,
        *,
        t_s: float = 0.0,
        previous: tuple[float, Plan] | None = None,
        budget_s: float | None = None,
    ) -> Plan: ...


def build_planner(kind: int, polar: Polar, envelope: HelmEnvelope | None = None) -> PathPlanner | None:
    """The planner for NAV_PLANNER = kind (None: the baseline guidance, no planner). Building one takes up
    to a second or two (CasADi), so callers keep it. envelope: the helm's (None: the reference boat's); the
    bounded polar planner keeps to it, the others plan without (the paper's at constant speed, the IPOPT
    one on the whole polar: its spline is built once, for every plan)."""
    if kind == PlannerKind.BASELINE:
        return None
    if kind == PlannerKind.PAPER:
        from autopilot.planner.paper import PaperPlanner

        return PaperPlanner()
    if kind == PlannerKind.POLAR_IPOPT:
        from autopilot.planner.polar_planner import PolarPlanner

        return PolarPlanner(polar)
    from autopilot.envelope import reference_envelope
    from autopilot.planner.bounded import BoundedPlanner

    return BoundedPlanner(polar, envelope=envelope if envelope is not None else reference_envelope())
