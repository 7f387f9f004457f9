"""MAVLink 2 extension fields this pymavlink dialect does not know yet.

pymavlink 2.4.50's ardupilotmega lacks the mission protocol's opaque ids
(MISSION_COUNT.opaque_id, MISSION_ACK.opaque_id, MISSION_CURRENT
mission_id/fence_id/rally_points_id). Extension fields follow the known
payload on the wire, in declaration order, so they are read from and written
to the raw packet here, next to the generated classes, and nowhere else.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

_HEADER_V2 = 10


@dataclass(frozen=True)
class Extension:
    """An extension field: byte offset in the payload and struct format."""

    offset: int
    fmt: str


COUNT_OPAQUE_ID = Extension(5, "<I")
ACK_OPAQUE_ID = Extension(4, "<I")
CURRENT_MISSION_ID = Extension(6, "<I")
CURRENT_FENCE_ID = Extension(10, "<I")
CURRENT_RALLY_ID = Extension(14, "<I")


def read(msg: mavlink.MAVLink_message, ext: Extension) -> int:
    """The extension's value in a received MAVLink 2 message (0 when absent, as MAVLink 2 defines)."""
    buf = msg.get_msgbuf()
    if not buf or buf[0] != mavlink.PROTOCOL_MARKER_V2:
        return 0
    payload = bytes(buf[_HEADER_V2 : _HEADER_V2 + buf[1]])
    size = struct.calcsize(ext.fmt)
    field = payload[ext.offset : ext.offset + size].ljust(size, b"\0")
    return struct.unpack(ext.fmt, field)[0]


def pack(msg: mavlink.MAVLink_message, mav: mavlink.MAVLink, values: list[tuple[Extension, int]]) -> bytes:
    """Pack `msg` (plain numeric fields only) with extension values appended, signed if `mav` signs."""
    base = msg.unpacker.pack(*(getattr(msg, name) for name in msg.ordered_fieldnames))
    payload = bytearray(base)
    for ext, value in sorted(values, key=lambda pair: pair[0].offset):
        data = struct.pack(ext.fmt, value)
        end = ext.offset + len(data)
        if len(payload) < end:
            payload.extend(b"\0" * (end - len(payload)))
        payload[ext.offset : end] = data
    return msg._pack(mav, msg.crc_extra, bytes(payload))
