"""Command-line plumbing shared by the programs: a parser that names the command
in its errors, number arguments checked with a sentence, clean stop on signals."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable
from typing import NoReturn


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # exit 2 with the usage, as argparse does
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def number(
    kind: str, *, minimum: float | None = None, exclusive: bool = False, integer: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite number (or whole number) with an optional lower bound."""

    def convert(text: str):
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {'a whole number' if integer else 'a number'}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{kind} must be finite, got {text!r}")
        if minimum is not None and (value < minimum or (exclusive and value == minimum)):
            raise argparse.ArgumentTypeError(f"{kind} must be {'>' if exclusive else '>='} {minimum:g}, got {text!r}")
        return value

    return convert


def stop_on_signals(stop: Callable[[], None]) -> None:
    """SIGINT (Ctrl-C) and SIGTERM ask the process to stop cleanly instead of raising mid-I/O."""

    def handler(_signum, _frame) -> None:
        stop()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)
