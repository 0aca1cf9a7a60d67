"""Boat polars: the boat's steady speed by true wind angle and speed.

The file format is the one OpenCPN's weather routing and qtVlm use (`.pol`):
a header row `TWA\\TWS` followed by the true wind speeds, then one row per
true wind angle in degrees with the boat speeds; all speeds in knots, as
those tools expect, so users can bring the polar of their own boat. Cells are
separated by tabs, semicolons or spaces. Inside, everything is SI.

The simulator's polar tool writes this format and the autopilot reads it,
which is why it lives here.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Polar", "PolarError", "KNOTS_PER_M_S", "parse_pol", "format_pol", "load_polar", "reference_polar"]

KNOTS_PER_M_S = 3600.0 / 1852.0
_SEPARATORS = re.compile(r"[\t; ]+")


class PolarError(ValueError):
    """A polar file or table is malformed; the message says where and why."""


@dataclasses.dataclass(frozen=True, slots=True)
class Polar:
    twa_rad: np.ndarray
    """true wind angles, ascending in [0, pi]"""
    tws_m_s: np.ndarray
    """true wind speeds, ascending, > 0"""
    speed_m_s: np.ndarray
    """boat speed, shape (len(twa_rad), len(tws_m_s)), >= 0"""

    def __post_init__(self) -> None:
        twa, tws, speed = self.twa_rad, self.tws_m_s, self.speed_m_s
        if twa.ndim != 1 or tws.ndim != 1 or speed.shape != (twa.size, tws.size):
            raise PolarError(f"polar table must be {twa.size} TWA x {tws.size} TWS, got {speed.shape}")
        if twa.size < 2 or tws.size < 1:
            raise PolarError("a polar needs at least 2 true wind angles and 1 true wind speed")
        if not (np.all(np.diff(twa) > 0) and twa[0] >= 0 and twa[-1] <= math.pi + 1e-9):
            raise PolarError("true wind angles must ascend within 0-180 degrees")
        if not (np.all(np.diff(tws) > 0) and tws[0] > 0):
            raise PolarError("true wind speeds must ascend and be > 0")
        if not (np.all(np.isfinite(speed)) and np.all(speed >= 0)):
            raise PolarError("boat speeds must be finite and >= 0")
        for array in (twa, tws, speed):
            array.setflags(write=False)

    def boat_speed_m_s(self, *, twa_rad: float, tws_m_s: float) -> float:
        """Bilinear interpolation. The polar is symmetric (|TWA| is used);
        below the lowest wind speed the speed scales to 0 at calm, above the
        highest it is held (the table says nothing more)."""
        angle = abs(math.remainder(twa_rad, 2 * math.pi))
        angle = min(max(angle, self.twa_rad[0]), self.twa_rad[-1])
        column = np.array([np.interp(angle, self.twa_rad, self.speed_m_s[:, j]) for j in range(self.tws_m_s.size)])
        if tws_m_s <= self.tws_m_s[0]:
            return float(column[0] * max(tws_m_s, 0.0) / self.tws_m_s[0])
        return float(np.interp(tws_m_s, self.tws_m_s, column))


def parse_pol(text: str, *, source: str = "<polar>") -> Polar:
    rows = [(number, line.strip()) for number, line in enumerate(text.splitlines(), start=1)]
    rows = [(number, line) for number, line in rows if line and not line.startswith("#")]
    if not rows:
        raise PolarError(f"{source}: empty polar file")
    header_line, header = rows[0]
    cells = _SEPARATORS.split(header)
    if not cells[0].lower().replace("/", "\\").startswith("twa\\tws"):
        raise PolarError(f"{source}:{header_line}: the first cell must be 'TWA\\TWS', got {cells[0]!r}")
    tws_kn = [_number(cell, source, header_line, "true wind speed") for cell in cells[1:]]
    if not tws_kn:
        raise PolarError(f"{source}:{header_line}: no true wind speeds in the header")
    # Polar checks the same rules again for tables built in code; here each is tied to its line.
    if not (tws_kn[0] > 0 and all(low < high for low, high in itertools.pairwise(tws_kn))):
        raise PolarError(f"{source}:{header_line}: true wind speeds must ascend and be > 0, got {cells[1:]}")
    twa_deg: list[float] = []
    speeds_kn: list[list[float]] = []
    for number, line in rows[1:]:
        cells = _SEPARATORS.split(line)
        if len(cells) != len(tws_kn) + 1:
            raise PolarError(f"{source}:{number}: expected a TWA and {len(tws_kn)} boat speeds, got {len(cells)} cells")
        twa = _number(cells[0], source, number, "true wind angle")
        if not 0 <= twa <= 180 or (twa_deg and twa <= twa_deg[-1]):
            after = f" after {twa_deg[-1]:g}" if twa_deg else ""
            raise PolarError(
                f"{source}:{number}: true wind angles must ascend within 0-180 degrees, got {twa:g}{after}"
            )
        speeds = [_number(cell, source, number, "boat speed") for cell in cells[1:]]
        if any(speed < 0 for speed in speeds):
            raise PolarError(f"{source}:{number}: boat speeds must be finite and >= 0, got {cells[1:]}")
        twa_deg.append(twa)
        speeds_kn.append(speeds)
    try:
        return Polar(
            twa_rad=np.radians(np.array(twa_deg, dtype=float)),
            tws_m_s=np.array(tws_kn, dtype=float) / KNOTS_PER_M_S,
            speed_m_s=np.array(speeds_kn, dtype=float).reshape(len(twa_deg), len(tws_kn)) / KNOTS_PER_M_S,
        )
    except PolarError as err:
        raise PolarError(f"{source}: {err}") from None


def format_pol(polar: Polar) -> str:
    """The polar as a .pol table (knots), readable by parse_pol, OpenCPN and qtVlm."""
    header = "TWA\\TWS\t" + "\t".join(f"{v * KNOTS_PER_M_S:.3f}" for v in polar.tws_m_s)
    lines = [header]
    for i, twa in enumerate(polar.twa_rad):
        speeds = "\t".join(f"{v * KNOTS_PER_M_S:.3f}" for v in polar.speed_m_s[i])
        lines.append(f"{math.degrees(twa):g}\t{speeds}")
    return "\n".join(lines) + "\n"


def load_polar(path: str | Path) -> Polar:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise PolarError(f"{path}: cannot read polar file: {err.strerror or err}") from None
    except UnicodeDecodeError as err:  # a binary file, or one saved in another encoding
        raise PolarError(f"{path}: not a text file (UTF-8): {err.reason} at byte {err.start}") from None
    return parse_pol(text, source=str(path))


REFERENCE_FILE = "reference_boat.pol"


def reference_polar() -> Polar:
    """The reference boat's polar (`sailcommon/data/reference_boat.pol`), 2-10 m/s true wind, parsed like any
    user's file: the autopilot plans with it, and the simulator's sailing vessels sail by it."""
    text = resources.files("sailcommon.data").joinpath(REFERENCE_FILE).read_text(encoding="utf-8")
    return parse_pol(text, source=f"sailcommon/data/{REFERENCE_FILE}")


def _number(cell: str, source: str, line: int, what: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise PolarError(f"{source}:{line}: {what} {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise PolarError(f"{source}:{line}: {what} {cell!r} is not finite")
    return value
