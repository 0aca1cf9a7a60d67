"""`groundstation param`: list, get, set, save or load the vehicle's parameters."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groundstation.client import INTEGER_PARAM_TYPES, GroundStation, GroundStationError, float32
from groundstation.commands.common import Failure, add_command, json_safe, session
from groundstation.formats import PlanFileError, read_text_file
from groundstation.formats.wpl import number_text
from groundstation.param_file import ParamFileError, format_params, parse_params
from sailcommon.cliutil import Parser, number

_FLOAT32_MAX = 3.4028234663852886e38


def add_parsers(commands: Any) -> None:
    params = commands.add_parser(
        "param",
        help="list, get, set, save or load parameters",
        description="The vehicle's parameters. Files: one 'NAME VALUE' per line "
        "(MAVProxy's param save; Mission Planner's NAME,VALUE is read too).",
    )
    actions = params.add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
    listing = add_command(actions, "list", "print every parameter")
    listing.add_argument("--json", action="store_true", help="one JSON object {name: value}")
    get = add_command(actions, "get", "print one parameter")
    get.add_argument("name", metavar="NAME")
    setter = add_command(actions, "set", "set one parameter; prints what the vehicle kept")
    setter.add_argument("name", metavar="NAME")
    setter.add_argument("value", type=number("VALUE"), metavar="VALUE")
    save = add_command(actions, "save", "write every parameter to FILE")
    save.add_argument("file", type=Path, metavar="FILE")
    load = add_command(actions, "load", "set the parameters of FILE that differ from the vehicle's")
    load.add_argument("file", type=Path, metavar="FILE")


def _known_parameter(gcs: GroundStation, name: str) -> float:
    try:
        return gcs.get_parameter(name, timeout_s=3.0)
    except GroundStationError as err:
        if str(err).startswith("Unknown parameter"):  # ours says so at once; ArduPilot and PX4 stay silent
            raise Failure(f"groundstation: the vehicle has no parameter {name!r}") from None
        raise Failure(
            f"groundstation: no PARAM_VALUE for {name!r} within 3 s: the vehicle has no such parameter, "
            "or did not answer"
        ) from None


def _param(args: argparse.Namespace) -> int:
    if args.action == "set" and not abs(args.value) <= _FLOAT32_MAX:
        raise Failure(
            f"groundstation: {args.value:g} does not fit a MAVLink parameter (float32, +-{_FLOAT32_MAX:.7g})", 2
        )
    if args.action == "load":
        try:
            wanted = parse_params(read_text_file(Path(args.file), what="a parameter file"), source=str(args.file))
        except (ParamFileError, PlanFileError) as err:
            raise Failure(f"groundstation: {err}", 2) from None
    with session(args) as gcs:
        if args.action == "list":
            values = gcs.parameters()
            if args.json:
                print(json.dumps(json_safe(values), allow_nan=False, sort_keys=True))
            else:
                sys.stdout.write(format_params(values))
            return 0
        if args.action == "save":
            values = gcs.parameters()
            try:
                Path(args.file).write_text(format_params(values), encoding="utf-8")
            except OSError as err:
                raise Failure(f"groundstation: {args.file}: cannot write: {err.strerror or err}", 2) from None
            print(f"{len(values)} parameters of system {gcs.target_system} written to {args.file}")
            return 0
        if args.action == "get":
            value = _known_parameter(gcs, args.name)
            print(f"{args.name} {_shown(gcs, args.name, value)}")
            return 0
        if args.action == "set":
            _known_parameter(gcs, args.name)
            return 0 if _set_one(gcs, args.name, args.value, verbose=True) else 1
        current = gcs.parameters()
        changed = unchanged = 0
        failures = []
        for name, value in wanted.items():
            if name not in current:
                failures.append(f"{name}: the vehicle has no such parameter")
            elif float32(current[name]) == float32(value):
                unchanged += 1
            elif _set_one(gcs, name, value, verbose=False, failures=failures):
                changed += 1
        print(f"{args.file}: {changed} set, {unchanged} unchanged, {len(failures)} refused")
        for failure in failures:
            print(f"  {failure}", file=sys.stderr)
        return 1 if failures else 0


def _shown(gcs: GroundStation, name: str, value: float) -> str:
    """An integer parameter (the vehicle's PARAM_VALUE says INT8..INT32) as a whole number, the rest as float32."""
    if gcs.param_types.get(name) in INTEGER_PARAM_TYPES and value.is_integer():
        return str(int(value))
    return number_text(value)


def _set_one(gcs: GroundStation, name: str, value: float, *, verbose: bool, failures: list[str] | None = None) -> bool:
    since = len(gcs.statustexts)
    kept = gcs.set_parameter(name, value)
    if float32(kept) == float32(value):
        if verbose:
            print(f"{name} {_shown(gcs, name, kept)}")
        return True
    texts = gcs.texts_since(since)
    reason = f"{name} = {number_text(value)} refused, it stays {number_text(kept)}" + (
        f": {' | '.join(texts)}" if texts else ""
    )
    if failures is not None:
        failures.append(reason)
    else:
        print(f"groundstation: {reason}", file=sys.stderr)
    return False


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {"param": _param}
