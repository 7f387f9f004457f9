"""The read-back comparison: does what the vehicle stores equal what was sent?

Autopilots read items back normalised (companion.transfer.stored_form), so
the comparison is made under the autopilot's storage rules: a normalisation
is equal, a moved position, a lost or reordered item, or a changed command
or kept parameter is a difference. Without a known ArduPilot or PX4
autopilot (the project's tests against bare endpoints) items are compared
as MissionItem.same_as does: lat/lon to the 1e7 grid, floats to float32.

One function pair, used by every verified transfer (mission, fence,
rally), by the mission client's check after a lost final ack, and by the
service's change detection.
"""

from __future__ import annotations

from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MISSION, MissionItem, renumber
from companion.transfer.stored_form import differences, rules_for


def read_back_differences(
    sent: list[MissionItem], stored: list[MissionItem], mission_type: int, autopilot: Autopilot | None = None
) -> list[str]:
    """One line per real difference between `sent` and the vehicle's read-back; empty when equal."""
    sent = renumber(sent)
    if autopilot is not None and autopilot.flavour in (Flavour.ARDUPILOT, Flavour.PX4):
        return differences(sent, stored, rules_for(autopilot, int(mission_type)))
    if len(sent) != len(stored):
        return [f"{len(sent)} items sent, {len(stored)} stored"]
    skip_home = (
        int(mission_type) == MISSION and autopilot is not None and autopilot.flavour is Flavour.ARDUPILOT
    )
    pairs = list(zip(sent, stored))[1 if skip_home else 0 :]
    return [f"item {a.seq} differs" for a, b in pairs if not a.same_as(b)]


def plans_equal(
    sent: list[MissionItem], stored: list[MissionItem], mission_type: int, autopilot: Autopilot | None = None
) -> bool:
    """True when the vehicle keeps what was sent (ArduPilot's mission seq 0, home, is not compared)."""
    return not read_back_differences(sent, stored, mission_type, autopilot)
