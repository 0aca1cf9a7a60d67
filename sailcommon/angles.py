"""Angle helpers shared by every package (radians throughout)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

_TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """The same direction in [-pi, pi] (nearest representative; +-pi both possible at the seam)."""
    return math.remainder(angle_rad, _TWO_PI)


def wrap_pi_array(angles_rad: npt.ArrayLike) -> np.ndarray:
    """wrap_pi for arrays: each direction in [-pi, pi)."""
    return np.remainder(np.asarray(angles_rad, dtype=float) + math.pi, _TWO_PI) - math.pi
