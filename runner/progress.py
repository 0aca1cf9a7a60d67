"""The progress bar of a scenario run: simulated time against the limit, and the distance still to go
to the target (straight line), on stderr; nothing when not wanted (--json -, not a terminal)."""

from __future__ import annotations

import math
from types import TracebackType
from typing import Any

from runner.scenario import Scenario

__all__ = ["ProgressBar"]


class ProgressBar:
    def __init__(self, scenario: Scenario, *, enabled: bool) -> None:
        self.scenario = scenario
        self.enabled = enabled
        self._goal = scenario.waypoints_xy_m[-1]
        self._progress: Any = None
        self._task: Any = None

    def __enter__(self) -> ProgressBar:
        if self.enabled:
            from rich.console import Console
            from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

            self._progress = Progress(
                TextColumn("{task.description}"),
                BarColumn(),
                TextColumn("sim {task.completed:6.1f} / {task.total:g} s"),
                TextColumn("{task.fields[to_go]}"),
                TimeElapsedColumn(),
                console=Console(stderr=True),
                transient=True,
            )
            self._progress.start()
            self._task = self._progress.add_task(
                self.scenario.name, total=self.scenario.max_sim_time_s, to_go="starting"
            )
        return self

    def update(self, sim_s: float, x_m: float, y_m: float) -> None:
        if self._progress is None or self._task is None:
            return
        to_go = math.dist((x_m, y_m), self._goal) if math.isfinite(x_m) and math.isfinite(y_m) else math.nan
        self._progress.update(
            self._task, completed=min(sim_s, self.scenario.max_sim_time_s), to_go=f"{to_go:6.1f} m to go"
        )

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        if self._progress is not None:
            self._progress.stop()
