"""The boat's polar as the autopilot uses it (the planner reads it).

The reference boat's polar ships as `autopilot/data/reference_boat.pol`,
measured with `sitl polar --tws 2 ... --tws 10 --pol FILE` (see docs/polar.md);
a real boat ships its measured polar the same way, in the same format.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from sailcommon.polar import Polar, PolarError, load_polar, parse_pol

__all__ = ["Polar", "PolarError", "reference_polar", "load_polar", "polar_from"]

_REFERENCE_FILE = "reference_boat.pol"


def reference_polar() -> Polar:
    """The reference boat's polar, 2-10 m/s true wind, parsed like any user's file."""
    text = resources.files("autopilot.data").joinpath(_REFERENCE_FILE).read_text(encoding="utf-8")
    return parse_pol(text, source=f"autopilot/data/{_REFERENCE_FILE}")


def polar_from(path: str | Path | None) -> Polar:
    """A user's polar file, or the reference boat's when path is None."""
    return reference_polar() if path is None else load_polar(path)
