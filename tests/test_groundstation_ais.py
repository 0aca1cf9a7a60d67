"""The ground station's AIS traffic (issue 26): AIS_VESSEL messages as the vehicle forwards them, folded
into the status snapshot with our own GLOBAL_POSITION_INT; range, bearing, CPA and TCPA against analytic
cases, the order, the age-out, the bound, impossible reports, the JSON and the tables. Pure: no processes."""

import io
import json
import math
from types import SimpleNamespace

import pytest
from rich.console import Console

from groundstation.commands.watch import _listen_ais, traffic_table
from groundstation.status import (
    AIS_MAX_TARGETS,
    TRAFFIC_COLUMNS,
    AisTargets,
    format_status,
    format_traffic,
    snapshot,
    status_json,
    traffic_rows,
)
from sailcommon.ais import AIS_TYPE_SAILING, AisReport, encode_ais_vessel
from sailcommon.frames import LocalFrame
from sailcommon.mavlink_setup import mavlink as M

LINK = M.MAVLink(None)
OWN = (47.2667, 8.6667)
"""our own position: the examples' home"""
FRAME = LocalFrame(*OWN)


def _wire(message):
    """What the ground station decodes of a message (the wire's rounding)."""
    return LINK.decode(bytearray(message.pack(LINK)))


def vessel(mmsi, east_m=0.0, north_m=0.0, *, cog_deg=0.0, sog_m_s=0.0, age_s=0.0, **fields):
    """AIS_VESSEL of a vessel east_m, north_m from OWN, going cog_deg (compass) at sog_m_s."""
    lat, lon, _ = FRAME.to_geodetic(east_m, north_m)
    report = AisReport(
        mmsi=mmsi,
        lat_deg=fields.pop("lat_deg", lat),
        lon_deg=lon,
        cog_ned_rad=math.radians(cog_deg),
        sog_m_s=sog_m_s,
        age_s=age_s,
        **fields,
    )
    return _wire(encode_ais_vessel(LINK, report))


def own_position(*, north_m_s=0.0, east_m_s=0.0, lat_deg=OWN[0], lon_deg=OWN[1]):
    return _wire(
        LINK.global_position_int_encode(
            0, round(lat_deg * 1e7), round(lon_deg * 1e7), 0, 0, round(north_m_s * 100), round(east_m_s * 100), 0, 65535
        )
    )


def status(ais, now_s, position=None):
    last = {} if position is None else {"GLOBAL_POSITION_INT": position}
    return snapshot(last, now_s=now_s, heard_s={}, vehicle_type=None, autopilot=None, ais=ais)


def heard(*messages, now_s=0.0):
    ais = AisTargets()
    for message in messages:
        ais.hear(message, now_s)
    return ais


def compass_deg(angle_rad):
    return math.degrees(angle_rad) % 360.0


def angle_error_deg(a_deg, b_deg):
    return abs((a_deg - b_deg + 180.0) % 360.0 - 180.0)


MMSI = 211_000_001


def test_head_on_one_kilometre_closing_at_5_m_s_meets_in_200_s():
    """Both boats at 2.5 m/s, we North and it South, 1 km apart: 5 m/s closing."""
    ais = heard(vessel(MMSI, 0.0, 1000.0, cog_deg=180.0, sog_m_s=2.5, ship_type=AIS_TYPE_SAILING, name="KESTREL"))
    (target,) = status(ais, 0.0, own_position(north_m_s=2.5)).targets
    assert target.range_m == pytest.approx(1000.0, abs=0.05)  # 1e-7 deg positions: about a centimetre
    assert angle_error_deg(compass_deg(target.bearing_compass_rad), 0.0) < 0.01
    assert target.tcpa_s == pytest.approx(200.0, abs=0.05)
    assert target.cpa_m == pytest.approx(0.0, abs=0.1)
    assert compass_deg(target.cog_compass_rad) == pytest.approx(180.0)
    assert (target.mmsi, target.name, target.kind, target.sog_m_s, target.age_s) == (
        MMSI,
        "KESTREL",
        "sailing",
        2.5,
        0.0,
    )


def test_a_crossing_passes_at_its_known_offset():
    """We go North at 5 m/s; it, 1000 m East and 1200 m North, goes West at 5 m/s. Relative to us it comes
    at (-5, -5) m/s from (1000, 1200) m: closest at t = 2200 / 10 = 220 s, at (-100, 100) m, 141.4 m off."""
    ais = heard(vessel(MMSI, 1000.0, 1200.0, cog_deg=270.0, sog_m_s=5.0, ship_type=70))
    (target,) = status(ais, 0.0, own_position(north_m_s=5.0)).targets
    assert target.range_m == pytest.approx(math.hypot(1000.0, 1200.0), abs=0.05)
    assert compass_deg(target.bearing_compass_rad) == pytest.approx(math.degrees(math.atan2(1000.0, 1200.0)), abs=0.01)
    assert target.tcpa_s == pytest.approx(220.0, abs=0.1)
    assert target.cpa_m == pytest.approx(100.0 * math.sqrt(2.0), abs=0.1)
    assert target.kind == "power" and target.closing


def test_our_sideways_velocity_counts_too():
    """We go East at 4 m/s toward a vessel lying still 800 m East, 300 m South: 200 s to pass 300 m off."""
    ais = heard(vessel(MMSI, 800.0, -300.0))
    (target,) = status(ais, 0.0, own_position(east_m_s=4.0)).targets
    assert compass_deg(target.bearing_compass_rad) == pytest.approx(180.0 - math.degrees(math.atan2(800.0, 300.0)))
    assert target.tcpa_s == pytest.approx(200.0, abs=0.05)
    assert target.cpa_m == pytest.approx(300.0, abs=0.05)
    assert target.kind == "unknown"


def test_an_older_report_is_dead_reckoned_to_now():
    """The head-on vessel reported 10 s before the vehicle's message (tslc), which came 5 s ago: it has
    come 15 s x 2.5 m/s = 37.5 m nearer since it reported; we, standing still, have not moved."""
    ais = heard(vessel(MMSI, 0.0, 1000.0, cog_deg=180.0, sog_m_s=2.5, age_s=10.0), now_s=100.0)
    (target,) = status(ais, 105.0, own_position()).targets
    assert target.age_s == pytest.approx(15.0)
    assert target.range_m == pytest.approx(962.5, abs=0.05)
    assert target.tcpa_s == pytest.approx(962.5 / 2.5, abs=0.05)


def test_closing_targets_come_first_soonest_first_then_the_rest_nearest_first():
    ais = heard(
        vessel(211_000_001, 0.0, 1500.0, cog_deg=180.0, sog_m_s=5.0),  # closing, TCPA 300 s
        vessel(211_000_002, 0.0, 500.0, cog_deg=180.0, sog_m_s=5.0),  # closing, TCPA 100 s
        vessel(211_000_003, 500.0, 0.0, cog_deg=90.0, sog_m_s=3.0),  # opening, 500 m
        vessel(211_000_004, -200.0, 0.0, cog_deg=270.0, sog_m_s=3.0),  # opening, 200 m
        vessel(211_000_005, 0.0, -300.0),  # lying still, as we are: 300 m, TCPA 0
    )
    targets = status(ais, 0.0, own_position()).targets
    assert [t.mmsi % 10 for t in targets] == [2, 1, 4, 5, 3]
    assert [t.closing for t in targets] == [True, True, False, False, False]
    assert targets[2].tcpa_s < 0.0 and targets[2].cpa_m == pytest.approx(200.0, abs=0.05)  # opening: the range now
    assert targets[3].tcpa_s == 0.0


def test_without_our_own_position_the_targets_show_without_cpa():
    ais = heard(vessel(211_000_009, 0.0, 500.0), vessel(211_000_003, 100.0, 0.0))
    for position in (None, own_position(lat_deg=91.0)):  # none yet, or one that is not on the Earth
        state = status(ais, 0.0, position)
        assert [t.mmsi for t in state.targets] == [211_000_003, 211_000_009]  # then by MMSI
        assert all(t.range_m is t.bearing_compass_rad is t.cpa_m is t.tcpa_s is None for t in state.targets)
        assert dict(format_status(state))["traffic"] == "2 AIS targets (no own position yet: no range or CPA)"
        data = json.loads(status_json(state))
        assert data["targets"][0]["cpa_m"] is None and data["targets"][0]["lat_deg"] == pytest.approx(OWN[0])
        assert "-" in format_traffic(state)[2].split()


def test_a_target_unheard_for_60_s_is_dropped():
    ais = heard(vessel(211_000_001), vessel(211_000_002, age_s=30.0), now_s=0.0)
    assert [t.mmsi for t in status(ais, 30.0).targets] == [211_000_001, 211_000_002]
    assert [t.mmsi for t in status(ais, 30.5).targets] == [211_000_001]  # 30 s old when it came
    assert [t.mmsi for t in status(ais, 60.0).targets] == [211_000_001]
    assert status(ais, 60.5).targets == ()
    assert len(ais) == 2  # a snapshot only reads; the next report heard clears them out
    ais.hear(vessel(211_000_003), 61.0)
    assert len(ais) == 1
    ais.hear(vessel(211_000_004, age_s=61.0), 61.0)  # stale as it comes
    assert [t.mmsi for t in status(ais, 61.0).targets] == [211_000_003]


def test_a_re_heard_target_is_renewed():
    ais = heard(vessel(MMSI, 0.0, 100.0), now_s=0.0)
    ais.hear(vessel(MMSI, 0.0, 200.0), 50.0)
    (target,) = status(ais, 100.0, own_position()).targets
    assert target.age_s == pytest.approx(50.0) and target.range_m == pytest.approx(200.0, abs=0.05)


def test_a_flood_of_1000_mmsis_keeps_the_100_heard_last():
    ais = AisTargets()
    regular = 299_999_999
    for i in range(1000):
        ais.hear(vessel(211_000_000 + i, float(i), 0.0), i * 0.01)
        if i % 50 == 0:  # a vessel heard all along is never the one dropped
            ais.hear(vessel(regular, 0.0, 10.0), i * 0.01)
        assert len(ais) <= AIS_MAX_TARGETS
    kept = {t.mmsi for t in status(ais, 10.0, own_position()).targets}
    assert len(kept) == AIS_MAX_TARGETS
    assert kept == {regular} | {211_000_000 + i for i in range(901, 1000)}
    # Heard at the same instant, the first heard goes first.
    same = heard(*(vessel(211_000_000 + i) for i in range(1000)), now_s=5.0)
    assert {t.mmsi for t in status(same, 5.0).targets} == {211_000_000 + i for i in range(900, 1000)}


def test_a_stale_report_makes_room_before_a_fresh_one():
    ais = AisTargets()
    ais.hear(vessel(299_999_999, age_s=50.0), 0.0)  # heard first, but already 50 s old
    for i in range(AIS_MAX_TARGETS):
        ais.hear(vessel(211_000_000 + i), 0.0)
    assert 299_999_999 not in {t.mmsi for t in status(ais, 0.0).targets} and len(ais) == AIS_MAX_TARGETS


def test_impossible_reports_are_counted_not_shown():
    fast = encode_ais_vessel(LINK, AisReport(mmsi=MMSI, lat_deg=OWN[0], lon_deg=OWN[1], cog_ned_rad=0.0, sog_m_s=1.0))
    fast.flags |= M.AIS_FLAGS_HIGH_VELOCITY
    ais = heard(vessel(5), vessel(MMSI, lat_deg=91.0), _wire(fast))
    state = status(ais, 0.0, own_position())
    assert state.targets == () and state.ais_impossible_reports == 3
    assert dict(format_status(state))["traffic"] == "0 AIS targets; 3 impossible reports ignored"
    data = json.loads(status_json(state))
    assert data["ais_impossible_reports"] == 3 and "targets" not in data
    assert format_traffic(state) == [] and traffic_table(state) is None


def test_the_json_gives_si_radians_and_labelled_compass_degrees():
    ais = heard(vessel(MMSI, 1000.0, 1200.0, cog_deg=270.0, sog_m_s=5.0, name="TERN"))
    data = json.loads(status_json(status(ais, 0.0, own_position(north_m_s=5.0)), type="status"))
    (target,) = data["targets"]
    assert list(target) == [
        "mmsi",
        "name",
        "kind",
        "lat_deg",
        "lon_deg",
        "range_m",
        "bearing_compass_rad",
        "bearing_compass_deg",
        "cog_compass_rad",
        "cog_compass_deg",
        "sog_m_s",
        "cpa_m",
        "tcpa_s",
        "age_s",
    ]
    assert target["mmsi"] == MMSI and target["name"] == "TERN" and target["kind"] == "unknown"
    assert target["bearing_compass_deg"] == pytest.approx(39.806, abs=0.01)
    assert target["bearing_compass_rad"] == pytest.approx(math.atan2(1000.0, 1200.0), abs=1e-4)
    assert target["cog_compass_deg"] == 270.0 and target["cog_compass_rad"] == pytest.approx(1.5 * math.pi)
    assert target["cpa_m"] == pytest.approx(141.42, abs=0.1) and target["tcpa_s"] == pytest.approx(220.0, abs=0.1)
    assert target["sog_m_s"] == 5.0 and target["age_s"] == 0.0
    assert "ais_impossible_reports" not in data and data["type"] == "status"
    # A hair West of North (one 1e-7 deg step of longitude, 10 km off) reads 0 (compass), not 360.
    state = status(heard(vessel(MMSI, -0.0075, 10000.0)), 0.0, own_position())
    assert compass_deg(state.targets[0].bearing_compass_rad) > 359.9999
    assert json.loads(status_json(state))["targets"][0]["bearing_compass_deg"] == 0.0
    assert traffic_rows(state)[0][4] == "000"


def test_without_ais_the_output_is_as_it_was():
    position = own_position(north_m_s=1.0)
    before = snapshot({"GLOBAL_POSITION_INT": position}, now_s=0.0, heard_s={}, vehicle_type=None, autopilot=None)
    after = status(AisTargets(), 0.0, position)
    assert format_status(after) == format_status(before) and status_json(after) == status_json(before)
    assert "traffic" not in dict(format_status(after)) and "targets" not in json.loads(status_json(after))
    assert format_traffic(after) == [] and traffic_table(after) is None


def _traffic_state():
    return status(
        heard(
            vessel(211_000_001, 0.0, 1000.0, cog_deg=180.0, sog_m_s=2.5, ship_type=AIS_TYPE_SAILING, name="KESTREL"),
            vessel(211_000_002, -200.0, 0.0, cog_deg=270.0, sog_m_s=3.0, ship_type=70),
        ),
        0.0,
        own_position(north_m_s=2.5),
    )


def test_the_traffic_table_renders_for_watch():
    console = Console(file=io.StringIO(), width=160, color_system=None)
    console.print(traffic_table(_traffic_state()))
    text = console.file.getvalue()
    assert "Traffic" in text
    for heading in TRAFFIC_COLUMNS:
        assert heading in text
    lines = text.splitlines()
    first = next(i for i, line in enumerate(lines) if "211000001" in line)
    second = next(i for i, line in enumerate(lines) if "211000002" in line)
    assert first < second  # closing first
    cells = [cell.strip() for cell in lines[first].split("│")[1:-1]]
    assert cells == ["211000001", "KESTREL", "sailing", "1000", "000", "180", "2.5", "0", "200", "0"]
    assert "opening" in lines[second] and "power" in lines[second] and "270" in lines[second]


def test_the_traffic_table_as_plain_text_for_status():
    title, header, *rows = format_traffic(_traffic_state())
    assert title == "Traffic" and header.split("  ")[0] == "MMSI"
    assert rows[0].split() == ["211000001", "KESTREL", "sailing", "1000", "000", "180", "2.5", "0", "200", "0"]
    assert rows[1].split() == ["211000002", "-", "power", "200", "270", "270", "3.0", "200", "opening", "0"]
    assert dict(format_status(_traffic_state()))["traffic"] == "2 AIS targets"


def test_watch_and_status_hear_the_vehicle_s_ais_vessel_messages():
    """_listen_ais takes the one heard while connecting and every one after, at poll()'s stamp."""
    gcs = SimpleNamespace(last={"AIS_VESSEL": vessel(211_000_001)}, last_heard_s={"AIS_VESSEL": 3.0}, listeners=[])
    ais = _listen_ais(gcs)
    message = vessel(211_000_002)
    gcs.last_heard_s["AIS_VESSEL"] = 10.0
    for listener in gcs.listeners:
        listener(message)
        listener(own_position())  # not AIS: passed over
    assert [(t.mmsi, t.age_s) for t in status(ais, 20.0).targets] == [(211_000_001, 17.0), (211_000_002, 10.0)]
