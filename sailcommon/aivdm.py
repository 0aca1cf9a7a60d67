"""AIS as NMEA 0183 AIVDM sentences, encoded and decoded with pyais (a well-kept AIS codec: the six-bit
armouring, multi-sentence messages and checksums are its job, not ours).

A receiver's sentences come as UDP datagrams of one or more lines (as an AIS receiver's or OpenCPN's
network output sends them). Positions come in message types 1-3 (class A) and 18 (class B); what a vessel
is (its type, size and name) in types 5 (class A) and 24 (class B). `AivdmReader` keeps each vessel's
static data, so every position it hands on is a whole `AisReport` as AIS_VESSEL carries one.
"""

from __future__ import annotations

import collections
import dataclasses
import math

from sailcommon.ais import KNOT_M_S, AisClass, AisReport, check_report

__all__ = ["AivdmReader", "encode_position", "encode_static", "MAX_DATAGRAM_LINES"]

MAX_DATAGRAM_LINES = 64
"""lines read from one datagram (a flood of sentences costs bounded time)"""
MAX_STATIC = 1000
"""vessels whose static data is kept (the oldest forgotten first)"""
_TALKER = "AI"
_SENTENCE = "VDM"


def encode_position(report: AisReport, ais_class: AisClass) -> list[str]:
    """A position report: message type 1 (class A) or 18 (class B), as sentences."""
    from pyais.encode import encode_dict

    fields: dict[str, str | int | float | bytes | bool] = {
        "msg_type": 1 if ais_class == AisClass.A else 18,
        "mmsi": report.mmsi,
        "lat": round(report.lat_deg, 6),
        "lon": round(report.lon_deg, 6),
        "course": round(math.degrees(report.cog_ned_rad) % 360.0, 1) % 360.0,
        "speed": round(report.sog_m_s / KNOT_M_S, 1),
        "heading": 511 if report.heading_ned_rad is None else int(round(math.degrees(report.heading_ned_rad))) % 360,
        "status": report.navigational_status,
        "turn": -128,
    }
    return list(encode_dict(fields, talker_id=_TALKER, sentence_type=_SENTENCE))


def encode_static(report: AisReport, ais_class: AisClass) -> list[str]:
    """What the vessel is: message type 5 (class A, two sentences) or 24 part B (class B), its size split about
    the antenna amidships, as AIS_VESSEL's."""
    from pyais.encode import encode_dict

    half_length = max(1, int(round((report.length_m or 0.0) / 2)))
    half_beam = max(1, int(round((report.beam_m or 0.0) / 2)))
    fields: dict[str, str | int | float | bytes | bool] = {
        "mmsi": report.mmsi,
        "ship_type": report.ship_type,
        "to_bow": half_length,
        "to_stern": half_length,
        "to_port": half_beam,
        "to_starboard": half_beam,
        "shipname": report.name[:20],
    }
    if ais_class == AisClass.A:
        fields["msg_type"] = 5
    else:
        fields.update(msg_type=24, partno=1)
        del fields["shipname"]
    return list(encode_dict(fields, talker_id=_TALKER, sentence_type=_SENTENCE))


@dataclasses.dataclass(frozen=True, slots=True)
class _Static:
    ship_type: int
    length_m: float | None
    beam_m: float | None
    name: str


class AivdmReader:
    """Datagrams of AIVDM sentences in, whole reports out; what cannot be read is counted with its reason.
    Bounded: MAX_DATAGRAM_LINES a datagram, MAX_STATIC vessels' static data, one message in assembly a
    channel and sequence id."""

    def __init__(self) -> None:
        self._static: collections.OrderedDict[int, _Static] = collections.OrderedDict()
        self._parts: dict[tuple[str, str], list[bytes]] = {}
        self.rejected: collections.Counter[str] = collections.Counter()

    def read(self, datagram: bytes) -> list[AisReport]:
        reports: list[AisReport] = []
        lines = datagram.splitlines()
        if len(lines) > MAX_DATAGRAM_LINES:
            self.rejected["datagram over 64 lines"] += 1
            lines = lines[:MAX_DATAGRAM_LINES]
        for line in lines:
            line = line.strip()
            if not line:
                continue
            try:
                report = self._line(line)
            except Exception as err:  # pyais raises its own exceptions and ValueError/IndexError on garbage
                self.rejected[f"not AIVDM ({type(err).__name__})"] += 1
                continue
            if isinstance(report, str):
                self.rejected[report] += 1
            elif report is not None:
                reports.append(report)
        return reports

    def _line(self, line: bytes) -> AisReport | str | None:
        from pyais.messages import AISSentence, NMEASentenceFactory

        sentence = NMEASentenceFactory.produce(line)
        if not isinstance(sentence, AISSentence):
            return "not an AIVDM sentence"
        if not sentence.is_valid:
            return "checksum wrong"
        if sentence.frag_cnt > 1:
            key = (str(sentence.channel), str(sentence.seq_id))
            parts = self._parts.setdefault(key, [])
            if sentence.frag_num == 1:
                parts.clear()
            parts.append(line)
            if len(parts) < sentence.frag_cnt:
                if len(self._parts) > 16:  # stray fragments: forget the oldest assembly
                    self._parts.pop(next(iter(self._parts)))
                return None
            del self._parts[key]
            sentence = AISSentence.assemble_from_iterable([AISSentence(p) for p in parts])
        return self._message(sentence.decode())

    def _message(self, message: object) -> AisReport | str | None:
        fields = message.asdict()  # type: ignore[attr-defined]
        kind = int(fields["msg_type"])
        mmsi = int(fields["mmsi"])
        if kind in (5, 24):
            if kind == 24 and int(fields.get("partno", 1)) == 0:
                known = self._static.get(mmsi)
                if known is not None:
                    self._keep(mmsi, dataclasses.replace(known, name=str(fields.get("shipname", ""))))
                return None
            length = float(fields["to_bow"] + fields["to_stern"]) or None
            beam = float(fields["to_port"] + fields["to_starboard"]) or None
            known = self._static.get(mmsi)
            name = str(fields.get("shipname") or (known.name if known is not None else ""))
            self._keep(mmsi, _Static(int(fields["ship_type"]), length, beam, name.strip()))
            return None
        if kind not in (1, 2, 3, 18):
            return f"AIS message type {kind} not used"
        lat, lon, speed, course = fields["lat"], fields["lon"], fields["speed"], fields["course"]
        if lat == 91.0 or lon == 181.0:
            return "position not available"
        if speed >= 102.3:
            return "speed over ground not available"
        if course >= 360.0 and speed > 0.0:
            return "moving with no course over ground"
        heading = fields.get("heading", 511)
        static = self._static.get(mmsi)
        report = AisReport(
            mmsi=mmsi,
            lat_deg=float(lat),
            lon_deg=float(lon),
            cog_ned_rad=math.radians(float(course) % 360.0),
            sog_m_s=float(speed) * KNOT_M_S,
            heading_ned_rad=None if heading >= 360 else math.radians(float(heading)),
            ship_type=static.ship_type if static else 0,
            navigational_status=int(fields.get("status", 0)) if kind != 18 else 15,
            length_m=static.length_m if static else None,
            beam_m=static.beam_m if static else None,
            name=static.name if static else "",
        )
        return check_report(report) or report

    def _keep(self, mmsi: int, static: _Static) -> None:
        self._static[mmsi] = static
        self._static.move_to_end(mmsi)
        while len(self._static) > MAX_STATIC:
            self._static.popitem(last=False)
