"""A mission as the vehicle numbers it <-> as plan files and the planner number it (seq 0 = home).

Plan files (`companion.files.plans.Plan`) and `companion.planning.mission`
work with ArduPilot's shape: seq 0 is home and every index, DO_JUMP's param1
included, counts it. PX4 stores no home item: its seq 0 is the first real
item, so its DO_JUMP targets are one lower for the same item. Moving between
the two shapes therefore moves every index, not only the items:

- `from_vehicle(items, autopilot, home)`: the vehicle's mission -> home at
  seq 0 (PX4: home put in front, DO_JUMP targets + 1; ArduPilot: as stored);
- `for_vehicle(items, autopilot)`: the other way (PX4: home dropped, DO_JUMP
  targets - 1, and the non-position commands PX4 takes only in frame 2
  moved there when that changes nothing: see `px4_frame`).

Both are the identity for ArduPilot. `current` travels with its item.

>>> from companion.mavlink.heartbeat import Autopilot
>>> from companion.mavlink.items import MissionItem
>>> from companion.geo.geodesy import GeoPoint
>>> px4 = Autopilot(1, 1, 12, 2)
>>> items = [MissionItem(0, 22, alt_m=10), MissionItem(1, 16, lat_deg=1, lon_deg=1, alt_m=10),
...          MissionItem(2, 177, frame=2, params=(1, 1, 0, 0))]
>>> planned = from_vehicle(items, px4, GeoPoint(0.0, 0.0, 100.0))
>>> [(it.seq, it.command, it.params[0]) for it in planned]
[(0, 16, 0.0), (1, 22, 0.0), (2, 16, 0.0), (3, 177, 2.0)]
>>> [(it.seq, it.params[0]) for it in for_vehicle(planned, px4)] == [(0, 0.0), (1, 0.0), (2, 1.0)]
True
"""

from __future__ import annotations

import math
from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.files.plans import with_home
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.command_ids import CMD_DO_JUMP
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MISSION, MissionItem
from companion.transfer.stored_form import rules_for, supported

F_MISSION = 2
_GLOBAL_FRAMES = (0, 3, 5, 6)


def has_home_item(autopilot: Autopilot | None) -> bool:
    """Whether the vehicle keeps home as mission seq 0: ArduPilot (and, unknown, None) does; PX4 does not."""
    return autopilot is None or autopilot.flavour is Flavour.ARDUPILOT


def _shift_jumps(items: list[MissionItem], by: int) -> list[MissionItem]:
    return [
        replace(it, params=(float(it.params[0]) + by, *it.params[1:])) if it.command == CMD_DO_JUMP else it
        for it in items
    ]


def from_vehicle(items: list[MissionItem], autopilot: Autopilot | None, home: GeoPoint) -> list[MissionItem]:
    """The vehicle's stored mission with home at seq 0 and every index counting it."""
    if has_home_item(autopilot):
        return list(items)
    return with_home(home, _shift_jumps(list(items), +1))


def for_vehicle(items: list[MissionItem], autopilot: Autopilot | None) -> list[MissionItem]:
    """A mission with home at seq 0 in the vehicle's own numbering and frames (see the module).

    A PX4 DO_JUMP to home (target 0) has nothing to point at: `InputError`.
    """
    if has_home_item(autopilot):
        return list(items)
    out = []
    for i, it in enumerate(items[1:]):
        if it.command == CMD_DO_JUMP and it.params[0] < 1:
            raise InputError(
                f"mission item {i + 1} (DO_JUMP): target {it.params[0]:g} is home, which PX4 does not store"
            )
        out.append(px4_frame(it).with_seq(i))
    return _shift_jumps(out, -1)


def px4_frame(item: MissionItem) -> MissionItem:
    """The item in frame 2 (MISSION) when PX4 takes its command only there and the move changes nothing.

    A non-position command does not read its x/y/z as a location, so a
    global frame with x = y = z = 0 (as Mission Planner writes DO_ items)
    means the same in frame 2. Anything else is left as it is, for
    `unsupported_reason` to refuse with the rule.
    """
    if item.mission_type != MISSION or item.frame not in _GLOBAL_FRAMES or item.frame == F_MISSION:
        return item
    probe = replace(item, frame=F_MISSION, lat_deg=0.0, lon_deg=0.0, alt_m=0.0)
    rules = rules_for(Autopilot(1, 1, 12, 2), MISSION)
    if supported(item, rules) is None or supported(probe, rules) is not None:
        return item
    if item.lat_deg == 0.0 and item.lon_deg == 0.0 and item.alt_m == 0.0:
        return probe
    return item


def unsupported_reason(
    items: list[MissionItem], mission_type: int, autopilot: Autopilot | None
) -> str | None:
    """Why the autopilot would refuse this plan (PX4 refuses all of it for one item), or None.

    Checked for PX4 (stored_form.supported: commands it does not support,
    commands it takes only in frame 2, DO_SET_ROI modes); the message names
    the item by its index and seq, home-first as in plan files and a ground
    station's list, and for a mission also by PX4's own seq, one lower.
    """
    if autopilot is None or autopilot.flavour is not Flavour.PX4:
        return None
    rules = rules_for(autopilot, int(mission_type))
    for index, it in enumerate(items):
        why = supported(it, rules, len(items))
        if why is not None:
            px4_seq = f", PX4 seq {it.seq - 1}" if int(mission_type) == MISSION and it.seq > 0 else ""
            return f"item {index} (seq {it.seq}{px4_seq}): {why}"
    return None


TAKEOFF_AT_HOME_M = 20.0
_FIXED_WING = frozenset({mavlink.MAV_TYPE_FIXED_WING})


def takeoff_without_course(
    items: list[MissionItem], autopilot: Autopilot | None, home: GeoPoint
) -> str | None:
    """A PX4 fixed wing's NAV_TAKEOFF at home (or with no position): PX4 climbs out along whatever heading
    the plane launched on, not toward the mission; a takeoff position along the climb-out gives it a course.
    `items` home-first; the warning names the item, or None."""
    if autopilot is None or autopilot.flavour is not Flavour.PX4 or autopilot.vehicle_type not in _FIXED_WING:
        return None
    for index, it in enumerate(items):
        if it.command != mavlink.MAV_CMD_NAV_TAKEOFF:
            continue
        no_position = it.lat_deg == 0.0 and it.lon_deg == 0.0
        e, n = horizontal_to_enu(it.lat_deg, it.lon_deg, home)
        if no_position or math.hypot(float(e), float(n)) < TAKEOFF_AT_HOME_M:
            return (
                f"item {index - 1} (NAV_TAKEOFF) sits at home: PX4's fixed wing climbs out along its launch "
                "heading, whatever that is; give the takeoff a position along a clear climb-out course"
            )
    return None
