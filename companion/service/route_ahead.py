"""The route still to be flown, and whether a changed fence touches it (the in-flight replan's first question).

A fence changed in flight matters only when one of its new or changed zones
comes within the planned clearance of the route ahead: the vehicle's
position, the item it flies to, and every position item after it in the
order the autopilot flies them (a DO_JUMP back re-flies its loop once for
geometry; an RTL returns home). A zone the old fence had already was
planned round; a zone that went away makes nothing less safe.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from companion.geo.fence_items import FenceZone
from companion.geo.fence_world import FenceWorld
from companion.geo.geodesy import GeoPoint
from companion.geo.track import sampled, track_clearance
from companion.mavlink.command_ids import CMD_DO_JUMP, CMD_RTL
from companion.mavlink.items import MissionItem
from companion.planning.mission import leg_ends

SAMPLE_M = 2.0  # spacing of the points the route is checked at
TOLERANCE_M = 0.5  # the planned route touches its clearance exactly at a detour


def route_ahead(
    items: Sequence[MissionItem], current: int, here_enu: Sequence[float] | np.ndarray, home: GeoPoint
) -> np.ndarray:
    """East/north points of the route from `here_enu` through item `current` and on (home-first numbering)."""
    ends = leg_ends(items, home)
    points = [(float(here_enu[0]), float(here_enu[1]))]
    jumped: set[int] = set()
    k = current
    while 0 < k < len(items):
        item = items[k]
        if item.command == CMD_DO_JUMP and k not in jumped:
            jumped.add(k)
            k = int(item.params[0])
            continue
        if item.command == CMD_RTL:
            points.append((0.0, 0.0))
            break
        if k in ends:
            points.append(ends[k][:2])
        k += 1
    return np.array(points, dtype=float)


def _key(zone: FenceZone) -> tuple:
    if zone.kind == "circle":
        (x, y), r = zone.circle
        return ("circle", zone.inclusion, round(x, 2), round(y, 2), round(r, 2))
    return ("polygon", zone.inclusion, tuple((round(x, 2), round(y, 2)) for x, y in zone.vertices_m))


def new_zones(world: FenceWorld, old: FenceWorld | None) -> FenceWorld:
    """`world` with only the zones `old` did not have (all of them without `old`)."""
    known = {_key(z) for z in old.zones} if old is not None else set()
    return replace(world, zones=tuple(z for z in world.zones if _key(z) not in known))


def clear_of(world: FenceWorld, points: np.ndarray, clearance_m: float, spacing_m: float = SAMPLE_M) -> bool:
    """Whether the polyline keeps `clearance_m` (less the tolerance) from every zone of `world`."""
    if not world.zones:
        return True
    got = track_clearance(world, sampled(np.asarray(points, dtype=float)[:, :2], spacing_m))
    return all(z.closest_m >= clearance_m - TOLERANCE_M for z in got.zones)


def disk_blockers(world: FenceWorld, points: np.ndarray, radius_m: float) -> list[str]:
    """The zones that the polyline `points` grown by `radius_m` comes within the world's clearance of
    ("zone 2 (polygon) 31 m from the centre"), none when it keeps it."""
    if not world.zones:
        return []
    spacing_m = min(SAMPLE_M, radius_m or SAMPLE_M)
    got = track_clearance(world, sampled(np.asarray(points, dtype=float)[:, :2], spacing_m))
    need = world.clearance_m + radius_m - TOLERANCE_M
    return [
        f"zone {z.index} ({z.kind}{', inclusion' if z.inclusion else ''}) {z.closest_m:.0f} m from its centre"
        for z in got.zones
        if z.closest_m < need
    ]


def disk_clear(world: FenceWorld, points: np.ndarray, radius_m: float) -> bool:
    """Whether every point of the polyline `points` grown by `radius_m` keeps the world's clearance."""
    return not disk_blockers(world, points, radius_m)
