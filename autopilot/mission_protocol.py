"""The MAVLink mission protocol, vehicle side, for mission types MISSION and FENCE.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(0) -> MISSION_ITEM_INT(0) -> ...
-> MISSION_ACK. A missing item is requested again after `request_timeout_s`
(0.5 s, between ArduPilot's 1 s and PX4's 0.25 s; wall time: the ground
station is a real-time peer, whatever the simulation speed); a repeated
MISSION_COUNT before any item is answered with the request again; after
`cancel_timeout_s` of silence (8 s, as ArduPilot) the upload is cancelled
(MISSION_ACK OPERATION_CANCELLED). When the final MISSION_ACK is lost, the
ground station sends its last item again: it gets the same ACK again (as PX4
does), not silence; a refused item repeated gets its refusal again. A ground
station's MISSION_ACK with an error during its upload cancels it. Every item
is validated as it arrives and the whole plan at the end; any refusal answers
with the precise MAV_MISSION_RESULT and leaves the previous plan untouched. A
second ground station that starts an upload while one is running is DENIED.
Rally points are refused (MAV_MISSION_UNSUPPORTED). Download:
MISSION_REQUEST_LIST -> MISSION_COUNT, then each MISSION_REQUEST_INT /
MISSION_REQUEST is answered with the item. MISSION_CLEAR_ALL clears.

The state machine produces MAVLink messages and calls `commit(mission_type,
items) -> (MAV_MISSION_RESULT, text)` to validate and store a complete plan.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

from autopilot.mission import MAX_ITEMS, ItemError, validate_home_item, validate_item
from autopilot.outgoing import Outgoing
from sailcommon.gcslink import MissionItem, is_home_item, item_from_message, item_to_message
from sailcommon.mavlink_setup import mavlink

__all__ = ["MissionProtocol", "Outgoing"]

M = mavlink
SUPPORTED_TYPES = (M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE)


@dataclasses.dataclass
class _Upload:
    peer: tuple[int, int]
    mission_type: int
    count: int
    items: list[MissionItem]
    last_heard_s: float
    last_request_s: float
    use_int: bool = True


class MissionProtocol:
    def __init__(
        self,
        link: mavlink.MAVLink,
        *,
        commit: Callable[[int, tuple[MissionItem, ...]], tuple[int, str]],
        stored: Callable[[int], tuple[MissionItem, ...]],
        request_timeout_s: float = 0.5,
        cancel_timeout_s: float = 8.0,
    ) -> None:
        self.link = link
        self.commit = commit
        self.stored = stored
        self.request_timeout_s = request_timeout_s
        self.cancel_timeout_s = cancel_timeout_s
        self.upload: _Upload | None = None
        self._finished: tuple[tuple[int, int], int, int, float, Outgoing] | None = None
        """(peer, mission type, last seq, when, the ACK) of the last completed upload, to re-ACK a repeat"""

    # -- helpers -------------------------------------------------------------------------

    def _ack(self, peer: tuple[int, int], result: int, mission_type: int, text: str | None = None) -> Outgoing:
        return Outgoing(self.link.mission_ack_encode(peer[0], peer[1], result, mission_type), peer, text)

    def _request(self, upload: _Upload) -> Outgoing:
        seq = len(upload.items)
        if upload.use_int:
            message = self.link.mission_request_int_encode(upload.peer[0], upload.peer[1], seq, upload.mission_type)
        else:
            message = self.link.mission_request_encode(upload.peer[0], upload.peer[1], seq, upload.mission_type)
        return Outgoing(message, upload.peer)

    # -- inputs ------------------------------------------------------------------------------

    def handle(self, message: mavlink.MAVLink_message, now_s: float) -> list[Outgoing]:
        kind = message.get_type()
        peer = (message.get_srcSystem(), message.get_srcComponent())
        mission_type = int(getattr(message, "mission_type", M.MAV_MISSION_TYPE_MISSION))
        if kind == "MISSION_COUNT":
            return self._start_upload(peer, int(message.count), mission_type, now_s)
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return self._item(peer, message, mission_type, now_s)
        if kind == "MISSION_REQUEST_LIST":
            if mission_type not in SUPPORTED_TYPES:
                return [self._ack(peer, M.MAV_MISSION_UNSUPPORTED, mission_type, "Rally points are not supported")]
            count = len(self.stored(mission_type))
            return [Outgoing(self.link.mission_count_encode(peer[0], peer[1], count, mission_type), peer)]
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            items = self.stored(mission_type) if mission_type in SUPPORTED_TYPES else ()
            seq = int(message.seq)
            if not 0 <= seq < len(items):
                return [
                    self._ack(
                        peer,
                        M.MAV_MISSION_INVALID_SEQUENCE,
                        mission_type,
                        f"Mission item {seq} requested, there are {len(items)}",
                    )
                ]
            item = items[seq]
            if kind == "MISSION_REQUEST":
                out = self.link.mission_item_encode(
                    peer[0],
                    peer[1],
                    item.seq,
                    item.frame,
                    item.command,
                    0,
                    item.autocontinue,
                    item.param1,
                    item.param2,
                    item.param3,
                    item.param4,
                    item.lat_deg,
                    item.lon_deg,
                    item.z,
                    mission_type,
                )
            else:
                out = item_to_message(
                    self.link, item, target_system=peer[0], target_component=peer[1], mission_type=mission_type
                )
            return [Outgoing(out, peer)]
        if kind == "MISSION_ACK":
            upload = self.upload
            mine = upload is not None and (upload.peer, upload.mission_type) == (peer, mission_type)
            if mine and int(message.type) != M.MAV_MISSION_ACCEPTED:
                self.upload = None  # the ground station cancels its upload (an ACK with an error, as MAVLink says)
            return []
        if kind == "MISSION_CLEAR_ALL":
            if mission_type == M.MAV_MISSION_TYPE_ALL:
                results = [self.commit(t, ())[0] for t in SUPPORTED_TYPES]
                result = next((r for r in results if r != M.MAV_MISSION_ACCEPTED), M.MAV_MISSION_ACCEPTED)
            elif mission_type in SUPPORTED_TYPES:
                result, _ = self.commit(mission_type, ())
            else:
                result = M.MAV_MISSION_UNSUPPORTED
            return [self._ack(peer, result, mission_type)]
        return []

    def _start_upload(self, peer, count, mission_type, now_s) -> list[Outgoing]:
        if mission_type not in SUPPORTED_TYPES:
            return [self._ack(peer, M.MAV_MISSION_UNSUPPORTED, mission_type, "Rally points are not supported")]
        if self.upload is not None and self.upload.peer != peer:
            return [
                self._ack(
                    peer,
                    M.MAV_MISSION_DENIED,
                    mission_type,
                    f"Mission upload refused: system {self.upload.peer[0]} is uploading",
                )
            ]
        if count > MAX_ITEMS:
            return [self._ack(peer, M.MAV_MISSION_NO_SPACE, mission_type, f"At most {MAX_ITEMS} items, got {count}")]
        if count < 0:
            return [self._ack(peer, M.MAV_MISSION_INVALID, mission_type)]
        running = self.upload
        if (
            running is not None
            and not running.items
            and (running.peer, running.mission_type, running.count) == (peer, mission_type, count)
        ):
            # A repeated MISSION_COUNT before any item (our request was lost): ask again. Once items have come,
            # the same count may begin another plan of that length, so it starts again from item 0.
            running.last_request_s = now_s
            return [self._request(running)]
        self.upload = None
        self._finished = None  # a new upload: a repeat of the last one's last item is not answered any more
        if count == 0:
            result, text = self.commit(mission_type, ())
            return [self._ack(peer, result, mission_type, None if result == M.MAV_MISSION_ACCEPTED else text)]
        self.upload = _Upload(
            peer=peer, mission_type=mission_type, count=count, items=[], last_heard_s=now_s, last_request_s=now_s
        )
        return [self._request(self.upload)]

    def _item(self, peer, message, mission_type, now_s) -> list[Outgoing]:
        upload = self.upload
        finished = self._finished
        if upload is None and finished is not None:
            finished_peer, finished_type, last_seq, when, ack = finished
            repeat = (peer, mission_type, int(message.seq)) == (finished_peer, finished_type, last_seq)
            if repeat and now_s - when <= self.cancel_timeout_s:
                # Our ACK was lost and the ground station repeats its last item: the ACK again, for as long
                # as it keeps repeating (each repeat opens the window anew).
                self._finished = (finished_peer, finished_type, last_seq, now_s, ack)
                return [ack]
        if upload is None or mission_type != upload.mission_type:
            return []  # no transfer for this item (a guided "fly to here" item is the vehicle's business)
        if upload.peer != peer:
            return [self._ack(peer, M.MAV_MISSION_DENIED, mission_type, "Another ground station is uploading")]
        upload.last_heard_s = now_s
        upload.use_int = message.get_type() == "MISSION_ITEM_INT"
        seq = int(message.seq)
        expected = len(upload.items)
        if seq != expected:
            # A duplicate (our request crossed its answer) or a gap: ask again for what we need.
            upload.last_request_s = now_s
            return [self._request(upload)]
        item = item_from_message(message)
        try:
            if seq == 0 and upload.mission_type == M.MAV_MISSION_TYPE_MISSION and is_home_item(item):
                validate_home_item(item)
            else:
                validate_item(item, mission_type=upload.mission_type)
        except ItemError as err:
            self.upload = None
            refusal = self._ack(peer, err.result, upload.mission_type, f"Mission rejected: {err}")
            self._finished = (peer, upload.mission_type, seq, now_s, refusal)  # its repeat gets the refusal again
            return [refusal]
        upload.items.append(item)
        if len(upload.items) < upload.count:
            upload.last_request_s = now_s
            return [self._request(upload)]
        self.upload = None
        result, text = self.commit(upload.mission_type, tuple(upload.items))
        ack = self._ack(peer, result, upload.mission_type, None if result == M.MAV_MISSION_ACCEPTED else text)
        self._finished = (peer, upload.mission_type, seq, now_s, ack)
        return [ack]

    def poll(self, now_s: float) -> list[Outgoing]:
        """Timeouts: re-request a missing item, cancel a stalled upload."""
        upload = self.upload
        if upload is None:
            return []
        if now_s - upload.last_heard_s > self.cancel_timeout_s:
            self.upload = None
            self._finished = None
            return [
                self._ack(
                    upload.peer,
                    M.MAV_MISSION_OPERATION_CANCELLED,
                    upload.mission_type,
                    f"Mission upload cancelled: no item {len(upload.items)} for {self.cancel_timeout_s:g} s",
                )
            ]
        if now_s - upload.last_request_s > self.request_timeout_s:
            upload.last_request_s = now_s
            return [self._request(upload)]
        return []
