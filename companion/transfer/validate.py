"""The item rules every upload checks before the first byte is sent.

`validate_items(items, mission_type)` raises `InputError` naming the first
item (by its index in the plan and its seq) that breaks a rule:

- a mission's position items, and every fence and rally item, have a finite
  latitude and longitude in range (|lat| <= 90, |lon| <= 180) and a finite
  altitude;
- a fence holds only fence commands (5000-5004), a rally only rally points (5100);
- every item fits the MAVLink wire (MISSION_ITEM_INT) and means something to
  the autopilot: the command is a MAV_CMD and the frame a MAV_FRAME of the
  dialect, seq within 0..65535, params 1-4 NaN (QGC's "unchanged") or finite
  within float32's range, the altitude finite within float32's range, the
  x/y of a local frame within int32, and of a global frame (any command's)
  finite and within int32 once scaled by 1e7. A value that does not fit would fail in
  the middle of the transfer (pymavlink cannot pack it) or be refused by the
  vehicle item by item, leaving a partial plan.

The fence's geometry rules (vertex runs, simple polygons, radii) are the
service's (`companion.geo.fence_world.validate_fence`); `validate_fence_upload`
adds the rules of a fence about to be uploaded (no repeated or collinear
vertex): callers that upload a fence pass it as ``validate=``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.mavlink.command_ids import CMD_RALLY, FENCE_COMMANDS
from companion.mavlink.items import FENCE, RALLY, MissionItem

FLOAT32_MAX = 3.4028234663852886e38
_COMMANDS = frozenset(k for k in mavlink.enums["MAV_CMD"] if k != mavlink.MAV_CMD_ENUM_END)
_FRAMES = frozenset(k for k in mavlink.enums["MAV_FRAME"] if k != mavlink.MAV_FRAME_ENUM_END)


def _wire_problem(item: MissionItem) -> str | None:
    """Why `item` cannot go into a MISSION_ITEM_INT the autopilot takes, or None."""
    if type(item.command) is not int or item.command not in _COMMANDS:
        return f"command {item.command!r} is not a MAV_CMD the autopilot knows (0..65535, in the dialect)"
    if type(item.frame) is not int or item.frame not in _FRAMES:
        return f"frame {item.frame!r} is not a MAV_FRAME (e.g. 0 global, 3 relative altitude)"
    if not 0 <= item.seq <= 65535:
        return f"seq {item.seq} is outside 0..65535"
    for k, p in enumerate(item.params):
        if not math.isnan(p) and not (-FLOAT32_MAX <= p <= FLOAT32_MAX):
            return f"param{k + 1} {p!r} is infinite or too large for the wire (float32)"
    if not -FLOAT32_MAX <= item.alt_m <= FLOAT32_MAX:
        return f"altitude {item.alt_m!r} is NaN, infinite or too large for the wire (float32)"
    if not item.is_global:
        for name, v in (("x", item.lat_deg), ("y", item.lon_deg)):
            if not (math.isfinite(v) and abs(v) < 2**31):
                return f"{name} {v!r} of a local frame does not fit the wire (int32)"
    return None


def _global_xy_problem(item: MissionItem) -> str | None:
    """Why a global frame's x/y (any command's, a DO_JUMP's too) cannot be scaled into int32, or None."""
    if not item.is_global:
        return None
    for name, v in (("x (latitude)", item.lat_deg), ("y (longitude)", item.lon_deg)):
        if not (math.isfinite(v) and abs(v) * 1e7 < 2**31):
            return f"{name} {v!r} is NaN, infinite or does not fit the wire (int32 of 1e-7 degrees)"
    return None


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
        wire = _wire_problem(item)
        if wire is not None:
            raise InputError(f"{where}: {wire}")
        if kind == "fence" and item.command not in FENCE_COMMANDS:
            raise InputError(f"{where}: command {item.command} is not a fence command")
        if kind == "rally" and item.command != CMD_RALLY:
            raise InputError(f"{where}: command {item.command} is not a rally point ({CMD_RALLY})")
        problem = _position_problem(item) if kind != "mission" or item.is_position else None
        problem = problem or _global_xy_problem(item)
        if problem is not None:
            raise InputError(f"{where}: {problem}")


#: Two fence vertices closer than this are a repeated vertex; a vertex closer than this to the
#: line through its neighbours is a collinear one (metres).
VERTEX_TOL_M = 0.01


def validate_fence_upload(items: Sequence[MissionItem]) -> object:
    """The fence rules an upload checks: the service's (`validate_fence`: runs, radii, simple
    polygons, overlapping inclusion zones) and, stricter than what the service accepts from a
    vehicle, no repeated vertex (a zero-length edge; a last vertex that repeats the first and closes
    the ring is accepted) and no collinear vertex (one on the straight line through its neighbours, or
    a polygon with no area). Raises `FenceError` naming the item."""
    from companion.geo.fence_items import FenceError, group_zones
    from companion.geo.fence_world import validate_fence
    from companion.geo.geodesy import GeoPoint, horizontal_to_enu
    from companion.mavlink.command_ids import CMD_POLY_EXCL, CMD_POLY_INCL

    for command, run in group_zones(items):
        if command not in (CMD_POLY_INCL, CMD_POLY_EXCL):
            continue
        origin = GeoPoint(run[0].lat_deg, run[0].lon_deg, 0.0)
        e, n = horizontal_to_enu([v.lat_deg for v in run], [v.lon_deg for v in run], origin)
        xy = np.column_stack([np.atleast_1d(e), np.atleast_1d(n)]).astype(float)
        if len(xy) > 3 and np.linalg.norm(xy[-1] - xy[0]) < VERTEX_TOL_M:
            # the ring closed by repeating its first vertex, as MAVProxy and ground stations write it:
            # ArduPilot stores it; the service plans with the distinct vertices (fence_world._dedupe)
            xy, run = xy[:-1], run[:-1]
        prev, nxt = np.roll(xy, 1, axis=0), np.roll(xy, -1, axis=0)
        step = np.linalg.norm(xy - prev, axis=1)
        for k in np.flatnonzero(step < VERTEX_TOL_M):
            raise FenceError(
                f"fence item seq {run[k].seq}: polygon (from seq {run[0].seq}) repeats the vertex of seq "
                f"{run[k - 1].seq} (vertices {step[k]:.3g} m apart)"
            )
        base = nxt - prev
        cross = np.abs(base[:, 0] * (xy - prev)[:, 1] - base[:, 1] * (xy - prev)[:, 0])
        off = cross / np.maximum(np.linalg.norm(base, axis=1), 1e-12)
        for k in np.flatnonzero(off < VERTEX_TOL_M):
            raise FenceError(
                f"fence item seq {run[k].seq}: polygon (from seq {run[0].seq}) has a collinear vertex: it lies "
                f"on the line through seq {run[k - 1].seq} and seq {run[(k + 1) % len(run)].seq}"
            )
    return validate_fence(list(items))
