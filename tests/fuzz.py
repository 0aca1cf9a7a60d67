"""Hostile datagrams for the process-level fuzz test and benchmark: every message type a program
handles, with wild field values (NaN, inf, huge, negative, random bytes), sent whole, truncated, with a
broken checksum, or as noise. Seeded: a failing run can be replayed."""

from __future__ import annotations

import struct
import time

import numpy as np

from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link
from sailcommon.signing import start_signing, timestamp_from_unix

# What the autopilot's ground-station side and simulator side, and sitl, read (docs/protocol.md).
GCS_MESSAGES = (
    "HEARTBEAT",
    "COMMAND_LONG",
    "COMMAND_INT",
    "SET_MODE",
    "MISSION_COUNT",
    "MISSION_ITEM_INT",
    "MISSION_ITEM",
    "MISSION_REQUEST_INT",
    "MISSION_REQUEST",
    "MISSION_REQUEST_LIST",
    "MISSION_ACK",
    "MISSION_CLEAR_ALL",
    "MISSION_SET_CURRENT",
    "PARAM_REQUEST_LIST",
    "PARAM_REQUEST_READ",
    "PARAM_SET",
    "FILE_TRANSFER_PROTOCOL",
    "SET_POSITION_TARGET_GLOBAL_INT",
    "REQUEST_DATA_STREAM",
)
SIGNED_GCS_MESSAGES = (*GCS_MESSAGES, "SETUP_SIGNING")
"""for a vehicle with a fixed key (an unkeyed one would take a random key, and no one could talk to it)"""
SIM_MESSAGES = ("HEARTBEAT", "HIL_GPS", "ATTITUDE", "NAMED_VALUE_FLOAT", "HIL_ACTUATOR_CONTROLS")
_WILD_FLOATS = (0.0, -0.0, 1.0, -1.0, 1e-45, 3.4e38, -3.4e38, 1e20, float("nan"), float("inf"), float("-inf"))
_INT_RANGES = {
    "uint8_t": (0, 2**8 - 1),
    "int8_t": (-(2**7), 2**7 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int16_t": (-(2**15), 2**15 - 1),
    "uint32_t": (0, 2**32 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint64_t": (0, 2**63 - 1),
    "int64_t": (-(2**63), 2**63 - 1),
}


def _value(rng: np.random.Generator, kind: str, length: int):
    if kind == "char":
        return bytes(rng.integers(0, 256, size=max(1, length), dtype=np.uint8))
    if length:
        return [_value(rng, kind, 0) for _ in range(length)]
    if kind in ("float", "double"):
        if rng.random() < 0.5:
            return float(_WILD_FLOATS[int(rng.integers(len(_WILD_FLOATS)))])
        return float(np.float32(rng.normal(0.0, 10.0 ** rng.integers(0, 8))))
    low, high = _INT_RANGES[kind]
    if rng.random() < 0.3:
        return int((low, high, 0, 1)[int(rng.integers(4))])
    return int(rng.integers(low, high, endpoint=True))


def random_message(rng: np.random.Generator, name: str):
    cls = M.mavlink_map[getattr(M, f"MAVLINK_MSG_ID_{name}")]
    # fieldtypes follow fieldnames; array_lengths follow the wire order (ordered_fieldnames)
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths, strict=True))
    values = [_value(rng, kind, lengths[name]) for name, kind in zip(cls.fieldnames, cls.fieldtypes, strict=True)]
    message = cls(*values)
    if "target_system" in cls.fieldnames and rng.random() < 0.7:
        message.target_system = 1  # mostly addressed to the vehicle, so the handlers run
    return message


def datagrams(seed: int, names: tuple[str, ...], count: int, *, system_id: int = 255, key: bytes | None = None):
    """Yield `count` hostile datagrams: 60 % whole messages, the rest truncated, with a flipped byte (bad CRC)
    or noise. key: sign them with it (MAVLink 2 signing)."""
    rng = np.random.default_rng(seed)
    link = new_link(system_id=system_id, component_id=190)
    if key is not None:
        start_signing(link, key, timestamp=timestamp_from_unix(time.time()))
    for _ in range(count):
        name = names[int(rng.integers(len(names)))]
        try:
            data = random_message(rng, name).pack(link)
        except (struct.error, OverflowError, ValueError, TypeError):
            data = bytes(rng.integers(0, 256, size=int(rng.integers(1, 300)), dtype=np.uint8))
        roll = rng.random()
        if roll < 0.15:
            data = data[: int(rng.integers(1, max(2, len(data))))]
        elif roll < 0.3:
            index = int(rng.integers(len(data)))
            data = data[:index] + bytes([data[index] ^ 0xFF]) + data[index + 1 :]
        elif roll < 0.4:
            data = bytes(rng.integers(0, 256, size=int(rng.integers(1, 300)), dtype=np.uint8))
        yield data
