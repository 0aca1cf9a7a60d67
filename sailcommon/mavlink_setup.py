"""The MAVLink dialect and codec every program uses, defined once: MAVLink 2 with
ArduPilot's dialect (a superset of common.xml: WIND, the Rover modes), and
`new_link` for one endpoint's encoder/decoder."""

from __future__ import annotations

import math
import struct
from typing import ClassVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["mavlink", "new_link", "pack", "float32", "AvailableModesMessage", "ProtocolVersionMessage"]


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


class ProtocolVersionMessage(mavlink.MAVLink_message):
    """PROTOCOL_VERSION (300), which pymavlink's dialects no longer define, though MAV_CMD_REQUEST_PROTOCOL_VERSION
    (519) asks for it: versions x 100 (200 = MAVLink 2), the 8-byte hashes of the definitions and the library."""

    id = 300
    msgname = "PROTOCOL_VERSION"
    fieldnames: ClassVar[list] = ["version", "min_version", "max_version", "spec_version_hash", "library_version_hash"]
    ordered_fieldnames = fieldnames
    fieldtypes: ClassVar[list] = ["uint16_t", "uint16_t", "uint16_t", "uint8_t", "uint8_t"]
    fielddisplays_by_name: ClassVar[dict[str, str]] = {}
    fieldenums_by_name: ClassVar[dict[str, str]] = {}
    fieldunits_by_name: ClassVar[dict[str, str]] = {}
    native_format = bytearray(b"<HHHBB")
    orders: ClassVar[list] = [0, 1, 2, 3, 4]
    lengths: ClassVar[list] = [1, 1, 1, 8, 8]
    array_lengths: ClassVar[list] = [0, 0, 0, 8, 8]
    crc_extra = 217
    unpacker = struct.Struct("<HHH8B8B")
    instance_field = None
    instance_offset = -1

    def __init__(self, version: int, min_version: int, max_version: int, spec_version_hash, library_version_hash):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field, self._instance_offset = None, -1
        self.version, self.min_version, self.max_version = version, min_version, max_version
        self.spec_version_hash, self.library_version_hash = list(spec_version_hash), list(library_version_hash)

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(
            self.version, self.min_version, self.max_version, *self.spec_version_hash, *self.library_version_hash
        )
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


class AvailableModesMessage(mavlink.MAVLink_message):
    """AVAILABLE_MODES (435, development.xml; QGroundControl asks for it to list a vehicle's modes): one mode of
    number_modes, by index from 1, with its MAVLink standard mode, custom mode, properties and name. Defined here,
    as development.xml's module defines it, so that no process pays 25 ms to import that whole dialect."""

    id = 435
    msgname = "AVAILABLE_MODES"
    fieldnames: ClassVar[list] = [
        "number_modes",
        "mode_index",
        "standard_mode",
        "custom_mode",
        "properties",
        "mode_name",
    ]
    ordered_fieldnames: ClassVar[list] = [
        "custom_mode", "properties", "number_modes", "mode_index", "standard_mode", "mode_name",
    ]  # fmt: skip
    fieldtypes: ClassVar[list] = ["uint8_t", "uint8_t", "uint8_t", "uint32_t", "uint32_t", "char"]
    fielddisplays_by_name: ClassVar[dict[str, str]] = {"properties": "bitmask"}
    fieldenums_by_name: ClassVar[dict[str, str]] = {"standard_mode": "MAV_STANDARD_MODE"}
    fieldunits_by_name: ClassVar[dict[str, str]] = {}
    native_format = bytearray(b"<IIBBBc")
    orders: ClassVar[list] = [2, 3, 4, 0, 1, 5]
    lengths: ClassVar[list] = [1, 1, 1, 1, 1, 1]
    array_lengths: ClassVar[list] = [0, 0, 0, 0, 0, 35]
    crc_extra = 134
    unpacker = struct.Struct("<IIBBB35s")
    instance_field = None
    instance_offset = -1

    def __init__(
        self,
        number_modes: int,
        mode_index: int,
        standard_mode: int,
        custom_mode: int,
        properties: int,
        mode_name: bytes,
    ):
        mavlink.MAVLink_message.__init__(self, self.id, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field, self._instance_offset = None, -1
        self.number_modes, self.mode_index, self.standard_mode = number_modes, mode_index, standard_mode
        self.custom_mode, self.properties = custom_mode, properties
        self._mode_name_raw = mode_name
        self.mode_name = mode_name.split(b"\x00", 1)[0].decode("ascii", errors="replace")

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(
            self.custom_mode,
            self.properties,
            self.number_modes,
            self.mode_index,
            self.standard_mode,
            self._mode_name_raw,
        )
        return self._pack(mav, self.crc_extra, payload, force_mavlink1=force_mavlink1)


# Registered so every parser here decodes them too (ArduPilot's dialect, as pymavlink ships it, lacks both).
mavlink.mavlink_map.setdefault(AvailableModesMessage.id, AvailableModesMessage)
mavlink.mavlink_map.setdefault(ProtocolVersionMessage.id, ProtocolVersionMessage)
