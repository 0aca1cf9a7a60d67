"""The AIS contract (sailcommon.ais, sailcommon.aivdm) and the closest point of approach (sailcommon.cpa)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sailcommon.ais import (
    MAX_SOG_M_S,
    AisClass,
    AisReport,
    VesselKind,
    check_report,
    decode_ais_vessel,
    encode_ais_vessel,
    received_report,
    report_interval_s,
)
from sailcommon.aivdm import AivdmReader, encode_position, encode_static
from sailcommon.cpa import cpa_tcpa
from sailcommon.mavlink_setup import mavlink as M

LINK = M.MAVLink(None)
REPORT = AisReport(
    mmsi=235000001,
    lat_deg=47.61,
    lon_deg=-122.33,
    cog_ned_rad=math.radians(123.4),
    sog_m_s=3.2,
    heading_ned_rad=math.radians(120.0),
    ship_type=36,
    navigational_status=8,
    length_m=8.0,
    beam_m=3.0,
    name="SAILOR",
)


def test_cpa_head_on_oracle() -> None:
    # 1 km apart, closing at 5 m/s: the CPA is 0 in 200 s
    assert cpa_tcpa((1000.0, 0.0), (-5.0, 0.0)) == pytest.approx((0.0, 200.0))


def test_cpa_crossing_oracle_against_dense_sampling() -> None:
    relative, velocity = np.array([300.0, -120.0]), np.array([-2.0, 1.5])
    cpa, tcpa = cpa_tcpa(tuple(relative), tuple(velocity))
    t = np.linspace(0.0, 1000.0, 1_000_001)
    distance = np.hypot(relative[0] + velocity[0] * t, relative[1] + velocity[1] * t)
    assert cpa == pytest.approx(distance.min(), abs=1e-6)
    assert tcpa == pytest.approx(t[np.argmin(distance)], abs=2e-3)


def test_cpa_opening_and_still() -> None:
    cpa, tcpa = cpa_tcpa((100.0, 0.0), (3.0, 0.0))
    assert cpa == 100.0 and tcpa < 0.0
    assert cpa_tcpa((3.0, 4.0), (0.0, 0.0)) == (5.0, 0.0)


def test_ais_vessel_round_trip() -> None:
    back = received_report(REPORT)
    assert isinstance(back, AisReport)
    assert back.mmsi == REPORT.mmsi and back.kind == VesselKind.SAILING and back.name == "SAILOR"
    assert back.lat_deg == pytest.approx(REPORT.lat_deg, abs=1e-7)
    assert back.lon_deg == pytest.approx(REPORT.lon_deg, abs=1e-7)
    assert back.sog_m_s == pytest.approx(3.2, abs=0.005)
    assert back.cog_ned_rad == pytest.approx(REPORT.cog_ned_rad, abs=math.radians(0.01))
    assert back.length_m == 8.0 and back.beam_m == 4.0  # whole metres a side of the antenna (amidships)


@pytest.mark.parametrize(
    ("field", "value", "reason"),
    [
        ("MMSI", 5, "nine digits"),
        ("lat", 910000000, "latitude"),
        ("lon", 1810000000, "longitude"),
        ("velocity", 6000, "speed over ground"),
    ],
)
def test_impossible_ais_vessel_refused_with_reason(field: str, value: int, reason: str) -> None:
    message = encode_ais_vessel(LINK, REPORT)
    setattr(message, field, value)
    why = decode_ais_vessel(message)
    assert isinstance(why, str) and reason in why


def test_high_velocity_flag_and_no_course_refused() -> None:
    message = encode_ais_vessel(LINK, REPORT)
    message.flags |= M.AIS_FLAGS_HIGH_VELOCITY
    assert "HIGH_VELOCITY" in str(decode_ais_vessel(message))
    message = encode_ais_vessel(LINK, REPORT)
    message.flags &= ~M.AIS_FLAGS_VALID_COG
    assert "no valid course" in str(decode_ais_vessel(message))


@given(
    mmsi=st.integers(0, 2**32 - 1),
    lat=st.integers(-(2**31), 2**31 - 1),
    lon=st.integers(-(2**31), 2**31 - 1),
    cog=st.integers(0, 65535),
    heading=st.integers(0, 65535),
    velocity=st.integers(0, 65535),
    flags=st.integers(0, 65535),
    dims=st.tuples(st.integers(0, 65535), st.integers(0, 65535), st.integers(0, 255), st.integers(0, 255)),
)
@settings(max_examples=300, deadline=None)
def test_any_ais_vessel_gives_a_report_or_a_reason(mmsi, lat, lon, cog, heading, velocity, flags, dims) -> None:
    message = M.MAVLink_ais_vessel_message(
        mmsi, lat, lon, cog, heading, velocity, 0, 0, 0, dims[0], dims[1], dims[2], dims[3], b"", b"", 0, flags
    )
    result = decode_ais_vessel(message)
    if isinstance(result, AisReport):
        assert check_report(result) == ""
        assert abs(result.lat_deg) <= 90 and abs(result.lon_deg) <= 180 and 0 <= result.sog_m_s <= MAX_SOG_M_S
    else:
        assert result


def test_check_report_refuses_nan_and_inf() -> None:
    import dataclasses

    for change in ({"lat_deg": math.nan}, {"sog_m_s": math.inf}, {"cog_ned_rad": math.nan}, {"length_m": -1.0}):
        assert check_report(dataclasses.replace(REPORT, **change))


def test_report_intervals_by_class() -> None:
    assert report_interval_s(AisClass.A, 5.0) == 10.0
    assert report_interval_s(AisClass.A, 5.0, turning=True) == pytest.approx(10.0 / 3.0)
    assert report_interval_s(AisClass.A, 9.0) == 6.0
    assert report_interval_s(AisClass.A, 13.0) == 2.0
    assert report_interval_s(AisClass.A, 0.1) == 180.0
    assert report_interval_s(AisClass.B, 3.0) == 30.0
    assert report_interval_s(AisClass.B, 0.5) == 180.0


@pytest.mark.parametrize("ais_class", list(AisClass))
def test_aivdm_round_trip_through_pyais(ais_class: AisClass) -> None:
    reader = AivdmReader()
    sentences = encode_static(REPORT, ais_class) + encode_position(REPORT, ais_class)
    (back,) = reader.read("\r\n".join(sentences).encode())
    assert back.mmsi == REPORT.mmsi and back.ship_type == 36 and back.kind == VesselKind.SAILING
    assert back.lat_deg == pytest.approx(REPORT.lat_deg, abs=1e-5)
    assert back.lon_deg == pytest.approx(REPORT.lon_deg, abs=1e-5)
    assert back.sog_m_s == pytest.approx(REPORT.sog_m_s, abs=0.06)  # AIS carries 0.1 kn
    assert back.length_m == 8.0
    assert not reader.rejected


def test_aivdm_garbage_is_counted_never_raised() -> None:
    reader = AivdmReader()
    good = encode_position(REPORT, AisClass.A)[0]
    bad_checksum = good[:-2] + ("00" if good[-2:] != "00" else "11")
    datagram = "\n".join(["garbage", bad_checksum, "!AIVDM,1,1,,A,,0*00", "\x00\xff", good]).encode("latin-1")
    reports = reader.read(datagram)
    assert [r.mmsi for r in reports] == [REPORT.mmsi]
    assert sum(reader.rejected.values()) >= 3
    assert reader.read(b"\n".join([good.encode()] * 1000)) and sum(reader.rejected.values()) >= 4


@given(st.binary(max_size=400))
@settings(max_examples=300, deadline=None)
def test_aivdm_reader_survives_any_datagram(datagram: bytes) -> None:
    reader = AivdmReader()
    for report in reader.read(datagram):
        assert check_report(report) == ""
