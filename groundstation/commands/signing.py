"""`groundstation signing`: key the vehicle's MAVLink 2 signing, or turn it off."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from groundstation.client import GroundStationError
from groundstation.commands.common import Failure, add_command, session, signing_key
from sailcommon.cliutil import Parser
from sailcommon.signing import (
    KEY_LENGTH,
    SETUP_REFUSED_TEXT,
    SIGNING_OFF_TEXT,
    SIGNING_ON_TEXT,
    timestamp_from_unix,
)


def add_parsers(commands: Any) -> None:
    signing = commands.add_parser(
        "signing",
        help="key the vehicle's MAVLink 2 signing, or turn it off",
        description="MAVLink 2 signing (docs/protocol.md): once the vehicle has a key it refuses frames not "
        "signed with it. The key is the SHA-256 of the passphrase on --signing-key FILE's first line, as "
        "MAVProxy's 'signing setup PASSPHRASE' makes it.",
    ).add_subparsers(dest="action", metavar="ACTION", required=True, parser_class=Parser)
    setup = add_command(signing, "setup", "send the key of --signing-key FILE to the vehicle (SETUP_SIGNING)")
    setup.add_argument(
        "--current-key",
        type=Path,
        metavar="FILE",
        help="the key the vehicle has now, to sign the change with (default: the vehicle is not keyed yet)",
    )
    add_command(signing, "remove", "turn the vehicle's signing off (signed with --signing-key FILE, its key)")


def _signing(args: argparse.Namespace) -> int:
    """SETUP_SIGNING, then hear the vehicle under the new arrangement: its answer says what it did."""
    key = signing_key(args)
    if key is None:
        raise Failure("groundstation: signing needs --signing-key FILE (the passphrase on its first line)", 2)
    if args.action == "setup":
        current = signing_key(args, "--current-key")
        new_key, initial_timestamp, after = key, timestamp_from_unix(time.time()), key
    else:
        current, new_key, initial_timestamp, after = key, bytes(KEY_LENGTH), 0, None
    with session(args, key=current) as gcs:
        since = len(gcs.statustexts)

        def send() -> None:
            gcs.send(
                gcs.link.setup_signing_encode(gcs.target_system, gcs.target_component, list(new_key), initial_timestamp)
            )

        send()
        answers = (SIGNING_ON_TEXT, SIGNING_OFF_TEXT, SETUP_REFUSED_TEXT)
        try:
            gcs.wait_for(
                lambda _m: any(t.startswith(answers) for t in gcs.texts_since(since)),
                timeout_s=args.timeout,
                what="the vehicle's answer to SETUP_SIGNING",
                resend=send,
            )
        except GroundStationError:
            raise Failure(
                f"groundstation: the vehicle did not answer SETUP_SIGNING within {args.timeout:g} s"
                + (" (is it keyed? then give its key with --current-key FILE)" if current is None else "")
            ) from None
        answer = next(t for t in gcs.texts_since(since) if t.startswith(answers))
        if answer.startswith(SETUP_REFUSED_TEXT):
            raise Failure(f"groundstation: {answer}")
        gcs.sign_with(after)
        gcs.wait_for(
            lambda m: m.get_type() == "HEARTBEAT",
            timeout_s=args.timeout,
            what="a heartbeat " + ("signed with the new key" if after else "after signing was turned off"),
        )
    print(f"system {gcs.target_system}: {answer}")
    return 0


HANDLERS: dict[str, Callable[[argparse.Namespace], int]] = {"signing": _signing}
