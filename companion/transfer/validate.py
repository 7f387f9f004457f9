"""The item rules every upload checks before the first byte is sent.

`validate_items(items, mission_type)` raises `InputError` naming the first
item (by its index in the plan and its seq) that breaks a rule:

- a mission's position items, and every fence and rally item, have a finite
  latitude and longitude in range (|lat| <= 90, |lon| <= 180) and a finite
  altitude;
- a fence holds only fence commands (5000-5004), a rally only rally points (5100).

The fence's geometry rules (vertex runs, simple polygons, radii) are the
service's (`companion.geo.fence_world.validate_fence`): callers that upload a
fence pass them as ``validate=``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from companion.errors import InputError
from companion.mavlink.command_ids import CMD_RALLY, FENCE_COMMANDS
from companion.mavlink.items import FENCE, RALLY, MissionItem


def _position_problem(item: MissionItem) -> str | None:
    lat, lon, alt = item.lat_deg, item.lon_deg, item.alt_m
    if not (math.isfinite(lat) and math.isfinite(lon)):
        return "latitude/longitude is NaN or infinite"
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        return f"latitude/longitude ({lat}, {lon}) out of range"
    if not math.isfinite(alt):
        return "altitude is NaN or infinite"
    return None


def validate_items(items: Sequence[MissionItem], mission_type: int) -> None:
    """Raise `InputError` for the first item of a `mission_type` plan that breaks a rule (see the module)."""
    kind = {FENCE: "fence", RALLY: "rally"}.get(int(mission_type), "mission")
    for index, item in enumerate(items):
        where = f"{kind} item {index} (seq {item.seq})"
        if kind == "fence" and item.command not in FENCE_COMMANDS:
            raise InputError(f"{where}: command {item.command} is not a fence command")
        if kind == "rally" and item.command != CMD_RALLY:
            raise InputError(f"{where}: command {item.command} is not a rally point ({CMD_RALLY})")
        if kind != "mission" or item.is_position:
            problem = _position_problem(item)
            if problem is not None:
                raise InputError(f"{where}: {problem}")
