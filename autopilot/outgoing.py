"""What a ground-station handler answers: a message, a STATUSTEXT that says why, or both.

Handlers are pure: they take a message and return `Outgoing`s; the process
sends them (the text first, so a ground station has the reason when it reads
the ACK)."""

from __future__ import annotations

import dataclasses

from sailcommon.mavlink_setup import mavlink

__all__ = ["Outgoing", "text"]


@dataclasses.dataclass(frozen=True, slots=True)
class Outgoing:
    message: mavlink.MAVLink_message | None
    peer: tuple[int, int] | None = None
    """(system, component) of the ground station it answers, when it answers one"""
    text: str | None = None
    """a STATUSTEXT to send before the message (why something was refused, what was done)"""
    severity: int = mavlink.MAV_SEVERITY_WARNING


def text(words: str, *, severity: int = mavlink.MAV_SEVERITY_WARNING) -> Outgoing:
    """A STATUSTEXT alone."""
    return Outgoing(None, text=words, severity=severity)
