"""The `geoFence` and `rallyPoints` sections of a QGroundControl `.plan`, read into fence and rally items.

Version 2 (what QGC writes since 3.3, and what this module writes):
`geoFence` = {polygons: [{polygon: [[lat, lon], ...], inclusion, version 1}],
circles: [{circle: {center: [lat, lon], radius}, inclusion, version 1}],
breachReturn: [lat, lon, alt] (optional), version 2}; `rallyPoints` =
{points: [[lat, lon, alt], ...], version 2}.

Version 1 (older QGC; today's QGC skips such sections without a word): the
fence is one `polygon` (an inclusion polygon, ArduPilot's only kind then)
with an optional `breachReturn`, rally points are `points` as in version 2.
They are read, with a note, rather than dropped.
"""

from __future__ import annotations

from typing import Any

from companion.files.model import FRAME_GLOBAL, FRAME_RELATIVE, PlanError
from companion.files.values import geo, latlon_pair, num, short, version
from companion.mavlink.command_ids import (
    CMD_CIRCLE_EXCL,
    CMD_CIRCLE_INCL,
    CMD_FENCE_RETURN,
    CMD_POLY_EXCL,
    CMD_POLY_INCL,
    CMD_RALLY,
)
from companion.mavlink.items import FENCE, RALLY, MissionItem


class _FenceBuilder:
    """Fence items numbered in the order they are added."""

    def __init__(self) -> None:
        self.items: list[MissionItem] = []

    def add(
        self, command: int, lat: float, lon: float, p1: float, alt: float = 0.0, frame: int = FRAME_GLOBAL
    ) -> None:
        self.items.append(
            MissionItem(
                seq=len(self.items),
                command=command,
                frame=frame,
                params=(p1, 0.0, 0.0, 0.0),
                lat_deg=lat,
                lon_deg=lon,
                alt_m=alt,
                mission_type=FENCE,
            )
        )

    def polygon(self, verts: list[tuple[float, float]], inclusion: bool, where: str) -> None:
        if len(verts) < 3:
            raise PlanError(f"{where}: a polygon needs at least 3 vertices, got {len(verts)}")
        for lat, lon in verts:
            self.add(CMD_POLY_INCL if inclusion else CMD_POLY_EXCL, lat, lon, float(len(verts)))


def fence_from_dict(doc: Any, notes: list[str]) -> list[MissionItem]:
    if doc is None:
        return []
    if not isinstance(doc, dict):
        raise PlanError("geoFence: must be an object")
    version(doc.get("version"), (1, 2), "geoFence")
    fence = _FenceBuilder()
    if doc.get("version") == 1 and doc.get("polygon"):
        old = doc["polygon"]
        if not isinstance(old, list):
            raise PlanError("geoFence polygon: must be a list of [lat, lon]")
        verts = [latlon_pair(v, f"geoFence polygon vertex {k}") for k, v in enumerate(old)]
        fence.polygon(verts, True, "geoFence polygon")
        notes.append(
            f"geoFence version 1 (QGroundControl's older format): its polygon read as one inclusion "
            f"polygon of {len(verts)} vertices"
        )
    for key in ("polygons", "circles"):
        if not isinstance(doc.get(key, []), list):
            raise PlanError(f"geoFence {key}: must be a list")
    for i, poly in enumerate(doc.get("polygons", [])):
        where = f"geoFence polygon {i}"
        if not isinstance(poly, dict) or not isinstance(poly.get("polygon"), list):
            raise PlanError(f"{where}: expected {{'polygon': [[lat, lon], ...], 'inclusion': bool}}")
        version(poly.get("version"), (1,), where)
        incl = _inclusion(poly, where)
        fence.polygon(
            [latlon_pair(v, f"{where} vertex {k}") for k, v in enumerate(poly["polygon"])], incl, where
        )
    for i, circ in enumerate(doc.get("circles", [])):
        where = f"geoFence circle {i}"
        c = circ.get("circle") if isinstance(circ, dict) else None
        if not isinstance(c, dict):
            raise PlanError(
                f"{where}: expected {{'circle': {{'center': [lat, lon], 'radius': r}}, 'inclusion': bool}}"
            )
        version(circ.get("version"), (1,), where)
        incl = _inclusion(circ, where)
        lat, lon = latlon_pair(c.get("center"), f"{where} center")
        fence.add(
            CMD_CIRCLE_INCL if incl else CMD_CIRCLE_EXCL, lat, lon, num(c.get("radius"), f"{where} radius")
        )
    br = doc.get("breachReturn")
    if br is not None:
        if not isinstance(br, list) or len(br) not in (2, 3):
            raise PlanError(f"geoFence breachReturn: expected [lat, lon, alt], got {short(br)}")
        p = geo(br[0], br[1], br[2] if len(br) == 3 else 0.0, "geoFence breachReturn")
        fence.add(CMD_FENCE_RETURN, p.lat_deg, p.lon_deg, 0.0, p.alt_m, FRAME_RELATIVE)
    return fence.items


def _inclusion(zone: dict[str, Any], where: str) -> bool:
    incl = zone.get("inclusion", True)
    if not isinstance(incl, bool):
        raise PlanError(f"{where}: inclusion must be true or false")
    return incl


def rally_from_dict(doc: Any, notes: list[str]) -> list[MissionItem]:
    if doc is None:
        return []
    if not isinstance(doc, dict) or not isinstance(doc.get("points", []), list):
        raise PlanError("rallyPoints: expected {'points': [[lat, lon, alt], ...]}")
    version(doc.get("version"), (1, 2), "rallyPoints")
    out = []
    for i, pt in enumerate(doc.get("points", [])):
        if not isinstance(pt, list) or len(pt) != 3:
            raise PlanError(f"rally point {i}: expected [lat, lon, alt], got {short(pt)}")
        p = geo(pt[0], pt[1], pt[2], f"rally point {i}")
        out.append(
            MissionItem(
                seq=i,
                command=CMD_RALLY,
                frame=FRAME_RELATIVE,
                lat_deg=p.lat_deg,
                lon_deg=p.lon_deg,
                alt_m=p.alt_m,
                mission_type=RALLY,
            )
        )
    if out and doc.get("version") == 1:
        notes.append(f"rallyPoints version 1 (QGroundControl's older format): {len(out)} points read")
    return out


def fence_to_dict(fence: list[MissionItem]) -> dict[str, Any]:
    """QGC's version 2 `geoFence` object (polygons, circles, breachReturn)."""
    polygons, circles = [], []
    breach = None
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            n = int(it.params[0]) if it.params[0] == it.params[0] else 0
            run = fence[i : i + n]
            if n < 1 or len(run) != n or any(v.command != it.command for v in run):
                raise PlanError(f"fence item {it.seq}: vertex count {it.params[0]:g} does not match its run")
            polygons.append(
                {
                    "inclusion": it.command == CMD_POLY_INCL,
                    "polygon": [[v.lat_deg, v.lon_deg] for v in run],
                    "version": 1,
                }
            )
            i += n
            continue
        if it.command in (CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL):
            circles.append(
                {
                    "circle": {"center": [it.lat_deg, it.lon_deg], "radius": float(it.params[0])},
                    "inclusion": it.command == CMD_CIRCLE_INCL,
                    "version": 1,
                }
            )
        elif it.command == CMD_FENCE_RETURN:
            breach = [it.lat_deg, it.lon_deg, it.alt_m]
        else:
            raise PlanError(f"fence item {it.seq}: command {it.command} is not a fence command")
        i += 1
    out: dict[str, Any] = {"circles": circles, "polygons": polygons, "version": 2}
    if breach is not None:
        out["breachReturn"] = breach
    return out


def rally_to_dict(rally: list[MissionItem]) -> dict[str, Any]:
    return {"points": [[r.lat_deg, r.lon_deg, r.alt_m] for r in rally], "version": 2}
