"""The read-back comparison: does what the vehicle stores equal what was sent?

One function, `plans_equal`, used by every verified transfer (mission, fence,
rally), by the mission client's check after a lost final ack, and by the
service's change detection.
"""

from __future__ import annotations

from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MISSION, MissionItem, renumber


def plans_equal(
    sent: list[MissionItem], stored: list[MissionItem], mission_type: int, autopilot: Autopilot | None = None
) -> bool:
    """Item-by-item equality as a vehicle stores items; ArduPilot's mission seq 0 (home) is not compared."""
    if len(sent) != len(stored):
        return False
    skip_home = (
        int(mission_type) == MISSION and autopilot is not None and autopilot.flavour is Flavour.ARDUPILOT
    )
    pairs = list(zip(renumber(sent), stored))[1 if skip_home else 0 :]
    return all(a.same_as(b) for a, b in pairs)
