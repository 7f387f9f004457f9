"""The vehicle side of the mission protocol, with ArduPilot's habits.

- Mission seq 0 is home: a download always returns home there.
- A mission upload is written in place as items arrive (the store is
  truncated to the new count at MISSION_COUNT), so a failed upload leaves a
  mix of old and new items; `mission_in_place=False` buffers it instead.
  Fence and rally uploads are buffered and replace the store only when complete.
- A repeated or out-of-order item gets MAV_MISSION_INVALID_SEQUENCE and the
  transfer carries on; an item with no upload of its type open gets
  MAV_MISSION_ERROR (a repeat of the last item after the final ack); a missing item is re-requested after `rerequest_s`
  (ArduPilot: 1 s); a silent transfer is abandoned after `abandon_s` (8 s).
- Items are requested with legacy MISSION_REQUEST (as ArduPilot does) or
  MISSION_REQUEST_INT; both request kinds are answered on download.
- Each store has an id that changes whenever its plan changes (MISSION_CURRENT
  mission_id / fence_id / rally_points_id and the opaque ids of COUNT and ACK).
"""

from __future__ import annotations

import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink import extensions
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem
from companion.mavlink.link import Link, Message

_TYPES = (MISSION, FENCE, RALLY)


@dataclass
class MissionServerConfig:
    mission_in_place: bool = True
    max_items: dict[int, int] = field(default_factory=lambda: {MISSION: 700, FENCE: 100, RALLY: 20})
    refuse_uploads: bool = False  # answer every upload with MAV_MISSION_NO_SPACE
    request_int: bool = False  # request items with MISSION_REQUEST_INT instead of legacy MISSION_REQUEST
    rerequest_s: float = 1.0
    abandon_s: float = 8.0


@dataclass
class _Upload:
    mission_type: int
    count: int
    sysid: int
    compid: int
    next_seq: int = 0
    buffer: list[MissionItem] = field(default_factory=list)
    last_receive: float = field(default_factory=time.monotonic)
    last_request: float = field(default_factory=time.monotonic)


def plan_id(items: list[MissionItem]) -> int:
    """A CRC32 of the stored items, never 0 (0 means "no id" in MAVLink 2 extensions)."""
    crc = 0
    for it in items:
        crc = zlib.crc32(
            repr(
                (
                    it.frame,
                    it.command,
                    it.autocontinue,
                    it.params,
                    round(it.lat_deg * 1e7),
                    round(it.lon_deg * 1e7),
                    it.alt_m,
                )
            ).encode(),
            crc,
        )
    return crc or 0xFFFFFFFF


class MissionServer:
    """Mission, fence and rally storage answering the mission protocol on a link."""

    def __init__(
        self, link: Link, home_item: Callable[[], MissionItem], config: MissionServerConfig | None = None
    ) -> None:
        self.link = link
        self.config = config or MissionServerConfig()
        self.home_item = home_item
        self.stores: dict[int, list[MissionItem]] = {MISSION: [], FENCE: [], RALLY: []}
        self.ids: dict[int, int] = {t: plan_id(self.items(t)) for t in _TYPES}
        self.upload: _Upload | None = None
        self.events: list[tuple[str, int, int]] = []  # (what, mission_type, value) for tests to inspect

    # ---- inspection ----

    def items(self, mission_type: int) -> list[MissionItem]:
        """What a download would return now (mission: seq 0 is home)."""
        stored = self.stores[mission_type]
        if mission_type == MISSION:
            rest = [replace(it, mission_type=MISSION) for it in stored[1:]]
            return [self.home_item()] + [it.with_seq(i + 1) for i, it in enumerate(rest)]
        return [it.with_seq(i) for i, it in enumerate(stored)]

    def set_items(self, mission_type: int, items: list[MissionItem]) -> None:
        """Store a plan directly, as if uploaded (mission: item 0 is taken as home's place)."""
        self.stores[mission_type] = [
            replace(it, seq=i, mission_type=mission_type) for i, it in enumerate(items)
        ]
        self._changed(mission_type)

    def _changed(self, mission_type: int) -> None:
        self.ids[mission_type] = plan_id(self.items(mission_type))
        self.events.append(("changed", mission_type, self.ids[mission_type]))

    # ---- protocol ----

    def _ack(self, sysid: int, compid: int, result: int, mission_type: int) -> None:
        msg = self.link.mav.mission_ack_encode(sysid, compid, result, mission_type)
        self.link.send(msg, [(extensions.ACK_OPAQUE_ID, self.ids[mission_type])])

    def _request(self, up: _Upload) -> None:
        encode = (
            self.link.mav.mission_request_int_encode
            if self.config.request_int
            else self.link.mav.mission_request_encode
        )
        self.link.send(encode(up.sysid, up.compid, up.next_seq, up.mission_type))
        up.last_request = time.monotonic()

    def handle(self, msg: Message) -> None:
        kind = msg.get_type()
        handler = {
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_ACK": self._on_ack,
        }.get(kind)
        if handler is None:
            return
        if getattr(msg, "target_system", 0) not in (0, self.link.system_id):
            return
        mission_type = int(getattr(msg, "mission_type", MISSION))
        if mission_type not in _TYPES:
            self._ack(
                msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_UNSUPPORTED, mission_type
            )
            return
        handler(msg, mission_type)

    def _on_request_list(self, msg: Message, mission_type: int) -> None:
        count = len(self.items(mission_type))
        out = self.link.mav.mission_count_encode(
            msg.get_srcSystem(), msg.get_srcComponent(), count, mission_type
        )
        self.link.send(out, [(extensions.COUNT_OPAQUE_ID, self.ids[mission_type])])

    def _on_request(self, msg: Message, mission_type: int) -> None:
        items = self.items(mission_type)
        if not 0 <= msg.seq < len(items):
            self._ack(
                msg.get_srcSystem(),
                msg.get_srcComponent(),
                mavlink.MAV_MISSION_INVALID_SEQUENCE,
                mission_type,
            )
            return
        out = items[msg.seq].to_msg(msg.get_srcSystem(), msg.get_srcComponent())
        if msg.get_type() == "MISSION_REQUEST":
            out = _legacy_item(out, items[msg.seq])
        self.link.send(out)

    def _on_count(self, msg: Message, mission_type: int) -> None:
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        if self.upload is not None and self.upload.mission_type != mission_type:
            self._ack(sysid, compid, mavlink.MAV_MISSION_DENIED, mission_type)  # one upload at a time
            return
        if self.config.refuse_uploads or msg.count > self.config.max_items.get(mission_type, 0):
            self._ack(sysid, compid, mavlink.MAV_MISSION_NO_SPACE, mission_type)
            self.upload = None
            return
        if msg.count == 0:
            self.upload = None
            self.stores[mission_type] = []
            self._changed(mission_type)
            self._ack(sysid, compid, mavlink.MAV_MISSION_ACCEPTED, mission_type)
            return
        if mission_type == MISSION and self.config.mission_in_place:
            del self.stores[MISSION][msg.count :]  # ArduPilot truncates at the start of an upload
            self._changed(MISSION)
        self.upload = _Upload(mission_type, int(msg.count), sysid, compid)
        self.events.append(("upload_started", mission_type, int(msg.count)))
        self._request(self.upload)

    def _on_item(self, msg: Message, mission_type: int) -> None:
        up = self.upload
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        if up is None or up.mission_type != mission_type:  # ArduPilot: no transfer of this type open
            self._ack(sysid, compid, mavlink.MAV_MISSION_ERROR, mission_type)
            return
        if msg.seq != up.next_seq:
            self._ack(sysid, compid, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type)
            return
        if (sysid, compid) != (up.sysid, up.compid):
            self._ack(sysid, compid, mavlink.MAV_MISSION_DENIED, mission_type)
            return
        item = replace(MissionItem.from_msg(msg), mission_type=mission_type)
        if mission_type == MISSION and self.config.mission_in_place:
            store = self.stores[MISSION]
            if item.seq < len(store):
                store[item.seq] = item
            else:
                store.append(item)
            self._changed(MISSION)
        else:
            up.buffer.append(item)
        up.next_seq += 1
        up.last_receive = time.monotonic()
        if up.next_seq < up.count:
            self._request(up)
            return
        if not (mission_type == MISSION and self.config.mission_in_place):
            self.stores[mission_type] = up.buffer
            self._changed(mission_type)
        self.upload = None
        self.events.append(("upload_complete", mission_type, up.count))
        self._ack(sysid, compid, mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _on_clear(self, msg: Message, mission_type: int) -> None:
        if self.upload is not None and self.upload.mission_type == mission_type:
            self.upload = None
        self.stores[mission_type] = []
        self._changed(mission_type)
        self._ack(msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_ACCEPTED, mission_type)

    def _on_ack(self, msg: Message, mission_type: int) -> None:
        up = self.upload
        if (
            up is not None
            and up.mission_type == mission_type
            and msg.type == mavlink.MAV_MISSION_OPERATION_CANCELLED
        ):
            self.upload = None  # the sender gave up; what was written in place stays
            self.events.append(("upload_cancelled", mission_type, up.next_seq))

    def tick(self) -> None:
        """Re-request a missing item, or abandon a transfer gone silent."""
        up = self.upload
        if up is None:
            return
        now = time.monotonic()
        if now - up.last_receive > self.config.abandon_s:
            self.upload = None
            self.events.append(("upload_abandoned", up.mission_type, up.next_seq))
            self._ack(up.sysid, up.compid, mavlink.MAV_MISSION_OPERATION_CANCELLED, up.mission_type)
        elif now - up.last_request > self.config.rerequest_s:
            self._request(up)


def _legacy_item(msg_int: Message, item: MissionItem) -> Message:
    """MISSION_ITEM (float lat/lon in degrees) for a legacy MISSION_REQUEST."""
    return mavlink.MAVLink_mission_item_message(
        msg_int.target_system,
        msg_int.target_component,
        msg_int.seq,
        msg_int.frame,
        msg_int.command,
        msg_int.current,
        msg_int.autocontinue,
        msg_int.param1,
        msg_int.param2,
        msg_int.param3,
        msg_int.param4,
        item.lat_deg if item.is_global else float(msg_int.x),
        item.lon_deg if item.is_global else float(msg_int.y),
        msg_int.z,
        msg_int.mission_type,
    )
