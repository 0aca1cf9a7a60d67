"""MAVLink 2 message signing, both ends of the ground-station link, defined once.

A key is 32 bytes. As in MAVProxy (`signing setup PASSPHRASE`, `signing key
PASSPHRASE`) and Mission Planner, a passphrase gives the key as its SHA-256,
so the same passphrase keys our vehicle, our ground station and theirs. A key
file holds the passphrase on its first line.

A signed frame carries a link id, a 48-bit timestamp (10 us since 2015-01-01
UTC) and the first 6 bytes of SHA-256(key + frame). A frame is accepted when
its signature is right and its timestamp is newer than the last one of its
stream (link id, system, component): a replay fails. A stream not heard
before must be no more than a minute behind our own timestamp, which never
goes back (it follows the wall clock, the newest accepted frame, and is
persisted by the vehicle), so a frame recorded before a restart fails too.
Unsigned frames are refused, except RADIO_STATUS (and RADIO, its older
SiK name), which a telemetry radio injects unsigned (as ArduPilot allows).

pymavlink checks signatures too, but records a stream's timestamp before it
checks the signature: one forged frame with a huge timestamp would lock the
real ground station out. Here a timestamp counts only once its frame is
proven.
"""

from __future__ import annotations

import hashlib
import hmac
import math
from collections.abc import Iterable
from pathlib import Path

from sailcommon.mavlink_setup import mavlink

__all__ = [
    "KEY_LENGTH",
    "MAX_TIMESTAMP",
    "NEW_STREAM_WINDOW",
    "SigningError",
    "SIGNING_ON_TEXT",
    "SIGNING_OFF_TEXT",
    "SETUP_REFUSED_TEXT",
    "UNSIGNED_ALLOWED",
    "key_from_passphrase",
    "load_key_file",
    "timestamp_from_unix",
    "start_signing",
    "stop_signing",
    "advance_timestamp",
    "is_signed",
    "check_frame",
]

M = mavlink
KEY_LENGTH = 32
SIGNING_EPOCH_UNIX_S = 1420070400  # 2015-01-01T00:00:00Z
_TICKS_PER_S = 100_000  # the timestamp counts 10 us
MAX_TIMESTAMP = (4102444800 - SIGNING_EPOCH_UNIX_S) * _TICKS_PER_S
"""2100-01-01: later timestamps are refused, and ours never passes it. The field is 48 bits (2104); the
years between leave room for pymavlink's one tick per signed frame, so a key holder with a wild clock
cannot make the timestamps wrap."""
NEW_STREAM_WINDOW = 60 * _TICKS_PER_S
"""how far behind our timestamp a stream not heard before may start (the MAVLink signing spec's minute)"""
UNSIGNED_ALLOWED = frozenset({M.MAVLINK_MSG_ID_RADIO_STATUS, M.MAVLINK_MSG_ID_RADIO})
_MAX_STREAMS = 256
_SIGNATURE_LENGTH = 13


SIGNING_ON_TEXT = "Signing on"
SIGNING_OFF_TEXT = "Signing off"
SETUP_REFUSED_TEXT = "SETUP_SIGNING refused"
"""how the vehicle's STATUSTEXT answer to SETUP_SIGNING begins (it has no ACK message of its own)"""


class SigningError(ValueError):
    """A key file that cannot be used, with its path and the reason."""


def key_from_passphrase(passphrase: str) -> bytes:
    """MAVProxy's key for a passphrase: SHA-256 of its ASCII bytes."""
    try:
        data = passphrase.encode("ascii")
    except UnicodeEncodeError as err:
        raise SigningError("a signing passphrase is ASCII (MAVProxy reads it so)") from err
    return hashlib.sha256(data).digest()


def load_key_file(path: str | Path) -> bytes:
    """The key of the passphrase on the file's first line (surrounding blanks ignored)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise SigningError(f"{path}: cannot read the signing key file: {err.strerror or err}") from err
    try:
        lines = raw.decode("ascii").splitlines()
    except UnicodeDecodeError as err:
        raise SigningError(f"{path}: a signing passphrase is ASCII (byte {err.start} is not)") from err
    passphrase = lines[0].strip() if lines else ""
    if not passphrase:
        raise SigningError(f"{path}: the first line should hold the signing passphrase; it is empty")
    if len(passphrase) < 8:
        raise SigningError(f"{path}: the signing passphrase has {len(passphrase)} characters; use at least 8")
    return key_from_passphrase(passphrase)


def timestamp_from_unix(unix_s: float) -> int:
    """The signing timestamp of a wall-clock time (before 2015: 0)."""
    if not math.isfinite(unix_s):
        return 0
    return min(max(int((unix_s - SIGNING_EPOCH_UNIX_S) * _TICKS_PER_S), 0), MAX_TIMESTAMP)


def start_signing(
    link: mavlink.MAVLink,
    key: bytes,
    *,
    timestamp: int,
    link_id: int = 0,
    streams: Iterable[tuple[tuple[int, int, int], int]] = (),
) -> None:
    """Sign everything `link` packs from now on, and check what it is given with `check_frame`.
    streams: each (link id, system, component) stream's last timestamp, as a restart finds them."""
    if len(key) != KEY_LENGTH:
        raise SigningError(f"a signing key is {KEY_LENGTH} bytes, got {len(key)}")
    signing = link.signing
    same_key = signing.secret_key == bytes(key)
    signing.secret_key = bytes(key)
    signing.sign_outgoing = True
    signing.link_id = link_id & 0xFF
    signing.timestamp = min(max(int(timestamp), signing.timestamp), MAX_TIMESTAMP)
    # The same key again (a repeated SETUP_SIGNING) keeps what each stream has sent: forgetting it would
    # let a frame of the last minute be replayed.
    signing.stream_timestamps = {**(signing.stream_timestamps if same_key else {}), **dict(streams)}


def stop_signing(link: mavlink.MAVLink) -> None:
    signing = link.signing
    signing.secret_key = None
    signing.sign_outgoing = False
    signing.stream_timestamps = {}


def advance_timestamp(link: mavlink.MAVLink, timestamp: int) -> None:
    """Our timestamp follows the clock, never back (pymavlink adds one per frame it signs)."""
    link.signing.timestamp = min(max(link.signing.timestamp, int(timestamp)), MAX_TIMESTAMP)


def is_signed(frame: bytes) -> bool:
    return len(frame) > 2 and frame[0] == M.PROTOCOL_MARKER_V2 and bool(frame[2] & M.MAVLINK_IFLAG_SIGNED)


def check_frame(link: mavlink.MAVLink, message: mavlink.MAVLink_message) -> str | None:
    """None when `link` (keyed by `start_signing`) accepts the parsed message; otherwise why not.

    Refusals: unsigned (MAVLink 1 included), a wrong signature, a timestamp not newer than its stream's
    last one (a replay), a new stream more than a minute behind our timestamp, a timestamp beyond 2100."""
    signing = link.signing
    key = signing.secret_key
    if key is None:
        return None
    frame = bytes(message.get_msgbuf())
    if not is_signed(frame) or len(frame) < _SIGNATURE_LENGTH + 12:
        if message.get_msgId() in UNSIGNED_ALLOWED:
            return None
        return "unsigned"
    expected = hashlib.sha256(key + frame[:-6]).digest()[:6]
    if not hmac.compare_digest(expected, frame[-6:]):
        return "wrong signature"
    link_id = frame[-_SIGNATURE_LENGTH]
    timestamp = int.from_bytes(frame[-12:-6], "little")
    if timestamp > MAX_TIMESTAMP:
        return "timestamp beyond 2100 (a wild clock)"
    stream = (link_id, message.get_srcSystem(), message.get_srcComponent())
    last = signing.stream_timestamps.get(stream)
    if last is not None and timestamp <= last:
        return "replayed (timestamp not newer than the last of its stream)"
    if last is None and timestamp + NEW_STREAM_WINDOW < signing.timestamp:
        return "too old (a new stream more than a minute behind our timestamp)"
    if last is None and len(signing.stream_timestamps) >= _MAX_STREAMS:
        oldest = min(signing.stream_timestamps, key=signing.stream_timestamps.__getitem__)
        del signing.stream_timestamps[oldest]
    signing.stream_timestamps[stream] = timestamp
    signing.timestamp = min(max(signing.timestamp, timestamp), MAX_TIMESTAMP)
    return None
