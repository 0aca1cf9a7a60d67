"""The MAVLink dialect and codec every program uses, defined once: MAVLink 2 with
ArduPilot's dialect (a superset of common.xml: WIND, the Rover modes), and
`new_link` for one endpoint's encoder/decoder."""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["mavlink", "new_link", "pack", "float32"]


def new_link(*, system_id: int, component_id: int) -> mavlink.MAVLink:
    """A MAVLink 2 encoder/decoder for one endpoint (robust: bad bytes become BAD_DATA, not exceptions)."""
    link = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    link.robust_parsing = True
    return link


def pack(link: mavlink.MAVLink, message: mavlink.MAVLink_message) -> bytes:
    """The message's bytes from this endpoint, with the next sequence number. (pymavlink counts the
    sequence only in MAVLink.send, which writes to a file; we send on sockets ourselves, and a receiver
    measures packet loss by the gaps.)"""
    data = message.pack(link)
    link.seq = (link.seq + 1) % 256
    return bytes(data)


def float32(value: float) -> float:
    """The value a MAVLink float field carries for `value` (round to nearest; beyond float32's range: inf),
    so a value read from a file compares equal to the same value read back over the wire."""
    if not math.isfinite(value):
        return float(value)
    try:
        return float(struct.unpack("<f", struct.pack("<f", value))[0])
    except OverflowError:
        return math.copysign(math.inf, value)
