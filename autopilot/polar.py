"""The boat's polar as the autopilot uses it (the planner reads it).

The reference boat's polar ships as `sailcommon/data/reference_boat.pol` (the simulator's sailing vessels sail by it too),
measured with `sitl polar --tws 2 ... --tws 10 --pol FILE` (see docs/polar.md);
a real boat ships its measured polar the same way, in the same format.
"""

from __future__ import annotations

from pathlib import Path

from sailcommon.polar import Polar, PolarError, load_polar, reference_polar

__all__ = ["Polar", "PolarError", "reference_polar", "load_polar", "polar_from"]


def polar_from(path: str | Path | None) -> Polar:
    """A user's polar file, or the reference boat's when path is None."""
    return reference_polar() if path is None else load_polar(path)
