"""Angle helpers shared by every package (radians throughout)."""

from __future__ import annotations

import math

_TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """The same direction in [-pi, pi] (nearest representative; +-pi both possible at the seam)."""
    return math.remainder(angle_rad, _TWO_PI)
