"""The ground-station failsafe's rule: when a ground station counts as lost (wall time, the shell's clock).

A ground station counts as connected only once its heartbeats have been heard without a gap for
ESTABLISHED_TIMEOUTS x FS_GCS_TOUT_S (10 s by default). A one-shot `groundstation` command talks for a few
seconds and leaves: it never trips the failsafe. Once a ground station has been connected (`watch`,
MAVProxy, QGroundControl, a scenario run), silence longer than FS_GCS_TOUT_S is a loss, as ArduPilot's
FS_GCS counts only after it has heard a ground station.
"""

from __future__ import annotations

import dataclasses

__all__ = ["ESTABLISHED_TIMEOUTS", "GcsLinkWatch"]

ESTABLISHED_TIMEOUTS = 2.0
"""heartbeats heard without a gap for this many FS_GCS_TOUT_S make a connection"""


@dataclasses.dataclass(slots=True)
class GcsLinkWatch:
    run_start_s: float | None = None
    """when the current unbroken run of heartbeats began"""
    last_s: float | None = None
    """the last ground-station heartbeat"""
    established: bool = False
    """a ground station has been connected (stays so: a later silence is a loss)"""

    def heartbeat(self, now_s: float, *, timeout_s: float) -> None:
        if self.last_s is None or self.run_start_s is None or now_s - self.last_s > timeout_s:
            self.run_start_s = now_s
        self.last_s = now_s
        if now_s - self.run_start_s >= ESTABLISHED_TIMEOUTS * timeout_s:
            self.established = True

    def lost(self, now_s: float, *, timeout_s: float) -> bool:
        return self.established and self.last_s is not None and now_s - self.last_s > timeout_s
