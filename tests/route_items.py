"""Mission waypoints and fence circles placed in east/north metres from one home, for route tests."""

from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.mavlink.items import FENCE, MissionItem

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
REL = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


def wp(seq: int, east: float, north: float) -> MissionItem:
    lat, lon = enu_to_horizontal(east, north, HOME)
    return MissionItem(seq, mavlink.MAV_CMD_NAV_WAYPOINT, REL, (0, 0, 0, 0), float(lat), float(lon), 40.0)


def circle(east: float, north: float, radius: float) -> MissionItem:
    lat, lon = enu_to_horizontal(east, north, HOME)
    return MissionItem(
        0, mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION, 0, (radius, 0, 0, 0), float(lat), float(lon), 0.0,
        mission_type=FENCE,
    )  # fmt: skip
