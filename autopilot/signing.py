"""The vehicle's signing state: the key and our timestamp, kept across restarts, and SETUP_SIGNING.

The key comes from `--signing-key FILE` (fixed: SETUP_SIGNING is then refused,
the file is the one place it is set) or from a ground station's SETUP_SIGNING
(MAVProxy `signing setup PASSPHRASE`), which is stored. An all-zero key with a
zero timestamp turns signing off (MAVProxy `signing remove`); once keyed, that
command must itself be signed with the key, like every other frame.

SETUP_SIGNING carries the key in the clear: key a vehicle over a link no one
else hears (loopback, a USB cable), or give both ends the key file.

Who may key the boat (set, change or remove the key): only a disarmed vehicle
takes SETUP_SIGNING, and only from a host the operator trusts: this host
(127.0.0.1, the default) or hosts named with `autopilot --trust-keying-from
HOST`. A key already set is changed or removed only by a frame signed with it.
So a stranger on the network cannot key an unkeyed boat and lock its operator
out (ArduPilot takes SETUP_SIGNING from anyone on an unkeyed link). Every
refusal says why (STATUSTEXT) and is counted.

The store is a small JSON file beside the state file, readable by its owner
only: {"key": hex or null, "timestamp": int, "streams": [[link id, system,
component, last timestamp], ...]}. It is saved every few seconds and at exit,
so after a restart our timestamp starts no earlier than where it was and each
ground station's stream goes on from its last frame: a frame recorded before
the restart is refused as a replay. (ArduPilot keeps the timestamp only, which
lets a frame of the last minute replay once after a restart; a kill -9 here
leaves the frames of the last save interval open to that.)
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from autopilot.outgoing import Outgoing, text
from sailcommon.atomic_file import write_atomically
from sailcommon.mavlink_setup import mavlink
from sailcommon.signing import (
    KEY_LENGTH,
    MAX_TIMESTAMP,
    SETUP_REFUSED_TEXT,
    SIGNING_OFF_TEXT,
    SIGNING_ON_TEXT,
    SigningError,
)

__all__ = [
    "SigningStore",
    "SigningChange",
    "store_path",
    "handle_setup_signing",
    "KeyingContext",
    "TRUSTED_BY_DEFAULT",
]

M = mavlink


def store_path(state_file: Path) -> Path:
    """autopilot-sysid1.json -> autopilot-sysid1.signing.json"""
    return state_file.with_name(state_file.stem + ".signing.json")


Stream = tuple[int, int, int]
"""(link id, system id, component id) of a signed sender"""
_MAX_STORED_STREAMS = 256
_FIELD_MAX = 2**48 - 1


@dataclasses.dataclass(frozen=True, slots=True)
class SigningStore:
    key: bytes | None = None
    timestamp: int = 0
    streams: tuple[tuple[Stream, int], ...] = ()
    """each stream's last accepted timestamp"""

    @staticmethod
    def load(path: Path) -> SigningStore:
        """The stored key and timestamp; nothing for a file not there yet; SigningError (with the path and
        the reason) for one that is not a signing store: starting unkeyed would open the vehicle to anyone."""
        if not path.exists() and not path.is_symlink():
            return SigningStore()
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
            raise SigningError(f"{path}: not a signing store ({err}); remove it to start unkeyed") from None
        if not isinstance(data, dict) or set(data) != {"key", "timestamp", "streams"}:
            raise SigningError(f"{path}: not a signing store (want the keys 'key', 'timestamp' and 'streams')")
        key, timestamp, streams = data["key"], data["timestamp"], data["streams"]
        if not _is_int(timestamp, _FIELD_MAX):
            raise SigningError(f"{path}: 'timestamp' must be an integer 0..2^48-1, got {timestamp!r}")
        timestamp = min(timestamp, MAX_TIMESTAMP)  # a few ticks past it (one per frame signed): back to it
        limits = (255, 255, 255, _FIELD_MAX)
        if not isinstance(streams, list) or len(streams) > _MAX_STORED_STREAMS:
            raise SigningError(f"{path}: 'streams' must be a list of at most {_MAX_STORED_STREAMS}")
        for index, entry in enumerate(streams):
            if not (isinstance(entry, list) and len(entry) == 4 and all(map(_is_int, entry, limits))):
                raise SigningError(f"{path}: streams[{index}] must be [link id, system, component, timestamp]")
        kept = tuple(((e[0], e[1], e[2]), min(e[3], MAX_TIMESTAMP)) for e in streams)
        if key is None:
            return SigningStore(None, timestamp, kept)
        try:
            raw = bytes.fromhex(key) if isinstance(key, str) else b""
        except ValueError:
            raw = b""
        if len(raw) != KEY_LENGTH:
            raise SigningError(f"{path}: 'key' must be {KEY_LENGTH} bytes in hex, or null")
        return SigningStore(raw, timestamp, kept)

    def save(self, path: Path) -> None:
        newest = sorted(self.streams, key=lambda entry: entry[1])[-_MAX_STORED_STREAMS:]
        data = {
            "key": self.key.hex() if self.key is not None else None,
            "timestamp": int(self.timestamp),
            "streams": [[*stream, int(last)] for stream, last in newest],
        }
        write_atomically(path, json.dumps(data) + "\n")


def _is_int(value: object, maximum: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and 0 <= value <= maximum


@dataclasses.dataclass(frozen=True, slots=True)
class SigningChange:
    key: bytes | None
    """the new key; None: signing off"""
    timestamp: int


TRUSTED_BY_DEFAULT = ("127.0.0.1",)
"""the hosts whose SETUP_SIGNING is taken without --trust-keying-from: this one"""


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class KeyingContext:
    """What decides whether a SETUP_SIGNING may be obeyed, besides its content."""

    key_fixed: bool
    """--signing-key FILE sets the key: SETUP_SIGNING never does"""
    timestamp: int
    """our signing timestamp now"""
    sender_host: str
    trusted_hosts: tuple[str, ...] = TRUSTED_BY_DEFAULT
    armed: bool = False
    keyed: bool = False
    """a key is set now"""
    signed_with_key: bool = False
    """the frame is signed with that key"""


def handle_setup_signing(
    message: mavlink.MAVLink_message, *, context: KeyingContext
) -> tuple[SigningChange | None, Outgoing]:
    """SETUP_SIGNING -> (the change to make, or None: refused; the words that say what happened)."""
    timestamp = context.timestamp
    if context.key_fixed:
        return None, text(f"{SETUP_REFUSED_TEXT}: the signing key is set by --signing-key FILE")
    if context.armed:
        return None, text(f"{SETUP_REFUSED_TEXT}: the vehicle is armed (key it disarmed)")
    if context.sender_host not in context.trusted_hosts:
        return None, text(
            f"{SETUP_REFUSED_TEXT}: {context.sender_host} may not key this vehicle "
            "(autopilot --trust-keying-from HOST names who may)"
        )
    if context.keyed and not context.signed_with_key:
        return None, text(f"{SETUP_REFUSED_TEXT}: a key is set; only a frame signed with it changes it")
    key = bytes(message.secret_key)
    initial = int(message.initial_timestamp)
    if len(key) != KEY_LENGTH:
        return None, text(f"{SETUP_REFUSED_TEXT}: a key is {KEY_LENGTH} bytes, got {len(key)}")
    if key == bytes(KEY_LENGTH):
        if initial != 0:
            return None, text(f"{SETUP_REFUSED_TEXT}: an all-zero key turns signing off only with timestamp 0")
        return SigningChange(None, timestamp), text(f"{SIGNING_OFF_TEXT}: unsigned frames are accepted")
    if initial > MAX_TIMESTAMP:
        return None, text(f"{SETUP_REFUSED_TEXT}: initial timestamp {initial} is beyond 2100")
    return SigningChange(key, max(timestamp, initial)), text(
        f"{SIGNING_ON_TEXT}: unsigned frames are refused", severity=M.MAV_SEVERITY_NOTICE
    )
