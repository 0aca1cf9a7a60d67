"""MAVLink 2 signing on the ground-station link: the frame check against pymavlink's own signer and
verifier (a second implementation), replays, forged timestamps, the vehicle's store across restarts,
SETUP_SIGNING, and the `groundstation` command against a real autopilot process."""

import dataclasses
import hashlib
import json
import socket
import stat
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.params import ParameterTable
from autopilot.polar import polar_from
from autopilot.process import Autopilot, AutopilotConfig
from autopilot.signing import KeyingContext, SigningStore, handle_setup_signing, store_path
from groundstation.cli import main as groundstation
from sailcommon.boat import reference_boat_params
from sailcommon.mavlink_setup import mavlink as M
from sailcommon.mavlink_setup import new_link, pack
from sailcommon.signing import (
    MAX_TIMESTAMP,
    SigningError,
    check_frame,
    key_from_passphrase,
    load_key_file,
    start_signing,
    timestamp_from_unix,
)
from sitl_harness import running_autopilot

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

KEY = key_from_passphrase("correct horse battery")
OTHER_KEY = key_from_passphrase("a different passphrase")


def _gcs(key=KEY, *, timestamp=None, system_id=255, link_id=0):
    link = new_link(system_id=system_id, component_id=190)
    if key is not None:
        start_signing(link, key, timestamp=timestamp or timestamp_from_unix(time.time()), link_id=link_id)
    return link


def _vehicle_side(key=KEY):
    link = new_link(system_id=1, component_id=1)
    start_signing(link, key, timestamp=timestamp_from_unix(time.time()))
    return link


def _parsed(data: bytes):
    return next(m for m in new_link(system_id=1, component_id=1).parse_buffer(data) or [] if m.get_type() != "BAD_DATA")


def _heartbeat(link):
    return pack(link, link.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0))


def test_the_key_is_mavproxys_the_sha256_of_the_passphrase(tmp_path):
    assert hashlib.sha256(b"correct horse battery").digest() == KEY
    path = tmp_path / "key.txt"
    path.write_text("  correct horse battery  \nsecond line ignored\n")
    assert load_key_file(path) == KEY
    for content, reason in [(b"", "empty"), (b"short\n", "at least 8"), (b"caf\xe9 au lait\n", "ASCII")]:
        path.write_bytes(content)
        with pytest.raises(SigningError, match=reason) as err:
            load_key_file(path)
        assert str(path) in str(err.value)
    with pytest.raises(SigningError, match="cannot read"):
        load_key_file(tmp_path / "missing.txt")


def test_a_frame_we_sign_is_verified_by_pymavlink_and_one_pymavlink_signs_by_us():
    ours = _gcs()
    theirs = new_link(system_id=1, component_id=1)
    theirs.signing.secret_key = KEY  # pymavlink's own verifier
    theirs.signing.timestamp = ours.signing.timestamp - 10
    message = theirs.parse_buffer(_heartbeat(ours))[0]
    assert message.get_type() == "HEARTBEAT" and message._signed
    signer = new_link(system_id=255, component_id=190)
    signer.signing.secret_key, signer.signing.sign_outgoing = KEY, True
    signer.signing.timestamp = timestamp_from_unix(time.time())
    assert check_frame(_vehicle_side(), _parsed(_heartbeat(signer))) is None


def test_unsigned_wrongly_signed_replayed_and_stale_frames_are_refused():
    vehicle = _vehicle_side()
    sender = _gcs()
    first = _heartbeat(sender)
    assert check_frame(vehicle, _parsed(first)) is None
    assert check_frame(vehicle, _parsed(first)) == "replayed (timestamp not newer than the last of its stream)"
    assert check_frame(vehicle, _parsed(_heartbeat(_gcs(None)))) == "unsigned"
    assert check_frame(vehicle, _parsed(_heartbeat(_gcs(OTHER_KEY)))) == "wrong signature"
    stale = _gcs(timestamp=vehicle.signing.timestamp - 2 * 60 * 100_000, system_id=77)
    assert check_frame(vehicle, _parsed(_heartbeat(stale))).startswith("too old")
    v1 = M.MAVLink(None, srcSystem=255, srcComponent=190)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    beat = v1.heartbeat_encode(M.MAV_TYPE_GCS, 0, 0, 0, 0).pack(v1, force_mavlink1=True)
    assert check_frame(vehicle, new_link(system_id=1, component_id=1).parse_buffer(beat)[0]) == "unsigned"
    radio = _gcs(None)
    assert check_frame(vehicle, _parsed(pack(radio, radio.radio_status_encode(200, 190, 100, 50, 40, 0, 0)))) is None
    assert check_frame(vehicle, _parsed(_heartbeat(sender))) is None  # the real one goes on


def test_a_forged_frame_with_a_far_timestamp_does_not_lock_the_real_sender_out():
    """pymavlink records a stream's timestamp before it checks the signature; we do not."""
    vehicle = _vehicle_side()
    sender = _gcs()
    assert check_frame(vehicle, _parsed(_heartbeat(sender))) is None
    forged = bytearray(_heartbeat(_gcs(OTHER_KEY, timestamp=2**47)))
    assert check_frame(vehicle, _parsed(bytes(forged))) == "wrong signature"
    assert check_frame(vehicle, _parsed(_heartbeat(sender))) is None
    assert vehicle.signing.timestamp < 2**47


@settings(max_examples=300, deadline=None)
@given(position=st.integers(0, 200), value=st.integers(0, 255), payload=st.binary(max_size=60))
def test_any_tampering_is_refused_and_never_raises(position, value, payload):
    vehicle = _vehicle_side()
    link = _gcs()
    frame = bytearray(pack(link, link.statustext_encode(4, payload.ljust(50, b"\0")[:50])))
    index = position % len(frame)
    if frame[index] == value:
        return
    frame[index] = value
    for message in new_link(system_id=1, component_id=1).parse_buffer(bytes(frame)) or []:
        if message.get_type() == "BAD_DATA":
            continue
        verdict = check_frame(vehicle, message)
        # a flipped byte is either caught by the CRC, or by the signature; never accepted
        assert verdict is not None or (index < 10 and message.get_type() != "STATUSTEXT")


def _setup(key: bytes, initial: int):
    return _parsed(pack(_gcs(None), _gcs(None).setup_signing_encode(1, 1, list(key), initial)))


LOCAL = KeyingContext(key_fixed=False, timestamp=10, sender_host="127.0.0.1")


def test_setup_signing_sets_turns_off_and_is_refused_with_the_reason():
    change, answer = handle_setup_signing(_setup(KEY, 5), context=LOCAL)
    assert change.key == KEY and change.timestamp == 10 and answer.text.startswith("Signing on")
    change, answer = handle_setup_signing(_setup(bytes(32), 0), context=LOCAL)
    assert change.key is None and answer.text.startswith("Signing off")
    for message, context, reason in [
        (_setup(KEY, 5), dataclasses.replace(LOCAL, key_fixed=True), "--signing-key"),
        (_setup(bytes(32), 9), LOCAL, "timestamp 0"),
        (_setup(KEY, 2**60), LOCAL, "beyond 2100"),
    ]:
        change, answer = handle_setup_signing(message, context=context)
        assert change is None and reason in answer.text


def test_keying_needs_a_disarmed_vehicle_a_trusted_host_and_the_key_it_changes():
    """Issue 25: a stranger on the network cannot key an unkeyed boat; an armed boat is never re-keyed; a key
    once set changes only by a frame signed with it."""
    stranger = dataclasses.replace(LOCAL, sender_host="127.0.0.2")
    cases = [
        (stranger, "127.0.0.2 may not key this vehicle"),
        (dataclasses.replace(LOCAL, armed=True), "armed"),
        (dataclasses.replace(LOCAL, keyed=True, signed_with_key=False), "only a frame signed with it"),
    ]
    for context, reason in cases:
        for message in (_setup(KEY, 5), _setup(bytes(32), 0)):  # set and remove alike
            change, answer = handle_setup_signing(message, context=context)
            assert change is None and reason in answer.text, (context, answer.text)
    named = dataclasses.replace(stranger, trusted_hosts=("127.0.0.1", "127.0.0.2"))  # --trust-keying-from
    assert handle_setup_signing(_setup(KEY, 5), context=named)[0].key == KEY
    rekey = dataclasses.replace(LOCAL, keyed=True, signed_with_key=True)
    assert handle_setup_signing(_setup(OTHER_KEY, 5), context=rekey)[0].key == OTHER_KEY


def test_the_store_refuses_what_is_not_a_store_by_path(tmp_path):
    path = tmp_path / "s.signing.json"
    SigningStore(KEY, 123, (((0, 255, 190), 99),)).save(path)
    assert SigningStore.load(path) == SigningStore(KEY, 123, (((0, 255, 190), 99),))
    assert stat.S_IMODE(path.stat().st_mode) == 0o600  # a secret: its owner only
    for content in ["{", "[]", '{"key": "zz", "timestamp": 1, "streams": []}', '{"key": null, "timestamp": -1}']:
        path.write_text(content)
        with pytest.raises(SigningError) as err:
            SigningStore.load(path)
        assert str(path) in str(err.value)


@pytest.fixture
def keyed_vehicle(tmp_path):
    """An autopilot object on real sockets, keyed by SETUP_SIGNING from an unsigned ground station."""
    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(0.3)

    def start():
        config = AutopilotConfig(
            sim_address=("127.0.0.1", 9), gcs_targets=(listener.getsockname(),), state_file=tmp_path / "state.json"
        )
        return Autopilot(config, boat=reference_boat_params(), polar=polar_from(None), params=ParameterTable())

    vehicle = start()
    yield vehicle, listener, start
    vehicle.close()
    listener.close()


def _exchange(vehicle, listener, data: bytes, *, key=KEY, host: str = "127.0.0.1"):
    """Send one datagram to the vehicle (from `host`: 127.0.0.2 stands in for a host on the network); -> the
    messages it answers that `key` accepts."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind((host, 0))
        sock.sendto(data, vehicle.gcs_address)
    deadline = time.monotonic() + 2
    while vehicle.counters["gcs_messages"] + vehicle.counters.get("refused_frames", 0) == vehicle._seen:
        vehicle._drain(vehicle.gcs_sock)
        if time.monotonic() > deadline:
            break
    vehicle._seen = vehicle.counters["gcs_messages"] + vehicle.counters.get("refused_frames", 0)
    reader = _gcs(key, system_id=254)
    replies = []
    while True:
        try:
            reply, _ = listener.recvfrom(65535)
        except (TimeoutError, BlockingIOError):
            return replies
        replies += [m for m in _all(reply) if key is None or check_frame(reader, m) is None]
        listener.settimeout(0.05)


def _all(data):
    return [m for m in new_link(system_id=254, component_id=1).parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


def _param_read(link):
    return pack(link, link.param_request_read_encode(1, 1, b"CTL_R", -1))


def test_a_keyed_vehicle_answers_only_signed_frames_and_a_restart_keeps_key_and_streams(keyed_vehicle):
    vehicle, listener, start = keyed_vehicle
    vehicle._seen = 0
    setup = pack(_gcs(None), _gcs(None).setup_signing_encode(1, 1, list(KEY), 0))
    answered = _exchange(vehicle, listener, setup, key=None)  # answered unsigned, as it was asked
    assert any(m.get_type() == "STATUSTEXT" and m.text.startswith("Signing on") for m in answered)
    assert stat.S_IMODE(store_path(vehicle.config.state_file).stat().st_mode) == 0o600
    gcs = _gcs()
    signed = _param_read(gcs)
    assert [m.param_id for m in _exchange(vehicle, listener, signed) if m.get_type() == "PARAM_VALUE"] == ["CTL_R"]
    for refused in (signed, _param_read(_gcs(None)), _param_read(_gcs(OTHER_KEY))):  # replay, unsigned, wrong
        assert not [m for m in _exchange(vehicle, listener, refused, key=None) if m.get_type() == "PARAM_VALUE"]
    assert vehicle.counters["refused_frames"] == 3
    vehicle._next_refusal_report = 0.0
    vehicle._refuse(("127.0.0.1", 9), "unsigned")
    texts = [m.text for m in _exchange(vehicle, listener, b"", key=KEY) if m.get_type() == "STATUSTEXT"]
    assert any("Refused" in t and "frame(s)" in t for t in texts)
    vehicle.close()

    again = start()  # a restart: the key and each stream's last timestamp come back from the store
    again._seen = 0
    try:
        assert not [m for m in _exchange(again, listener, signed, key=None) if m.get_type() == "PARAM_VALUE"]
        assert again.counters["refused_frames"] == 1  # the replay of a frame from before the restart
        fresh = _param_read(gcs)
        assert [m.param_id for m in _exchange(again, listener, fresh) if m.get_type() == "PARAM_VALUE"] == ["CTL_R"]
        remove = pack(gcs, gcs.setup_signing_encode(1, 1, [0] * 32, 0))
        assert any(
            m.text.startswith("Signing off")
            for m in _exchange(again, listener, remove, key=None)
            if m.get_type() == "STATUSTEXT"
        )
        assert json.loads(store_path(again.config.state_file).read_text())["key"] is None
        plain = _param_read(_gcs(None))
        assert [m.param_id for m in _exchange(again, listener, plain, key=None) if m.get_type() == "PARAM_VALUE"] == [
            "CTL_R"
        ]
    finally:
        again.close()


def test_groundstation_keys_a_vehicle_talks_signed_and_turns_it_off(tmp_path, capsys):
    key_file = tmp_path / "key.txt"
    key_file.write_text("correct horse battery\n")
    other = tmp_path / "other.txt"
    other.write_text("a different passphrase\n")
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    connect = ["--connect", f"udpin:127.0.0.1:{port}", "--timeout", "5"]
    with running_autopilot(sim_port=9, gcs_port=port, state_file=tmp_path / "state.json"):
        assert groundstation([*connect, "signing", "setup", "--signing-key", str(key_file)]) == 0
        assert "Signing on" in capsys.readouterr().out
        assert groundstation([*connect, "--signing-key", str(key_file), "param", "get", "CTL_R"]) == 0
        assert "CTL_R" in capsys.readouterr().out
        assert groundstation([*connect, "param", "get", "CTL_R"]) == 2
        refusal = capsys.readouterr().err
        assert "signs its link" in refusal and "--signing-key FILE" in refusal
        assert groundstation([*connect, "--signing-key", str(other), "param", "get", "CTL_R"]) == 2
        assert "not signed with this key" in capsys.readouterr().err
        assert groundstation([*connect, "status"]) == 0  # telemetry is signed, not secret
        assert groundstation([*connect, "signing", "remove", "--signing-key", str(key_file)]) == 0
        assert "Signing off" in capsys.readouterr().out
        assert groundstation([*connect, "param", "get", "CTL_R"]) == 0


def test_a_key_holder_with_a_wild_clock_cannot_make_timestamps_wrap(tmp_path):
    vehicle = _vehicle_side()
    wild = _gcs()
    wild.signing.timestamp = 2**48 - 5  # pymavlink signs what it is given
    assert check_frame(vehicle, _parsed(_heartbeat(wild))) == "timestamp beyond 2100 (a wild clock)"
    path = tmp_path / "s.signing.json"
    path.write_text(json.dumps({"key": KEY.hex(), "timestamp": 2**48 - 1, "streams": [[0, 255, 190, 2**48 - 1]]}))
    stored = SigningStore.load(path)  # a few ticks past the limit (one per frame signed) is pulled back to it
    assert stored.timestamp == MAX_TIMESTAMP and stored.streams[0][1] == MAX_TIMESTAMP


def test_the_same_key_again_keeps_the_streams_so_a_replay_stays_refused():
    vehicle = _vehicle_side()
    captured = _heartbeat(_gcs())
    assert check_frame(vehicle, _parsed(captured)) is None
    start_signing(vehicle, KEY, timestamp=vehicle.signing.timestamp)  # a repeated SETUP_SIGNING
    assert check_frame(vehicle, _parsed(captured)).startswith("replayed")


def test_an_unsigned_radio_status_never_makes_a_stranger_a_peer(keyed_vehicle):
    vehicle, listener, _ = keyed_vehicle
    vehicle._seen = 0
    _exchange(vehicle, listener, pack(_gcs(None), _gcs(None).setup_signing_encode(1, 1, list(KEY), 0)), key=None)
    peers = dict(vehicle._gcs_peers)
    radio = _gcs(None)
    _exchange(vehicle, listener, pack(radio, radio.radio_status_encode(200, 190, 100, 50, 40, 0, 0)), key=None)
    assert vehicle._gcs_peers.keys() == peers.keys()  # heard (let through), not answered


def _said(messages) -> str:
    """The STATUSTEXTs as one text (a long one comes in 50-byte chunks)."""
    return "".join(m.text for m in messages if m.get_type() == "STATUSTEXT")


def test_an_unsigned_setup_signing_from_the_network_never_keys_the_vehicle(keyed_vehicle, tmp_path):
    """127.0.0.2 stands in for a host on the network: refused, said, counted; the vehicle stays unkeyed and
    answers everyone. Named with --trust-keying-from, the same frame keys it."""
    vehicle, listener, _ = keyed_vehicle
    vehicle._seen = 0
    setup = pack(_gcs(None), _gcs(None).setup_signing_encode(1, 1, list(KEY), 0))
    answered = _exchange(vehicle, listener, setup, key=None, host="127.0.0.2")
    assert "127.0.0.2 may not key this vehicle" in _said(answered)
    assert vehicle.link.signing.secret_key is None and vehicle.counters["keying_refused"] == 1
    assert [m.param_id for m in _exchange(vehicle, listener, _param_read(_gcs(None)), key=None) if m.get_type() == "PARAM_VALUE"] == ["CTL_R"]  # fmt: skip
    vehicle.vehicle.state = dataclasses.replace(vehicle.vehicle.state, armed=True)
    answered = _exchange(vehicle, listener, setup, key=None)  # from this host, but armed
    assert "the vehicle is armed" in _said(answered)
    assert vehicle.link.signing.secret_key is None and vehicle.counters["keying_refused"] == 2
    vehicle.close()

    config = AutopilotConfig(
        sim_address=("127.0.0.1", 9),
        gcs_targets=(listener.getsockname(),),
        state_file=tmp_path / "trusting.json",
        trusted_keying_hosts=("127.0.0.1", "127.0.0.2"),
    )
    trusting = Autopilot(config, boat=reference_boat_params(), polar=polar_from(None), params=ParameterTable())
    trusting._seen = 0
    try:
        answered = _exchange(trusting, listener, setup, key=None, host="127.0.0.2")
        assert any(m.text.startswith("Signing on") for m in answered if m.get_type() == "STATUSTEXT")
        assert trusting.link.signing.secret_key == KEY
        other = pack(_gcs(None), _gcs(None).setup_signing_encode(1, 1, list(OTHER_KEY), 0))
        _exchange(trusting, listener, other, key=None)  # unsigned: refused by the frame check, never obeyed
        assert trusting.link.signing.secret_key == KEY
        signed_change = pack(_gcs(), _gcs().setup_signing_encode(1, 1, list(OTHER_KEY), 0))
        _exchange(trusting, listener, signed_change)
        assert trusting.link.signing.secret_key == OTHER_KEY  # signed with the key it changes
    finally:
        trusting.close()
