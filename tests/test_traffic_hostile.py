"""Hostile AIS into the vehicle's handlers (issue 26, goal 5): any AIS_VESSEL on the simulator link and any
AIVDM datagram assemble into frames the vehicle steps through, refused reports are counted, the tracks stay
bounded, and what it forwards to the ground station still packs."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from fuzz import random_message
from hypothesis import given, settings
from hypothesis import strategies as st
from test_command_param_protocols import BOAT, GAINS, PARAMS, _sailing_state

from autopilot.core import Mode, step
from autopilot.sim_io import MAX_AIS_PER_FRAME, FrameAssembler
from autopilot.telemetry import MAX_AIS_FORWARDED, build
from autopilot.traffic import MAX_TARGETS
from sailcommon.ais import AisClass, AisReport, encode_ais_vessel
from sailcommon.aivdm import AivdmReader, encode_position, encode_static
from sailcommon.mavlink_setup import new_link, pack
from sailcommon.simlink import Attitude, encode_attitude

SIM = new_link(system_id=1, component_id=0)
LINK = new_link(system_id=1, component_id=1)


def armed_state():
    return dataclasses.replace(_sailing_state(), armed=True, mode=Mode.AUTO)


def frame_of(messages, time_usec: int = 1_000_000, frames: FrameAssembler | None = None):
    """The frame the vehicle assembles from these messages and a closing ATTITUDE, as off the wire."""
    frames = frames or FrameAssembler()
    data = b"".join(pack(SIM, m) for m in messages) + pack(SIM, encode_attitude(SIM, Attitude(time_usec, *(0.0,) * 6)))
    frame = None
    for message in new_link(system_id=1, component_id=1).parse_buffer(data) or []:
        if message.get_type() != "BAD_DATA":
            frame = frames.add(message) or frame
    assert frame is not None
    return frame


def near_report(state, mmsi: int, east_m: float, north_m: float, **changes) -> AisReport:
    origin = state.estimate.origin
    lat, lon, _ = origin.to_geodetic(east_m, north_m, 0.0)
    fields = dict(mmsi=mmsi, lat_deg=lat, lon_deg=lon, cog_ned_rad=math.radians(270.0), sog_m_s=2.0, ship_type=70)
    fields.update(changes)
    return AisReport(**fields)


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(1, 40))
def test_any_ais_vessel_on_the_sensor_link_steps_and_forwards(seed, count):
    rng = np.random.default_rng(seed)
    state = armed_state()
    frame = frame_of([random_message(rng, "AIS_VESSEL") for _ in range(count)], time_usec=int(0.4e6))
    assert len(frame.ais) == count
    state, output = step(state, frame, params=PARAMS, gains=GAINS, boat=BOAT)
    assert math.isfinite(output.rudder_rad) and math.isfinite(output.sail_rad)
    traffic = state.traffic
    assert traffic.heard + traffic.refused_total() == count  # each taken or counted, none lost
    for message in build("AIS_VESSEL", LINK, state, None, PARAMS):
        pack(LINK, message)


def test_a_flood_of_vessels_is_bounded_in_the_frame_and_the_tracks():
    state = armed_state()
    reports = [
        encode_ais_vessel(SIM, near_report(state, 300_000_000 + i, 20.0 + i, 50.0))
        for i in range(MAX_AIS_PER_FRAME + 50)
    ]
    frame = frame_of(reports, time_usec=int(0.4e6))
    assert len(frame.ais) == MAX_AIS_PER_FRAME + 1 and frame.ais[-1] == "over 256 AIS reports in one frame"
    state, _ = step(state, frame, params=PARAMS, gains=GAINS, boat=BOAT)
    assert len(state.traffic.targets) == MAX_TARGETS
    assert dict(state.traffic.refused) == {"over 256 AIS reports in one frame": 1}
    assert len(build("AIS_VESSEL", LINK, state, None, PARAMS)) == MAX_AIS_FORWARDED


def test_impossible_reports_are_counted_by_reason_and_the_last_good_track_is_kept():
    state = armed_state()
    good = near_report(state, 235000001, 100.0, 50.0)
    state, _ = step(state, frame_of([encode_ais_vessel(SIM, good)], int(0.4e6)), params=PARAMS, gains=GAINS, boat=BOAT)
    jumped = near_report(state, 235000001, 90_000.0, 50.0)
    bad_mmsi = encode_ais_vessel(SIM, good)
    bad_mmsi.MMSI = 12
    off_earth = encode_ais_vessel(SIM, good)
    off_earth.lat = 910_000_000
    frame = frame_of([encode_ais_vessel(SIM, jumped), bad_mmsi, off_earth], int(0.5e6))
    state, _ = step(state, frame, params=PARAMS, gains=GAINS, boat=BOAT)
    (target,) = state.traffic.targets
    assert target.reports == 1 and math.dist(target.xy_m, (100.0, 50.0)) < 1.0
    reasons = " | ".join(reason for reason, _ in state.traffic.refused)
    assert "jump" in reasons and "nine digits" in reasons and "latitude" in reasons


@settings(max_examples=100, deadline=None)
@given(noise=st.lists(st.binary(max_size=200), max_size=5))
def test_any_aivdm_datagram_assembles_into_a_frame_the_vehicle_steps(noise):
    state = armed_state()
    reader = AivdmReader()
    frames = FrameAssembler()
    report = near_report(state, 235000002, 80.0, 40.0, ship_type=36, navigational_status=8)
    sentences = encode_static(report, AisClass.B) + encode_position(report, AisClass.B)
    for datagram in [*noise, "\r\n".join(sentences).encode()]:
        before = reader.rejected.copy()
        for taken in reader.read(datagram):
            frames.add_ais(taken)
        for reason, count in (reader.rejected - before).items():
            for _ in range(min(count, 8)):
                frames.add_ais(f"AIVDM: {reason}")
    state, _ = step(state, frame_of([], int(0.4e6), frames), params=PARAMS, gains=GAINS, boat=BOAT)
    target = state.traffic.target(235000002)
    assert target is not None and math.dist(target.xy_m, (80.0, 40.0)) < 2.0


def test_a_seeded_encounter_in_process_is_the_same_every_time():
    """The world, its vessels, their AIS and the vehicle's answers: nothing waits on the wall clock."""
    from pathlib import Path

    from runner.in_process import run_in_process
    from runner.scenario import load_scenario

    scenario = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "encounters" / "overtaken.toml")
    first, second = run_in_process(scenario), run_in_process(scenario)
    assert np.array_equal(first.truth, second.truth) and len(first.truth)
    assert np.array_equal(first.vessel_truth, second.vessel_truth) and len(first.vessel_truth)
    assert first.texts == second.texts and any("COLREG 13: standing on for 235000104" in t for t in first.texts)


def test_the_recording_draws_the_vessels_and_their_tracks_and_logs_the_rule(tmp_path):
    from collections import Counter
    from pathlib import Path

    import rerun.chunk as rc

    from autopilot.recording import RECORDING_APPLICATION_ID, VehicleRecording
    from runner.in_process import run_in_process
    from runner.scenario import load_scenario
    from sailcommon.recording import Recorder

    path = tmp_path / "traffic.rrd"
    scenario = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "encounters" / "overtaken.toml")
    recording = VehicleRecording(Recorder(f"save:{path}", application_id=RECORDING_APPLICATION_ID))
    run_in_process(scenario, recording=recording)
    recording.close()
    rows: Counter[str] = Counter()
    for chunk in rc.RrdReader(path).stream():
        rows[str(chunk.entity_path)] += chunk.num_rows
    assert rows["/world/map/traffic/vessels"] >= 300 and rows["/world/map/traffic/predicted"] >= 300  # 1 Hz
    assert rows["/log"] >= 3
