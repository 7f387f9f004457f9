"""Plans to upload in tests: a mission with home at seq 0, a fence, rally points."""

from __future__ import annotations

from dataclasses import replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem


def mission(home: GeoPoint, n: int, alt_m: float = 50.0, spacing_deg: float = 0.0007) -> list[MissionItem]:
    """Home, a takeoff, then waypoints on a zig-zag: `n` items in all."""
    items = [
        MissionItem(
            seq=0,
            command=mavlink.MAV_CMD_NAV_WAYPOINT,
            frame=mavlink.MAV_FRAME_GLOBAL,
            lat_deg=home.lat_deg,
            lon_deg=home.lon_deg,
            alt_m=home.alt_m,
        )
    ]
    items.append(MissionItem(seq=1, command=mavlink.MAV_CMD_NAV_TAKEOFF, params=(15.0, 0, 0, 0), alt_m=alt_m))
    for i in range(2, n):
        if i % 7 == 0:
            items.append(
                MissionItem(
                    seq=i,
                    command=mavlink.MAV_CMD_DO_CHANGE_SPEED,
                    frame=mavlink.MAV_FRAME_MISSION,
                    params=(0.0, 18.0 + i % 3, -1.0, 0.0),
                )
            )
            continue
        items.append(
            MissionItem(
                seq=i,
                command=mavlink.MAV_CMD_NAV_WAYPOINT,
                lat_deg=home.lat_deg + spacing_deg * i,
                lon_deg=home.lon_deg + spacing_deg * (i % 2),
                alt_m=alt_m + i * 0.5,
                params=(0.0, 2.0, 0.0, float("nan")),
            )
        )
    return items


def fence(home: GeoPoint, shift_deg: float = 0.0) -> list[MissionItem]:
    """An inclusion square, an exclusion triangle, an exclusion circle, a return point."""
    items: list[MissionItem] = []
    square = [(-0.01, -0.01), (-0.01, 0.01), (0.01, 0.01), (0.01, -0.01)]
    for dy, dx in square:
        items.append(
            MissionItem(
                seq=0,
                command=mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
                frame=mavlink.MAV_FRAME_GLOBAL,
                params=(4, 0, 0, 0),
                lat_deg=home.lat_deg + dy + shift_deg,
                lon_deg=home.lon_deg + dx,
            )
        )
    for dy, dx in [(0.002, 0.0), (0.003, 0.001), (0.003, -0.001)]:
        items.append(
            MissionItem(
                seq=0,
                command=mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                frame=mavlink.MAV_FRAME_GLOBAL,
                params=(3, 0, 0, 0),
                lat_deg=home.lat_deg + dy + shift_deg,
                lon_deg=home.lon_deg + dx,
            )
        )
    items.append(
        MissionItem(
            seq=0,
            command=mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            frame=mavlink.MAV_FRAME_GLOBAL,
            params=(40.0, 0, 0, 0),
            lat_deg=home.lat_deg - 0.004 + shift_deg,
            lon_deg=home.lon_deg,
        )
    )
    items.append(
        MissionItem(
            seq=0,
            command=mavlink.MAV_CMD_NAV_FENCE_RETURN_POINT,
            frame=mavlink.MAV_FRAME_GLOBAL,
            lat_deg=home.lat_deg + 0.001,
            lon_deg=home.lon_deg,
            alt_m=60.0,
        )
    )
    return [replace(it, seq=i, mission_type=FENCE) for i, it in enumerate(items)]


def rally(home: GeoPoint) -> list[MissionItem]:
    return [
        MissionItem(
            seq=i,
            command=mavlink.MAV_CMD_NAV_RALLY_POINT,
            lat_deg=home.lat_deg + 0.001 * i,
            lon_deg=home.lon_deg - 0.001,
            alt_m=70.0,
            mission_type=RALLY,
        )
        for i in range(3)
    ]


def same_items(a: list[MissionItem], b: list[MissionItem], skip_home: bool = False) -> bool:
    if len(a) != len(b):
        return False
    start = 1 if skip_home else 0
    return all(x.same_as(y) for x, y in zip(a[start:], b[start:]))


__all__ = ["mission", "fence", "rally", "same_items", "MISSION", "FENCE", "RALLY"]
