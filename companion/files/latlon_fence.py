"""The classic ArduPilot / MAVProxy fence file: lines of `lat lon`.

The first line is the breach return point, the next lines the vertices of
the inclusion polygon, and the last line repeats the first vertex to close
it (the old FENCE_POINT protocol's layout; ArduPilot's autotest and
MAVProxy's `fence load` still read it). Read as pymavlink's
`mavwp.MissionItemProtocol_Fence.load` converts it: a
MAV_CMD_NAV_FENCE_RETURN_POINT, then one MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
per vertex with param1 = the vertex count. Fields are separated by any
whitespace; `#` lines and blank lines are skipped.

pymavlink's loader is not used because it names no line in its errors,
prints "Insufficient points in file" and loads nothing for a short file,
and drops the last line whether or not it repeats the first vertex. Here a
last line that repeats the first vertex is read as the closing (noted), and
one that does not is kept as a vertex (noted): nothing is dropped unseen.
"""

from __future__ import annotations

import re

from companion.files.model import FRAME_GLOBAL, FRAME_RELATIVE, Plan, PlanError
from companion.files.values import content_lines, geo, short, text_float
from companion.mavlink.command_ids import CMD_FENCE_RETURN, CMD_POLY_INCL
from companion.mavlink.items import FENCE, MissionItem

FORMAT = "lat lon fence (ArduPilot / MAVProxy)"

#: A line that starts this format (pymavlink's test for it: two numbers).
LATLON_LINE = re.compile(r"^\s*[-+0-9.]+\s+[-+0-9.]+\s*$")


def is_latlon_fence(first_line: str) -> bool:
    return bool(LATLON_LINE.match(first_line))


def plan_from_latlon_fence_text(text: str) -> Plan:
    """A Plan whose fence is the file's return point and inclusion polygon."""
    points: list[tuple[int, float, float]] = []
    for n, line in content_lines(text):
        where = f"fence line {n}"
        fields = line.split()
        if len(fields) != 2:
            raise PlanError(f"{where}: expected 'lat lon' (2 fields), got {len(fields)}: {short(line)}")
        p = geo(
            text_float(fields[0], where, "latitude"), text_float(fields[1], where, "longitude"), 0.0, where
        )
        points.append((n, p.lat_deg, p.lon_deg))
    if not points:
        raise PlanError("fence: the file holds no 'lat lon' line")
    notes = [f"fence line {points[0][0]}: the breach return point (the classic fence file's first line)"]
    verts = points[1:]
    if len(verts) >= 2 and verts[-1][1:] == verts[0][1:]:
        notes.append(
            f"fence line {verts[-1][0]}: repeats the first vertex, closing the polygon: not a vertex"
        )
        verts = verts[:-1]
    elif verts:
        notes.append(
            f"fence line {verts[-1][0]}: does not repeat the first vertex (the classic file closes the "
            "polygon that way): kept as a vertex"
        )
    if len(verts) < 3:
        raise PlanError(
            f"fence: a polygon needs at least 3 vertices after the return point, got {len(verts)} "
            f"(lines: return point, vertices, the first vertex again)"
        )
    fence = [
        MissionItem(
            0,
            CMD_FENCE_RETURN,
            FRAME_RELATIVE,
            lat_deg=points[0][1],
            lon_deg=points[0][2],
            mission_type=FENCE,
        )
    ]
    fence += [
        MissionItem(
            k + 1,
            CMD_POLY_INCL,
            FRAME_GLOBAL,
            params=(float(len(verts)), 0.0, 0.0, 0.0),
            lat_deg=lat,
            lon_deg=lon,
            mission_type=FENCE,
        )
        for k, (_, lat, lon) in enumerate(verts)
    ]
    notes.append(f"fence: an inclusion polygon of {len(verts)} vertices and a return point")
    return Plan(fence=fence, notes=tuple(notes), file_format=FORMAT)
