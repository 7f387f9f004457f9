"""The service's memory of its own uploads, and the second read that confirms a changed mission.

- `remember` keeps the content of each of the service's last 8 uploads (failed ones too: the vehicle
  may hold one anyway) with the operator's mission it was planned from;
- `source_of` recognises a mission read from the vehicle as one of them by content, and returns
  that operator's mission (so the service never plans on top of its own detours);
- `confirmed`: a mission that is neither ours nor what was last seen is taken as the operator's
  only when a second read returns the same (one bad read, e.g. a spoofed MISSION_COUNT, never
  replaces it).
"""

from __future__ import annotations

from typing import Any

from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.transfer.compare import plans_equal

KEEP = 8
UNCONFIRMED = "two reads of the mission differ (a lossy or spoofed link): kept what the service had"


def remember(memory: Any, items: list[MissionItem], source: list[MissionItem]) -> None:
    memory.uploads = [*memory.uploads[-(KEEP - 1) :], (list(items), list(source))]


def source_of(memory: Any, mission: list[MissionItem], autopilot: Autopilot) -> list[MissionItem] | None:
    """The operator's mission behind `mission` when it is one of our uploads (by content), else None."""
    known = [(memory.ours, memory.source)] if memory.ours is not None and memory.source is not None else []
    for items, source in [*known, *reversed(memory.uploads)]:
        if plans_equal(items, mission, MissionType.MISSION, autopilot):
            return source
    return None


async def confirmed(conn: Any, seen: list[MissionItem] | None, snap: Any) -> bool:
    """True when `snap.mission` is what was last `seen`, or a second read returns the same."""
    if seen is not None and plans_equal(seen, snap.mission, MissionType.MISSION, snap.autopilot):
        return True
    try:
        again = await conn.mission.download_with_id(MissionType.MISSION)
    except LinkError:
        return False
    return plans_equal(snap.mission, again.items, MissionType.MISSION, snap.autopilot)
