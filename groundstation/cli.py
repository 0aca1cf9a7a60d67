"""The `groundstation` command: missions, fences, commands, parameters and live status
over standard MAVLink, for our autopilot or any ArduPilot Rover / PX4 vehicle.

    groundstation mission upload examples/upwind.toml
    groundstation arm
    groundstation mode AUTO
    groundstation watch

Exit codes: 0 done; 1 the vehicle refused or did not answer; 2 bad input (an
unknown option, a malformed file) or no vehicle heard.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import os
import sys
from collections.abc import Sequence
from typing import Any

from groundstation.client import GroundStationError
from groundstation.commands import params, plans, signing, vehicle, watch
from groundstation.commands.common import CONVENTIONS, Failure, connection_options
from groundstation.formats import PlanFileError
from groundstation.transport import TransportError
from sailcommon.cliutil import Parser

__all__ = ["main", "build_parser"]

_GROUPS = (plans, signing, vehicle, params, watch)
"""each adds its sub-commands (in this order, the help's) and handles them"""

PLUGIN_GROUP = "groundstation.commands"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="groundstation",
        description=__doc__.split("\n\n")[0] + " " + CONVENTIONS,
        epilog="Run 'groundstation COMMAND --help' for each command.",
    )
    connection_options(parser, top=True)
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=Parser)
    for group in _GROUPS:
        group.add_parsers(commands)
    _add_plugins(commands)
    return parser


def _add_plugins(commands: Any) -> None:
    """Sub-commands that other installed packages add (entry point group groundstation.commands: a
    function that takes the sub-parsers and sets `plugin_handler`), e.g. `scenario` from the runner; found
    by name at run time, so this package imports none of them."""
    for entry in sorted(importlib.metadata.entry_points(group=PLUGIN_GROUP), key=lambda e: e.name):
        try:
            entry.load()(commands)
        except Exception as err:  # a broken plugin must not take the other commands with it
            print(f"groundstation: the {entry.name!r} command is unavailable: {err}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    plugin = getattr(args, "plugin_handler", None)
    if plugin is not None:
        return int(plugin(args))
    handlers = {name: handler for group in _GROUPS for name, handler in group.HANDLERS.items()}
    return handlers[args.command](args)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _run(args)
    except BrokenPipeError:
        # The reader went away (`watch --json | head -1`): stop quietly, as Unix tools do.
        with contextlib.suppress(OSError):
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - replaces the closed pipe until exit
        return 0
    except Failure as failure:
        print(str(failure), file=sys.stderr)
        return failure.code
    except PlanFileError as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 2
    except (GroundStationError, TransportError) as err:
        print(f"groundstation: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 130
