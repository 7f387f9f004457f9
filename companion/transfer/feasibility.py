"""Will PX4 fly the mission it just stored? Its feasibility verdict, read after a verified upload.

PX4 acknowledges an infeasible mission ACCEPTED and stores it as sent (so
the read-back is equal): a waypoint inside an exclusion zone, a fixed-wing
mission without a landing. Its navigator's feasibility check then marks it
invalid, and the only sign on the link is MISSION_CURRENT.mission_state
MISSION_STATE_NO_MISSION (1) with the new mission's id and item count,
instead of NOT_STARTED (2) or ACTIVE (3); a later MISSION_START is DENIED
("No valid mission"). PX4's own explanation is a STATUSTEXT, sent only to
links whose peer is a GCS, so the companion usually does not see it; what
it does see (if anything) is quoted.

`mission_refusal(client, mission_id)` returns why PX4 will not fly the
mission, or None (feasible, or nothing to judge by: another autopilot, no
link, no MISSION_CURRENT). `upload_verified` calls it after a verified PX4
mission upload and restores the original when it gives a reason.
"""

from __future__ import annotations

import asyncio
import logging
import time
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.heartbeat import Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.link import from_system
from companion.mavlink.telemetry import MissionCurrent

log = logging.getLogger("geoplan.upload")

NO_MISSION = mavlink.MISSION_STATE_NO_MISSION
_LANDINGS = frozenset({mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND})
_FIXED_WING = frozenset({mavlink.MAV_TYPE_FIXED_WING})


def _hint(items: list[MissionItem], vehicle_type: int) -> str:
    """What in the mission PX4's check is known to refuse (its STATUSTEXT says it to a GCS)."""
    if vehicle_type in _FIXED_WING and not any(it.command in _LANDINGS for it in items):
        return "a fixed-wing mission needs a landing (DO_LAND_START + NAV_LAND) on PX4"
    return (
        "e.g. a waypoint inside an exclusion zone or outside the inclusion fence, or a first waypoint too far"
    )


async def mission_refusal(
    client: Any, mission_id: int, items: list[MissionItem], timeout_s: float = 3.0, agree: int = 2
) -> str | None:
    """Why PX4 will not fly the mission just uploaded (`mission_id` its opaque id, 0: unknown), or None.

    Waits for `agree` MISSION_CURRENT messages about that mission (its id, or
    its item count when the id is unknown) that give the same state.
    """
    autopilot = getattr(client, "autopilot", None)
    link = getattr(client, "link", None)
    if autopilot is None or link is None or autopilot.flavour is not Flavour.PX4:
        return None
    is_vehicle = from_system(autopilot.system_id, autopilot.component_id)
    states: list[int] = []
    texts: list[str] = []
    deadline = time.monotonic() + timeout_s
    with (
        link.subscribe("MISSION_CURRENT", predicate=is_vehicle) as currents,
        link.subscribe("STATUSTEXT", predicate=is_vehicle) as statustexts,
    ):
        while len(states) < agree or len(set(states[-agree:])) > 1:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            try:
                current = MissionCurrent.from_msg(await currents.get(left))
            except TimeoutError:
                break
            if mission_id and current.mission_id and current.mission_id != mission_id:
                continue  # about the mission before this upload
            if not (mission_id and current.mission_id) and current.total != len(items):
                continue
            states.append(current.mission_state)
        while True:
            try:
                msg = statustexts.queue.get_nowait()
            except asyncio.QueueEmpty:
                break
            text = msg.text if isinstance(msg.text, str) else msg.text.decode("utf-8", "replace")
            texts.append(text.rstrip("\x00").strip())
    if not states:
        log.warning(
            "no MISSION_CURRENT about the new mission within %.0f s: PX4's verdict unknown", timeout_s
        )
        return None
    if states[-1] != NO_MISSION:
        return None
    said = f'; PX4 said: "{"; ".join(texts[-3:])}"' if texts else ""
    return (
        "PX4 stored the mission but will not fly it (MISSION_CURRENT mission_state 1, no valid mission: "
        f"its feasibility check failed, {_hint(items, autopilot.vehicle_type)}){said}"
    )
