"""Frozen parameter dataclasses loaded from TOML and validated once.

Every parameter set of the project (the boat, and later the autopilot's
tunables) is a frozen dataclass whose fields are declared with `param()`,
which records the unit, the allowed range and a one-line description. The
loader turns a TOML table into such a dataclass and refuses anything it does
not understand with a `ParamsError` that names the key and the rule, so a
user editing a file gets a sentence, not a traceback.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class ParamsError(ValueError):
    """A parameter file or value breaks a rule; the message says which and why."""


@dataclasses.dataclass(frozen=True, slots=True)
class ParamSpec:
    unit: str
    doc: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    integer: bool = False

    def rule(self) -> str:
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            parts.append(f"{'<' if self.exclusive_maximum else '<='} {self.maximum:g}")
        if self.integer:
            parts.insert(0, "a whole number")
        return " and ".join(parts) if parts else "finite"

    def admits(self, value: float) -> bool:
        if not math.isfinite(value):
            return False
        if self.integer and value != int(value):
            return False
        below = self.minimum is not None and (
            value < self.minimum or (self.exclusive_minimum and value == self.minimum)
        )
        above = self.maximum is not None and (
            value > self.maximum or (self.exclusive_maximum and value == self.maximum)
        )
        return not (below or above)


def param(
    default: float = dataclasses.MISSING,  # type: ignore[assignment]
    *,
    unit: str,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    integer: bool = False,
) -> Any:
    """Declare a float field with its unit, range and description (integer: whole numbers only, e.g. an enum)."""
    if gt is not None and ge is not None:
        raise TypeError("give gt or ge, not both")
    if lt is not None and le is not None:
        raise TypeError("give lt or le, not both")
    spec = ParamSpec(
        unit=unit,
        doc=doc,
        minimum=gt if gt is not None else ge,
        maximum=lt if lt is not None else le,
        exclusive_minimum=gt is not None,
        exclusive_maximum=lt is not None,
        integer=integer,
    )
    return dataclasses.field(default=default, metadata={"param": spec})


def spec_of(cls: type, name: str) -> ParamSpec:
    for field in dataclasses.fields(cls):
        if field.name == name:
            return field.metadata["param"]
    raise KeyError(name)


def specs(cls: type) -> dict[str, ParamSpec]:
    """Every declared parameter of `cls`, in declaration order."""
    return {f.name: f.metadata["param"] for f in dataclasses.fields(cls) if "param" in f.metadata}


def validate(instance: Any) -> None:
    """Check every field of a parameter dataclass against its declared rule."""
    cls = type(instance)
    for name, spec in specs(cls).items():
        value = getattr(instance, name)
        if not spec.admits(value):
            raise ParamsError(
                f"{cls.__name__}: '{name}' = {value!r} [{spec.unit}] breaks the rule: must be {spec.rule()}"
            )


def from_mapping(cls: type[T], table: Mapping[str, Any], *, source: str, partial: bool = False) -> T:
    """Build `cls` from a flat mapping of key -> number, checking names, types and ranges.

    Unknown keys are refused. With partial=False every field must be present
    (a boat file states the whole boat, so a typo cannot silently fall back
    to a default); with partial=True missing fields keep their defaults (a
    tuning file states only what it changes).
    """
    known = specs(cls)
    unknown = sorted(set(table) - set(known))
    if unknown:
        raise ParamsError(
            f"{source}: unknown key(s) {', '.join(repr(k) for k in unknown)}; known keys are: {', '.join(known)}"
        )
    values: dict[str, float] = {}
    for name, spec in known.items():
        if name not in table:
            if partial:
                continue
            raise ParamsError(f"{source}: missing key '{name}' ({spec.doc}, {spec.unit})")
        raw = table[name]
        # bool is an int in Python; a `true` in a boat file is a mistake, not 1.0.
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ParamsError(f"{source}: '{name}' must be a number in {spec.unit}, got {type(raw).__name__} {raw!r}")
        try:
            value = float(raw)
        except OverflowError:  # an integer beyond any float (tomllib reads TOML integers unbounded)
            raise ParamsError(
                f"{source}: '{name}' = an integer of {len(str(abs(raw)))} digits [{spec.unit}] is beyond any float: "
                f"must be {spec.rule()}"
            ) from None
        if not spec.admits(value):
            raise ParamsError(f"{source}: '{name}' = {raw!r} [{spec.unit}] breaks the rule: must be {spec.rule()}")
        values[name] = value
    return cls(**values)


def load_toml(cls: type[T], path: str | Path, *, table: str | None = None, partial: bool = False) -> T:
    """Load `cls` from a TOML file (optionally from one named table of it)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise ParamsError(f"{path}: cannot read parameter file: {err.strerror or err}") from None
    except UnicodeDecodeError as err:  # a binary file, or one saved in another encoding
        raise ParamsError(f"{path}: not a text file (UTF-8): {err.reason} at byte {err.start}") from None
    return loads_toml(cls, text, source=str(path), table=table, partial=partial)


def loads_toml(cls: type[T], text: str, *, source: str, table: str | None = None, partial: bool = False) -> T:
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ParamsError(f"{source}: not valid TOML: {err}") from None
    except ValueError as err:  # tomllib lets int()'s refusal of a number of more than 4300 digits out as is
        raise ParamsError(f"{source}: not valid TOML: {err}") from None
    except RecursionError:  # tomllib reads nested arrays and inline tables recursively
        raise ParamsError(f"{source}: not valid TOML: nested too deeply") from None
    if table is not None:
        if table not in document or not isinstance(document[table], dict):
            raise ParamsError(f"{source}: missing table [{table}]")
        extra = sorted(set(document) - {table})
        if extra:
            raise ParamsError(f"{source}: unknown top-level key(s) {', '.join(map(repr, extra))}")
        document = document[table]
    return from_mapping(cls, document, source=source, partial=partial)
