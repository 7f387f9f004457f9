"""The MAV_CMD ids the companion reads and writes, in one place, from pymavlink's dialect.

Mission, fence and rally items carry these in their ``command`` field
(`companion.mavlink.items.MissionItem`).
"""

from __future__ import annotations

from pymavlink import mavutil

_cmd = mavutil.mavlink

CMD_WAYPOINT = _cmd.MAV_CMD_NAV_WAYPOINT
CMD_DO_JUMP = _cmd.MAV_CMD_DO_JUMP
CMD_RTL = _cmd.MAV_CMD_NAV_RETURN_TO_LAUNCH
TAKEOFF_COMMANDS = frozenset({_cmd.MAV_CMD_NAV_TAKEOFF, _cmd.MAV_CMD_NAV_VTOL_TAKEOFF})

CMD_RALLY = _cmd.MAV_CMD_NAV_RALLY_POINT  # 5100

CMD_FENCE_RETURN = _cmd.MAV_CMD_NAV_FENCE_RETURN_POINT  # 5000
CMD_POLY_INCL = _cmd.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION  # 5001
CMD_POLY_EXCL = _cmd.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION  # 5002
CMD_CIRCLE_INCL = _cmd.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION  # 5003
CMD_CIRCLE_EXCL = _cmd.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION  # 5004
FENCE_COMMANDS = frozenset({CMD_FENCE_RETURN, CMD_POLY_INCL, CMD_POLY_EXCL, CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL})
