"""Parameter files as MAVProxy (`param save`) and Mission Planner write them: one
`NAME VALUE` (or `NAME,VALUE`) per line, `#` comments. Values are written as the
shortest decimal that reads back as the same float32, so a save and a load change
nothing."""

from __future__ import annotations

import math
import re

from groundstation.formats.wpl import number_text

__all__ = ["ParamFileError", "parse_params", "format_params"]

_NAME = re.compile(r"[A-Za-z0-9_]{1,16}")
_VALUE = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")  # a plain decimal (not 1_0, not nan)
_FLOAT32_MAX = 3.4028234663852886e38


class ParamFileError(ValueError):
    """A parameter file that cannot be used; the text names the line."""


def parse_params(text: str, *, source: str) -> dict[str, float]:
    values: dict[str, float] = {}
    for number, row in enumerate(text.splitlines(), start=1):
        line = row.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c for c in re.split(r"[,\s]+", line) if c]
        if len(cells) != 2:
            raise ParamFileError(f"{source}:{number}: expected 'NAME VALUE', got {row.strip()!r}")
        name, text_value = cells
        if not _NAME.fullmatch(name):
            raise ParamFileError(
                f"{source}:{number}: {name!r} is not a parameter name (letters, digits, _; 16 at most)"
            )
        if not _VALUE.fullmatch(text_value):
            if text_value.lower().lstrip("+-") in ("nan", "inf", "infinity"):
                raise ParamFileError(f"{source}:{number}: {name}: {text_value} is not a finite number")
            raise ParamFileError(f"{source}:{number}: {name}: {text_value!r} is not a number")
        value = float(text_value)
        if not abs(value) <= _FLOAT32_MAX:
            raise ParamFileError(f"{source}:{number}: {name}: {text_value} does not fit a MAVLink parameter (float32)")
        if name in values:
            raise ParamFileError(f"{source}:{number}: {name} is given twice")
        values[name] = value
    return values


def format_params(values: dict[str, float]) -> str:
    width = max((len(name) for name in values), default=0)
    lines = []
    for name, value in sorted(values.items()):
        if math.isfinite(value):
            lines.append(f"{name:<{width}} {number_text(value)}\n")
        else:  # a vehicle may report one; no vehicle takes it back
            lines.append(f"# {name:<{width}} {number_text(value)} (not finite: not restored)\n")
    return "".join(lines)
