"""Typed mission items: the one place where MAVLink's 1e7 lat/lon scaling lives.

A `MissionItem` is what the mission, fence and rally transfers move. Positions
are in degrees and metres; `params` are param1..param4 as MAVLink defines them
for the item's command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

MISSION = mavlink.MAV_MISSION_TYPE_MISSION
FENCE = mavlink.MAV_MISSION_TYPE_FENCE
RALLY = mavlink.MAV_MISSION_TYPE_RALLY

_E7 = 1e7

# Commands whose x/y are a position the vehicle flies to (the ends of a leg).
POSITION_COMMANDS = frozenset(
    {
        mavlink.MAV_CMD_NAV_WAYPOINT,
        mavlink.MAV_CMD_NAV_LOITER_UNLIM,
        mavlink.MAV_CMD_NAV_LOITER_TURNS,
        mavlink.MAV_CMD_NAV_LOITER_TIME,
        mavlink.MAV_CMD_NAV_LAND,
        mavlink.MAV_CMD_NAV_TAKEOFF,
        mavlink.MAV_CMD_NAV_LOITER_TO_ALT,
        mavlink.MAV_CMD_NAV_SPLINE_WAYPOINT,
        mavlink.MAV_CMD_NAV_VTOL_TAKEOFF,
        mavlink.MAV_CMD_NAV_VTOL_LAND,
        mavlink.MAV_CMD_NAV_PAYLOAD_PLACE,
    }
)

# Frames whose x/y are lat/lon scaled by 1e7 in MISSION_ITEM_INT.
_GLOBAL_FRAMES = frozenset(
    {
        mavlink.MAV_FRAME_GLOBAL,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mavlink.MAV_FRAME_GLOBAL_INT,
        mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)


@dataclass(frozen=True)
class MissionItem:
    """One item of a mission, fence or rally plan, in domain units."""

    seq: int
    command: int
    frame: int = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    lat_deg: float = 0.0
    lon_deg: float = 0.0
    alt_m: float = 0.0
    current: bool = False
    autocontinue: bool = True
    mission_type: int = MISSION

    @property
    def is_position(self) -> bool:
        """True when the vehicle flies to this item's lat/lon (a leg end)."""
        return self.command in POSITION_COMMANDS

    @property
    def is_global(self) -> bool:
        return self.frame in _GLOBAL_FRAMES

    def with_seq(self, seq: int) -> MissionItem:
        return replace(self, seq=seq)

    # ---- wire conversion: the only place that knows about 1e7 ----

    def to_msg(self, target_system: int, target_component: int) -> mavlink.MAVLink_mission_item_int_message:
        """MISSION_ITEM_INT for this item (lat/lon scaled by 1e7 in global frames)."""
        if self.is_global:
            x, y = round(self.lat_deg * _E7), round(self.lon_deg * _E7)
        else:
            x, y = round(self.lat_deg), round(self.lon_deg)
        p1, p2, p3, p4 = (float(p) for p in self.params)
        return mavlink.MAVLink_mission_item_int_message(
            target_system,
            target_component,
            self.seq,
            self.frame,
            self.command,
            int(self.current),
            int(self.autocontinue),
            p1,
            p2,
            p3,
            p4,
            x,
            y,
            float(self.alt_m),
            self.mission_type,
        )

    @classmethod
    def from_msg(cls, msg) -> MissionItem:
        """From MISSION_ITEM_INT (scaled) or legacy MISSION_ITEM (float degrees)."""
        frame = int(msg.frame)
        is_int = msg.get_type() == "MISSION_ITEM_INT"
        if frame in _GLOBAL_FRAMES and is_int:
            lat, lon = msg.x / _E7, msg.y / _E7
        else:
            lat, lon = float(msg.x), float(msg.y)
        return cls(
            seq=int(msg.seq),
            command=int(msg.command),
            frame=frame,
            params=(float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)),
            lat_deg=lat,
            lon_deg=lon,
            alt_m=float(msg.z),
            current=bool(msg.current),
            autocontinue=bool(msg.autocontinue),
            mission_type=int(getattr(msg, "mission_type", MISSION)),
        )

    def same_as(self, other: MissionItem, tol_deg: float = 2e-7, tol_m: float = 1e-3) -> bool:
        """Equal as a vehicle stores it: lat/lon to the 1e7 grid, floats to float32."""

        def close(a: float, b: float, tol: float) -> bool:
            if math.isnan(a) and math.isnan(b):
                return True
            return abs(a - b) <= tol + 1e-6 * abs(a)

        return (
            self.seq == other.seq
            and self.command == other.command
            and self.frame == other.frame
            and self.mission_type == other.mission_type
            and self.autocontinue == other.autocontinue
            and all(close(a, b, 1e-4) for a, b in zip(self.params, other.params))
            and close(self.lat_deg, other.lat_deg, tol_deg)
            and close(self.lon_deg, other.lon_deg, tol_deg)
            and close(self.alt_m, other.alt_m, tol_m)
        )


def renumber(items: list[MissionItem]) -> list[MissionItem]:
    """Give items consecutive seq numbers 0..n-1 in their list order."""
    return [item.with_seq(i) for i, item in enumerate(items)]
