"""The `Plan` every file format reads into and writes from, and its error.

A `Plan` holds what a ground station file holds, as MAVLink mission items:

- `home`: the planned home position (lat, lon, alt AMSL), or None when the
  file names none.
- `mission`: the mission as it is stored on an ArduPilot vehicle, *including
  seq 0 = home* (MAV_CMD_NAV_WAYPOINT, MAV_FRAME_GLOBAL, home's lat/lon/alt).
  Items are numbered 0..n-1. A plan read from a file always has this seq 0
  item when it has a mission; when the file names no home (a `.waypoints`
  fragment numbered from 1) seq 0 is a placeholder at the first position
  item, `home` stays None and a note says so.
- `fence`: MAVLink fence items (mission_type FENCE): per polygon one
  MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION/EXCLUSION (5001/5002) item per
  vertex with param1 = the polygon's vertex count; per circle one
  MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION/EXCLUSION (5003/5004) with
  param1 = radius in metres; the breach return point as
  MAV_CMD_NAV_FENCE_RETURN_POINT (5000). Numbered from 0.
- `rally`: MAV_CMD_NAV_RALLY_POINT (5100) items, relative altitude.
- `notes`: what the reader did that a user should know (a survey expanded to
  its stored items, a dialect recognised, a value the vehicle does not keep):
  the command line prints them on stderr, so nothing is changed silently.
- `file_format`: the format and dialect the plan was read from ("" when
  built in code).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.geo.geodesy import GeoPoint
from companion.mavlink.command_ids import CMD_WAYPOINT
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem

FRAME_GLOBAL = mavlink.MAV_FRAME_GLOBAL
FRAME_RELATIVE = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT


class PlanError(InputError):
    """A plan file or Plan that breaks a format rule; the message names the item and the rule."""


@dataclass(frozen=True)
class Plan:
    """A mission (seq 0 = home, as on the vehicle), fence and rally points."""

    home: GeoPoint | None = None
    mission: list[MissionItem] = field(default_factory=list)
    fence: list[MissionItem] = field(default_factory=list)
    rally: list[MissionItem] = field(default_factory=list)
    cruise_speed_ms: float | None = None
    hover_speed_ms: float | None = None
    firmware_type: int = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    vehicle_type: int = mavlink.MAV_TYPE_GENERIC
    notes: tuple[str, ...] = field(default=(), compare=False)
    file_format: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        for name, items, mtype in (
            ("mission", self.mission, MISSION),
            ("fence", self.fence, FENCE),
            ("rally", self.rally, RALLY),
        ):
            for i, item in enumerate(items):
                if item.seq != i:
                    raise PlanError(f"{name} item {i}: seq is {item.seq}, items must be numbered 0..n-1")
                if item.mission_type != mtype:
                    raise PlanError(f"{name} item {i}: mission_type {item.mission_type} is not {mtype}")

    @property
    def mission_without_home(self) -> list[MissionItem]:
        """The mission items after seq 0 (home)."""
        return list(self.mission[1:])


def home_item(home: GeoPoint) -> MissionItem:
    """The seq 0 item ArduPilot stores for home: a waypoint at home, AMSL."""
    return MissionItem(
        seq=0,
        command=CMD_WAYPOINT,
        frame=FRAME_GLOBAL,
        lat_deg=home.lat_deg,
        lon_deg=home.lon_deg,
        alt_m=home.alt_m,
        current=False,
        autocontinue=True,
    )


def with_home(home: GeoPoint, items: list[MissionItem]) -> list[MissionItem]:
    """Home as seq 0, then `items` (which exclude home) numbered from 1."""
    out = [home_item(home)]
    out += [replace(it, seq=i + 1, mission_type=MISSION) for i, it in enumerate(items)]
    return out


def placeholder_home(items: list[MissionItem]) -> GeoPoint:
    """A seq 0 stand-in for a file that names no home: the first position item's lat/lon at 0 m, else 0, 0, 0
    (ArduPilot replaces seq 0 with its own home; PX4 stores no home item)."""
    first = next((it for it in items if it.is_position and (it.lat_deg or it.lon_deg)), None)
    return GeoPoint(first.lat_deg, first.lon_deg, 0.0) if first else GeoPoint(0.0, 0.0, 0.0)
