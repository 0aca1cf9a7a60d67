"""A sweep's progress: runs done, failures and the time left, as a bar on a terminal and a line a run in a log."""

from __future__ import annotations

import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

__all__ = ["BarProgress", "LineProgress", "Progress", "progress_for_stderr"]


class Progress(Protocol):
    def start(self, *, total: int, found: int, stale: int, todo: int, store: Path, backend: str) -> None: ...

    def update(self, *, finished: int, failed: int, left_s: float, row: dict[str, Any]) -> None: ...

    def close(self) -> None: ...


class LineProgress:
    """A line a run (for logs, CI and tests)."""

    def __init__(self, say: Callable[[str], None] | None = None) -> None:
        self._say = say or (lambda line: print(line, file=sys.stderr, flush=True))
        self._todo = 0

    def start(self, *, total: int, found: int, stale: int, todo: int, store: Path, backend: str) -> None:
        self._todo = todo
        self._say(starting_line(total=total, found=found, stale=stale, todo=todo, store=store, backend=backend))

    def update(self, *, finished: int, failed: int, left_s: float, row: dict[str, Any]) -> None:
        self._say(f"[{finished}/{self._todo}] {failed} failed, {left_s:.0f} s left: {row['run_id']} {row['status']}")

    def close(self) -> None:
        pass


class BarProgress:
    """A bar on the terminal (rich): runs done of all, failures, time left; a crashed run's reason is
    printed above it as it happens."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        self._console = Console(stderr=True)
        self._bar = Progress(
            TextColumn("sweep"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("[red]{task.fields[failed]} failed"),
            TextColumn("left"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[last]}"),
            console=self._console,
        )
        self._task: Any = None

    def start(self, *, total: int, found: int, stale: int, todo: int, store: Path, backend: str) -> None:
        line = starting_line(total=total, found=found, stale=stale, todo=todo, store=store, backend=backend)
        self._console.print(escape_markup(line))
        self._bar.start()
        self._task = self._bar.add_task("sweep", total=todo, failed=0, last="")

    def update(self, *, finished: int, failed: int, left_s: float, row: dict[str, Any]) -> None:
        if row["status"] != "ok":
            said = f"{escape_markup(str(row['run_id']))}: {escape_markup(str(row['reason']))}"  # '[/tmp]' is markup
            self._bar.console.print(f"[red]crashed[/red] {said}")
        self._bar.update(self._task, completed=finished, failed=failed, last=escape_markup(str(row["run_id"])))

    def close(self) -> None:
        self._bar.stop()


def starting_line(*, total: int, found: int, stale: int, todo: int, store: Path, backend: str) -> str:
    changed = f" ({stale} of them of a scenario changed since: run again)" if stale else ""
    return f"{total} runs: {found} already in {store}, {todo} to run{changed} ({backend})"


def escape_markup(text: str) -> str:
    from rich.markup import escape

    return escape(text)


def progress_for_stderr() -> Progress:
    """The bar where a person watches, the lines where a log does."""
    return BarProgress() if sys.stderr.isatty() else LineProgress()
