"""MISSION_COUNT alone: how many items a plan has, without downloading them (the watch's cheap change check)."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.connection import Connection
from companion.mavlink.link import from_system
from companion.mavlink.mission import MissionType


async def plan_count(
    conn: Connection, mission_type: MissionType, timeout_s: float = 1.5, retries: int = 2
) -> int | None:
    """The number of items of a plan (MISSION_COUNT only, no items): a cheap change check. None: no answer."""
    ap = conn.autopilot
    is_vehicle = from_system(ap.system_id, ap.component_id)

    def match(msg) -> bool:
        return is_vehicle(msg) and int(getattr(msg, "mission_type", 0)) == int(mission_type)

    with conn.link.subscribe("MISSION_COUNT", predicate=match) as sub:
        for _ in range(retries + 1):
            conn.link.send(
                conn.link.mav.mission_request_list_encode(ap.system_id, ap.component_id, int(mission_type))
            )
            try:
                count = int((await sub.get(timeout_s)).count)
            except TimeoutError:
                continue
            # ends the download the count opened: PX4 holds it open (and ignores a list request of
            # another type) until it times out
            conn.link.send(
                conn.link.mav.mission_ack_encode(
                    ap.system_id, ap.component_id, mavlink.MAV_MISSION_ACCEPTED, int(mission_type)
                )
            )
            return count
    return None
