"""The heading loop's timing in real time: each frame's wall-clock period against the sensor time it covers,
late and skipped frames counted, and what to say when the vehicle falls behind (docs/protocol.md, "When the
vehicle falls behind"). The shell (autopilot.process) feeds it the wall clock; nothing here reads a clock."""

from __future__ import annotations

import collections
import dataclasses

import numpy as np

__all__ = ["LATE_FACTOR", "REPORT_INTERVAL_S", "LoopWatch", "LoopSummary"]

LATE_FACTOR = 1.5
"""a frame is late when its wall-clock period exceeds this many times the sensor time it covers"""
REPORT_INTERVAL_S = 10.0
"""late or skipped frames are said at most this often (a starved machine must not also flood the link)"""
_KEPT_PERIODS = 6000
"""the periods the percentiles are taken over: the last 10 minutes at 10 Hz"""


@dataclasses.dataclass(frozen=True, slots=True)
class LoopSummary:
    frames: int
    late: int
    skipped: int
    p50_ms: float
    p99_ms: float
    max_ms: float

    def text(self) -> str:
        return (
            f"loop: {self.frames} frames, period p50 {self.p50_ms:.0f} ms, p99 {self.p99_ms:.0f} ms, max "
            f"{self.max_ms:.0f} ms; {self.late} late, {self.skipped} skipped"
        )


class LoopWatch:
    def __init__(self) -> None:
        self._last: tuple[float, float] | None = None  # (wall s, sensor s) of the last frame
        self._periods_s: collections.deque[float] = collections.deque(maxlen=_KEPT_PERIODS)
        self._max_s = 0.0
        self._frame_period_s: float | None = None
        self.frames = self.late = self.skipped = 0
        self._reported = (0, 0)  # late, skipped at the last report
        self._next_report_s: float | None = None

    def frame(self, wall_s: float, sensor_s: float) -> None:
        """A new frame handled at wall_s, of sensor time sensor_s. The frame period is the shortest step of
        sensor time seen; a step of more than one and a half of them is frames that never came (skipped)."""
        self.frames += 1
        if self._last is not None:
            wall_period, sensor_period = wall_s - self._last[0], sensor_s - self._last[1]
            if sensor_period > 0:
                self._frame_period_s = min(self._frame_period_s or sensor_period, sensor_period)
            self._periods_s.append(wall_period)
            self._max_s = max(self._max_s, wall_period)
            if sensor_period > 0 and wall_period > LATE_FACTOR * sensor_period:
                self.late += 1
            if self._frame_period_s and sensor_period > 1.5 * self._frame_period_s:
                self.skipped += int(round(sensor_period / self._frame_period_s)) - 1
        self._last = (wall_s, sensor_s)

    def report(self, wall_s: float) -> str | None:
        """What to say now: the late and skipped frames since the last report, at most every REPORT_INTERVAL_S."""
        if self._next_report_s is not None and wall_s < self._next_report_s:
            return None
        late, skipped = self.late - self._reported[0], self.skipped - self._reported[1]
        if not (late or skipped):
            return None
        self._reported = (self.late, self.skipped)
        self._next_report_s = wall_s + REPORT_INTERVAL_S
        summary = self.summary()
        return (
            f"Loop behind: {late} late and {skipped} skipped frame(s) (period p99 {summary.p99_ms:.0f} ms, "
            f"max {summary.max_ms:.0f} ms); the safety layer runs on every frame that comes"
        )

    def summary(self) -> LoopSummary:
        periods_ms = np.asarray(self._periods_s) * 1e3
        p50, p99 = (float(np.percentile(periods_ms, q)) for q in (50, 99)) if len(periods_ms) else (0.0, 0.0)
        return LoopSummary(self.frames, self.late, self.skipped, p50, p99, self._max_s * 1e3)
