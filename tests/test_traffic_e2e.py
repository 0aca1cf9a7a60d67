"""Other vessels through the real processes (issue 26): every encounter scenario, seeded, in lockstep, with AIS
from sitl to the autopilot (AIS_VESSEL, and AIVDM through pyais for one of them) and from the autopilot to the
ground station; the rule monitor's verdicts. And AIVDM from a receiver straight into a running vehicle."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import socket
import time
from pathlib import Path

import pytest

from groundstation.client import GroundStation
from runner.metrics import summarise
from runner.processes import run_processes
from runner.scenario import load_scenario
from sailcommon.ais import AisClass, AisReport, VesselKind, decode_ais_vessel
from sailcommon.aivdm import encode_position, encode_static
from sitl_harness import running_autopilot, running_sitl

pytestmark = pytest.mark.e2e  # starts sitl, autopilot or groundstation processes

ENCOUNTERS = Path(__file__).resolve().parents[1] / "scenarios" / "encounters"
EXPECTED = {  # file: per vessel (encounter, the vehicle's part, rule), as the monitor judges them
    "crossing_opposite_tacks": [("crossing, opposite tacks", "give-way", "12(a)(i)")],
    "same_tack_windward": [("same tack, vehicle to windward", "give-way", "12(a)(ii)")],
    "same_tack_leeward": [("same tack, vehicle to leeward", "stand-on", "12(a)(ii)")],
    "overtaken": [("overtaken", "stand-on", "13")],
    "overtaking": [("overtaking", "give-way", "13")],
    "power_head_on": [("power head-on", "stand-on", "18(a)(iv)")],
    "power_crossing": [("power crossing", "stand-on", "18(a)(iv)")],
    "three_vessels": [
        ("crossing, opposite tacks", "give-way", "12(a)(i)"),
        ("power crossing", "stand-on", "18(a)(iv)"),
        ("overtaken", "stand-on", "13"),
    ],
}


def _run(name: str) -> dict:
    scenario = load_scenario(ENCOUNTERS / f"{name}.toml")
    return summarise(scenario, run_processes(scenario, aivdm=name == "crossing_opposite_tacks"))


def test_every_encounter_through_the_processes_is_sailed_by_the_rules():
    assert sorted(EXPECTED) == sorted(p.stem for p in ENCOUNTERS.glob("*.toml"))
    # Four runs at once (each a sitl and an autopilot in lockstep): the whole set in the time of two or three.
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        results = dict(zip(EXPECTED, pool.map(_run, EXPECTED), strict=True))
    for name, result in results.items():
        assert result["error"] is None, (name, result["error"])
        assert result["passed"], (name, result["failures"])
        verdicts = [(v["encounter"], v["vehicle_role"], v["rule"]) for v in result["vessels"]]
        assert verdicts == EXPECTED[name], name
        for vessel in result["vessels"]:
            assert not vessel["collision"] and vessel["min_cpa_m"] > 20.0, (name, vessel)
            if vessel["vehicle_role"] == "give-way":
                assert vessel["action_in_time"] and vessel["action_tcpa_s"] >= 30.0, (name, vessel)
            elif not vessel["giving_way_to_another"]:
                assert vessel["held_until_failed"], (name, vessel)
    # Standing on for a vessel that holds on, the vehicle acted once its action had failed (rule 17(b)).
    assert results["power_head_on"]["vessels"][0]["other_failed_at_s"] is not None


def test_aivdm_from_a_receiver_is_tracked_and_forwarded_and_garbage_is_survived(tmp_path):
    """A receiver's AIVDM datagrams (garbage among them) into a running vehicle: the vessel comes back to the
    ground station as AIS_VESSEL where the sentences put it, with its kind from the static message."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        aivdm_port = probe.getsockname()[1]
    gcs = GroundStation.listen()
    try:
        with (
            running_sitl("--wind", "5@0", "--seed", "1", truth=False) as sim,
            running_autopilot(
                sim_port=sim.port,
                gcs_port=gcs.address[1],
                state_file="",
                extra=("--aivdm-in", f"127.0.0.1:{aivdm_port}"),
            ) as ap,
        ):
            gcs.connect(timeout_s=30)
            fix = gcs.wait_for(lambda m: m.get_type() == "GLOBAL_POSITION_INT", timeout_s=30, what="a position")
            lat, lon = fix.lat * 1e-7 + 0.0009, fix.lon * 1e-7  # 100 m north of the boat
            report = AisReport(
                mmsi=244000123,
                lat_deg=lat,
                lon_deg=lon,
                cog_ned_rad=math.radians(90.0),
                sog_m_s=2.0,
                heading_ned_rad=math.radians(90.0),
                ship_type=36,
                navigational_status=8,
                length_m=8.0,
                beam_m=3.0,
                name="RECEIVED",
            )
            sentences = encode_static(report, AisClass.A) + encode_position(report, AisClass.A)
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as receiver:
                for datagram in (b"\x00\xffgarbage", b"!AIVDM,1,1,,A,13u?etPv2;0n,0*00\r\n", b"x" * 4000):
                    receiver.sendto(datagram, ("127.0.0.1", aivdm_port))
                impossible = encode_position(dataclasses.replace(report, mmsi=12), AisClass.A)
                receiver.sendto("\r\n".join(impossible).encode(), ("127.0.0.1", aivdm_port))
                deadline = time.monotonic() + 20
                heard = None
                while heard is None and time.monotonic() < deadline:
                    receiver.sendto("\r\n".join(sentences).encode(), ("127.0.0.1", aivdm_port))
                    try:
                        heard = gcs.wait_for(
                            lambda m: m.get_type() == "AIS_VESSEL" and m.MMSI == 244000123, timeout_s=3, what="AIS"
                        )
                    except Exception:
                        heard = None
            assert heard is not None, gcs.statustexts
            decoded = decode_ais_vessel(heard)
            assert isinstance(decoded, AisReport)
            assert decoded.kind == VesselKind.SAILING and decoded.name == "RECEIVED" and decoded.length_m == 8.0
            assert decoded.lat_deg == pytest.approx(lat, abs=2e-6) and decoded.lon_deg == pytest.approx(lon, abs=2e-6)
            assert decoded.sog_m_s == pytest.approx(2.0, abs=0.06)
            forwarded = {m.MMSI for m in gcs.poll() if m.get_type() == "AIS_VESSEL"}
            assert 12 not in forwarded
            assert ap.process.poll() is None and "Traceback" not in ap.stderr()
    finally:
        gcs.close()
