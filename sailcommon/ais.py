"""AIS on the MAVLink links: the AIS_VESSEL contract, defined once (docs/protocol.md, "Other vessels").

`sitl` reports each simulated vessel as the vehicle's AIS receiver would hear it, as ArduPilot's AP_AIS
forwards what its receiver hears: one AIS_VESSEL a report. The autopilot takes it (or the same report from
NMEA AIVDM sentences, `sailcommon.aivdm`), tracks the vessel, and forwards AIS_VESSEL to its ground station.

`AisReport` carries SI values in the wire's frames (NED: course and heading clockwise from North).
`check_report` says what makes a report impossible (a position off the Earth, a speed no vessel makes, an
MMSI that is not nine digits); an impossible report is counted and ignored, never tracked.
"""

from __future__ import annotations

import dataclasses
import enum
import math

from sailcommon.mavlink_setup import mavlink

__all__ = [
    "AisClass",
    "AisReport",
    "VesselKind",
    "AIS_TYPE_SAILING",
    "MAX_SOG_M_S",
    "MMSI_RANGE",
    "check_report",
    "decode_ais_vessel",
    "encode_ais_vessel",
    "kind_of",
    "received_report",
    "report_interval_s",
]

AIS_TYPE_SAILING = mavlink.AIS_TYPE_SAILING  # 36
AIS_TYPE_POWER_DEFAULT = mavlink.AIS_TYPE_CARGO  # 70: what a scenario's power vessel reports unless told
NAV_STATUS_UNDER_WAY_ENGINE = 0
NAV_STATUS_UNDER_WAY_SAILING = 8
KNOT_M_S = 1852.0 / 3600.0
MAX_SOG_M_S = 102.2 * KNOT_M_S
"""AIS's largest speed over ground (102.2 kn; 102.3 means "not available"): a faster one is impossible"""
MMSI_RANGE = (100_000_000, 999_999_999)
"""a vessel's MMSI has nine digits (ITU-R M.585)"""
_UNKNOWN_HEADING_CDEG = 36000  # MAVLink's "unknown" for COG and heading (AIS's 511 and 3600)
_UNKNOWN_TURN = -128


class VesselKind(enum.IntEnum):
    """What the rules of the road make of a vessel (COLREG rule 18): sailing, power-driven, or unknown
    (no static data heard yet: the vehicle keeps clear of it, as of a vessel it must give way to)."""

    UNKNOWN = 0
    POWER = 1
    SAILING = 2


class AisClass(enum.Enum):
    A = "A"
    B = "B"


def kind_of(ship_type: int, navigational_status: int) -> VesselKind:
    """AIS's ship type 36 or the status "under way sailing" is a sailing vessel; any other known type a
    power-driven one; type 0 with another status is unknown."""
    if ship_type == AIS_TYPE_SAILING or navigational_status == NAV_STATUS_UNDER_WAY_SAILING:
        return VesselKind.SAILING
    return VesselKind.POWER if ship_type else VesselKind.UNKNOWN


def report_interval_s(ais_class: AisClass, sog_m_s: float, *, turning: bool = False) -> float:
    """The reporting interval of a vessel (ITU-R M.1371-5 Table 1). Class A: 10 s to 14 kn (3 1/3 s while
    turning), 6 s to 23 kn (2 s turning), 2 s above; 3 min below 0.5 kn (as at anchor). Class B "CS": 30 s
    above 2 kn, 3 min below."""
    knots = sog_m_s / KNOT_M_S
    if ais_class == AisClass.B:
        return 30.0 if knots > 2.0 else 180.0
    if knots < 0.5:
        return 180.0
    if knots <= 14.0:
        return 10.0 / 3.0 if turning else 10.0
    if knots <= 23.0:
        return 2.0 if turning else 6.0
    return 2.0


@dataclasses.dataclass(frozen=True, slots=True, kw_only=True)
class AisReport:
    """One vessel's report as heard (SI units, NED frame)."""

    mmsi: int
    lat_deg: float
    lon_deg: float
    cog_ned_rad: float
    """course over ground, clockwise from North"""
    sog_m_s: float
    """speed over ground"""
    heading_ned_rad: float | None = None
    """where its bow points, clockwise from North (None: not reported)"""
    ship_type: int = 0
    """AIS ship type (36 sailing; 0 unknown)"""
    navigational_status: int = NAV_STATUS_UNDER_WAY_ENGINE
    length_m: float | None = None
    beam_m: float | None = None
    name: str = ""
    age_s: float = 0.0
    """time since the transponder's last communication (MAVLink's tslc): 0 for a report just heard"""

    @property
    def kind(self) -> VesselKind:
        return kind_of(self.ship_type, self.navigational_status)


def check_report(report: AisReport) -> str:
    """What makes the report impossible ('' when nothing): an MMSI that is not nine digits, a position off the
    Earth (or AIS's "not available", 91 N / 181 E), a speed over AIS's largest, a course or heading that is
    not an angle, a size that is not a size."""
    low, high = MMSI_RANGE
    if not low <= report.mmsi <= high:
        return f"MMSI {report.mmsi} is not nine digits"
    if not (math.isfinite(report.lat_deg) and -90.0 <= report.lat_deg <= 90.0):
        return f"latitude {report.lat_deg} is not on the Earth"
    if not (math.isfinite(report.lon_deg) and -180.0 <= report.lon_deg <= 180.0):
        return f"longitude {report.lon_deg} is not on the Earth"
    if not (math.isfinite(report.sog_m_s) and 0.0 <= report.sog_m_s <= MAX_SOG_M_S):
        return f"speed over ground {report.sog_m_s} m/s is not 0 to {MAX_SOG_M_S:.1f} m/s"
    if not math.isfinite(report.cog_ned_rad):
        return "course over ground is not a number"
    if report.heading_ned_rad is not None and not math.isfinite(report.heading_ned_rad):
        return "heading is not a number"
    for name, size in (("length", report.length_m), ("beam", report.beam_m)):
        if size is not None and not (math.isfinite(size) and 0.0 < size <= 1000.0):
            return f"{name} {size} m is not 0 to 1000 m"
    if not (math.isfinite(report.age_s) and report.age_s >= 0.0):
        return f"report age {report.age_s} s is not >= 0"
    return ""


def encode_ais_vessel(link: mavlink.MAVLink, report: AisReport) -> mavlink.MAVLink_message:
    """The report as AIS_VESSEL: the vessel's size split as bow/stern and port/starboard halves about its
    middle (the simulator's vessels have their antenna amidships)."""
    flags = mavlink.AIS_FLAGS_VALID_COG | mavlink.AIS_FLAGS_VALID_VELOCITY
    bow = stern = port = starboard = 0
    if report.length_m is not None and report.beam_m is not None:
        flags |= mavlink.AIS_FLAGS_VALID_DIMENSIONS
        bow = stern = min(int(round(report.length_m / 2)), 511)
        port = starboard = min(int(round(report.beam_m / 2)), 63)
        bow, stern = max(bow, 1), max(stern, 1)
        port, starboard = max(port, 1), max(starboard, 1)
    if report.name:
        flags |= mavlink.AIS_FLAGS_VALID_NAME
    heading = _UNKNOWN_HEADING_CDEG if report.heading_ned_rad is None else _cdeg(report.heading_ned_rad)
    return mavlink.MAVLink_ais_vessel_message(
        MMSI=report.mmsi,
        lat=int(round(report.lat_deg * 1e7)),
        lon=int(round(report.lon_deg * 1e7)),
        COG=_cdeg(report.cog_ned_rad),
        heading=heading,
        velocity=min(int(round(report.sog_m_s * 100.0)), 65534),
        turn_rate=_UNKNOWN_TURN,
        navigational_status=report.navigational_status,
        type=report.ship_type,
        dimension_bow=bow,
        dimension_stern=stern,
        dimension_port=port,
        dimension_starboard=starboard,
        callsign=b"",
        name=report.name.encode("ascii", "replace")[:20],
        tslc=min(int(report.age_s), 65535),
        flags=flags,
    )


def decode_ais_vessel(message: mavlink.MAVLink_message) -> AisReport | str:
    """AIS_VESSEL -> the report, or why it is impossible (check_report's reasons, and a moving vessel with no
    valid course: it cannot be predicted)."""
    flags = int(message.flags)
    sog = message.velocity / 100.0 if flags & mavlink.AIS_FLAGS_VALID_VELOCITY else 0.0
    if flags & mavlink.AIS_FLAGS_HIGH_VELOCITY:
        return "speed over ground flagged above 52 m/s (AIS_FLAGS_HIGH_VELOCITY)"
    if flags & mavlink.AIS_FLAGS_VALID_COG and message.COG < _UNKNOWN_HEADING_CDEG:
        cog = math.radians(message.COG / 100.0)
    elif sog > 0.0:
        return f"moving at {sog:.2f} m/s with no valid course over ground (COG {message.COG})"
    else:
        cog = 0.0
    heading = math.radians(message.heading / 100.0) if message.heading < _UNKNOWN_HEADING_CDEG else None
    length = beam = None
    if flags & mavlink.AIS_FLAGS_VALID_DIMENSIONS:
        length = float(message.dimension_bow + message.dimension_stern) or None
        beam = float(message.dimension_port + message.dimension_starboard) or None
    name = message.name
    if isinstance(name, bytes):
        name = name.decode("ascii", "replace")
    report = AisReport(
        mmsi=int(message.MMSI),
        lat_deg=message.lat * 1e-7,
        lon_deg=message.lon * 1e-7,
        cog_ned_rad=cog,
        sog_m_s=sog,
        heading_ned_rad=heading,
        ship_type=int(message.type),
        navigational_status=int(message.navigational_status),
        length_m=length,
        beam_m=beam,
        name=str(name).rstrip("\x00 ") if flags & mavlink.AIS_FLAGS_VALID_NAME else "",
        age_s=float(message.tslc),
    )
    why = check_report(report)
    return why or report


_OFFLINE = mavlink.MAVLink(None)


def received_report(report: AisReport) -> AisReport | str:
    """What the other end of the link decodes of a report (its rounding), for the in-process backend."""
    message = encode_ais_vessel(_OFFLINE, report)
    return decode_ais_vessel(_OFFLINE.decode(bytearray(message.pack(_OFFLINE))))


def _cdeg(angle_rad: float) -> int:
    return int(round(math.degrees(angle_rad) % 360.0 * 100.0)) % 36000
