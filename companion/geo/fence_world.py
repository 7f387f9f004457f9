"""Geofence items -> the planner's world: convex obstacles, bounds and clearance.

Input: MAVLink fence items (mission_type FENCE) as downloaded from the
vehicle, home, and the altitude fence / margin parameters. Output: a
`FenceWorld` whose `scene(start, goal, r1, r2)` is a scene dict in the
format of scene-format.md (dim 3).

How each zone is represented (see docs/fence.md for pictures and numbers):

- Exclusion polygon (5002): a prism from below the floor to above the
  ceiling. A non-convex polygon is split into convex pieces whose union is
  exactly the polygon: ear-clipping triangulation, then Hertel-Mehlhorn
  (drop each diagonal whose two pieces merge into a convex one).
- Exclusion circle (5004): a cylinder of the zone's radius.
- Inclusion polygon (5001): the scene's horizontal bounds become the
  polygon's bounding box padded by `INCLUSION_PAD_M`; the region between
  the polygon and the padded box is covered by obstacles: the pockets
  between the polygon and its bounding box (each split into convex pieces
  as above) plus four rectangles for the pad. Every inclusion edge is thus
  an obstacle face, and the planner keeps its clearance from it.
- Inclusion circle (5003, and ArduPilot's FENCE_TYPE circle around home):
  replaced by the inscribed regular N-gon (vertices on the circle, so the
  N-gon lies inside it: never allows the path outside), then handled as an
  inclusion polygon. N is the smallest multiple of 4 >= 16 whose sagitta
  r (1 - cos(pi/N)) is at most `circle_sagitta_m` (0.5 m by default; capped
  at 256). The inside area given up is r^2 (pi - N/2 sin(2 pi/N)), a
  fraction of about (2 pi / N)^2 / 6 (0.16 % at N = 64).
- Several inclusion zones: the vehicle must be inside all of them
  (ArduPilot's rule), so the bounds are the intersection of their padded
  boxes and every zone adds its outside obstacles.
- Altitude: FENCE_ALT_MAX / FENCE_ALT_MIN (when FENCE_TYPE enables them,
  bits 1 and 8) are the ceiling and floor, relative to home. The scene's z
  bounds are [floor + clearance, ceiling - clearance]; obstacles reach
  `Z_PAD_M` past both so they cannot be overflown. Without an altitude
  fence the ceiling/floor default to `DEFAULT_CEILING_M` / `DEFAULT_FLOOR_M`.
- Clearance: max(FENCE_MARGIN, the caller's margin).
- Return point (5000): kept as `return_point_enu`, not an obstacle.

A fence that breaks a rule is refused with `FenceError` naming the item's
seq and the rule; nothing is planned from it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.geo.fence_geometry import (
    check_simple,
    circle_sides,
    convex_decompose,
    inclusion_pieces,
    inscribed_polygon,
    signed_distance,
)
from companion.geo.fence_items import (
    DEFAULT_CEILING_M,
    DEFAULT_FLOOR_M,
    HOME_CIRCLE_SEQ,
    FenceError,
    FenceLimits,
    FenceZone,
    group_zones,
)
from companion.geo.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.command_ids import CMD_CIRCLE_EXCL, CMD_FENCE_RETURN, CMD_POLY_EXCL, CMD_POLY_INCL
from companion.mavlink.items import MissionItem

Z_PAD_M = 10.0
INCLUSION_PAD_M = 10.0
OPEN_PAD_M = 500.0


@dataclass(frozen=True)
class FenceWorld:
    """The planner's view of a fence: bounds, convex obstacles (scene-format dicts), clearance."""

    bounds_min: tuple[float, float, float]
    bounds_max: tuple[float, float, float]
    obstacles: tuple[dict[str, Any], ...]
    clearance_m: float
    zones: tuple[FenceZone, ...]
    home: GeoPoint
    floor_m: float
    ceiling_m: float
    has_inclusion: bool
    return_point_m: tuple[float, float, float] | None = None
    sources: tuple[str, ...] = field(default=())

    def scene(
        self,
        start: Sequence[float],
        goal: Sequence[float],
        r1: float = 0.0,
        r2: float = 0.0,
        name: str = "geofence",
    ) -> dict[str, Any]:
        """A full scene dict (scene-format.md, dim 3) for one leg.

        Without an inclusion fence the horizontal bounds grow to hold start
        and goal with `OPEN_PAD_M` to spare; with one they stay the fence's.
        """
        lo, hi = np.array(self.bounds_min), np.array(self.bounds_max)
        if not self.has_inclusion:
            pts = np.array([start, goal], dtype=float)
            lo[:2] = np.minimum(lo[:2], pts[:, :2].min(axis=0) - OPEN_PAD_M)
            hi[:2] = np.maximum(hi[:2], pts[:, :2].max(axis=0) + OPEN_PAD_M)
        return {
            "format": 1,
            "name": name,
            "dim": 3,
            "bounds": {"min": [float(v) for v in lo], "max": [float(v) for v in hi]},
            "start": [float(v) for v in start],
            "goal": [float(v) for v in goal],
            "vehicle": {"clearance": float(self.clearance_m), "r1": float(r1), "r2": float(r2)},
            "obstacles": [dict(o) for o in self.obstacles],
        }

    def violation(self, point_m: Sequence[float]) -> str | None:
        """Why a point (ENU) is not a valid leg end, or None: inside a zone grown by the clearance,
        outside an inclusion zone shrunk by it, or outside the altitude range."""
        p = np.asarray(point_m, dtype=float)
        c = self.clearance_m
        if p.shape[0] >= 3 and not (self.bounds_min[2] <= p[2] <= self.bounds_max[2]):
            return (
                f"altitude {p[2]:.1f} m is outside the fence's altitude range "
                f"[{self.bounds_min[2]:.1f}, {self.bounds_max[2]:.1f}] m (with clearance {c:g} m)"
            )
        for z in self.zones:
            if z.kind == "circle":
                center, radius = z.circle
                d = math.dist(p[:2], center) - radius  # >0 outside
            else:
                d = signed_distance(np.asarray(z.vertices_m), p[:2])
            if z.inclusion and d > -c:
                return f"outside {z.describe()} or within {c:g} m of its edge"
            if not z.inclusion and d < c:
                return f"inside {z.describe()} or within {c:g} m of it"
        return None


# ====================================================================== building the world


def fence_to_world(
    fence_items: Sequence[MissionItem],
    home: GeoPoint,
    limits: FenceLimits | Mapping[str, float] | None = None,
    margin_m: float = 0.0,
    *,
    circle_sagitta_m: float = 0.5,
) -> FenceWorld:
    """Turn fence items into a FenceWorld around `home`.

    `limits` is a FenceLimits or the vehicle's parameters (read with
    FenceLimits.from_params). The clearance is max(FENCE_MARGIN, margin_m).
    """
    if limits is None:
        limits = FenceLimits()
    elif not isinstance(limits, FenceLimits):
        limits = FenceLimits.from_params(limits)
    clearance = max(float(limits.margin_m), float(margin_m))
    ceiling = limits.alt_max_m if limits.alt_max_m is not None else DEFAULT_CEILING_M
    floor = limits.alt_min_m if limits.alt_min_m is not None else DEFAULT_FLOOR_M
    if not ceiling - floor > 2 * clearance:
        raise FenceError(
            f"altitude fence: ceiling {ceiling:g} m and floor {floor:g} m leave no room "
            f"for the clearance {clearance:g} m"
        )
    z_lo, z_hi = floor - Z_PAD_M, ceiling + Z_PAD_M

    groups = group_zones(fence_items)
    pts = [it for _, run in groups for it in run]
    if pts:
        e, n = horizontal_to_enu([p.lat_deg for p in pts], [p.lon_deg for p in pts], home)
        enu = {id(p): (float(x), float(y)) for p, x, y in zip(pts, np.atleast_1d(e), np.atleast_1d(n))}
    else:
        enu = {}

    zones: list[FenceZone] = []
    obstacles: list[dict[str, Any]] = []
    inclusion_boxes: list[tuple[float, float, float, float]] = []
    return_point = None

    for command, run in groups:
        seqs = tuple(it.seq for it in run)
        if command == CMD_FENCE_RETURN:
            x, y = enu[id(run[0])]
            return_point = (x, y, float(run[0].alt_m))
            continue
        if command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            verts, seqs = _dedupe(np.array([enu[id(it)] for it in run]), seqs)
            check_simple(verts, seqs)
            if command == CMD_POLY_EXCL:
                pieces = convex_decompose(verts)
                zones.append(
                    FenceZone("polygon", False, seqs, _tup(verts), pieces_m=tuple(map(_tup, pieces)))
                )
                obstacles += [_prism(p, z_lo, z_hi) for p in pieces]
            else:
                box, pieces = inclusion_pieces(verts, INCLUSION_PAD_M)
                inclusion_boxes.append(box)
                zones.append(FenceZone("polygon", True, seqs, _tup(verts), pieces_m=tuple(map(_tup, pieces))))
                obstacles += [_prism(p, z_lo, z_hi) for p in pieces]
            continue
        it = run[0]
        center, radius = enu[id(it)], float(it.params[0])
        if command == CMD_CIRCLE_EXCL:
            zones.append(FenceZone("circle", False, seqs, center_m=center, radius_m=radius))
            obstacles.append(
                {
                    "type": "cylinder",
                    "base": [center[0], center[1], z_lo],
                    "radius": radius,
                    "height": z_hi - z_lo,
                }
            )
        else:
            box, pieces, ngon = _circle_inclusion(center, radius, circle_sagitta_m)
            inclusion_boxes.append(box)
            zones.append(
                FenceZone("circle", True, seqs, _tup(ngon), center, radius, tuple(map(_tup, pieces)))
            )
            obstacles += [_prism(p, z_lo, z_hi) for p in pieces]

    if limits.home_radius_m is not None:
        if not limits.home_radius_m > 0:
            raise FenceError(f"circle fence around home: radius {limits.home_radius_m} must be positive")
        box, pieces, ngon = _circle_inclusion((0.0, 0.0), limits.home_radius_m, circle_sagitta_m)
        inclusion_boxes.append(box)
        zones.append(
            FenceZone(
                "circle",
                True,
                (HOME_CIRCLE_SEQ,),
                _tup(ngon),
                (0.0, 0.0),
                limits.home_radius_m,
                tuple(map(_tup, pieces)),
            )
        )
        obstacles += [_prism(p, z_lo, z_hi) for p in pieces]

    if inclusion_boxes:
        b = np.array(inclusion_boxes)
        xmin, ymin = b[:, 0].max(), b[:, 1].max()
        xmax, ymax = b[:, 2].min(), b[:, 3].min()
        if not (xmin < xmax and ymin < ymax):
            raise FenceError("inclusion fences do not overlap: there is nowhere to fly")
    else:
        xy = [(0.0, 0.0)] + [enu[id(p)] for p in pts]
        for z in zones:
            if z.kind == "circle":
                (cx, cy), r = z.circle
                xy += [(cx - r, cy - r), (cx + r, cy + r)]
        a = np.array(xy)
        xmin, ymin = a.min(axis=0) - OPEN_PAD_M
        xmax, ymax = a.max(axis=0) + OPEN_PAD_M
    if inclusion_boxes:  # pieces wholly outside the bounds cannot meet a path: leave them out
        obstacles = [
            o
            for o in obstacles
            if _overlaps(o, xmin - clearance, ymin - clearance, xmax + clearance, ymax + clearance)
        ]
    return FenceWorld(
        bounds_min=(float(xmin), float(ymin), floor + clearance),
        bounds_max=(float(xmax), float(ymax), ceiling - clearance),
        obstacles=tuple(obstacles),
        clearance_m=clearance,
        zones=tuple(zones),
        home=home,
        floor_m=floor,
        ceiling_m=ceiling,
        has_inclusion=bool(inclusion_boxes),
        return_point_m=return_point,
        sources=limits.sources,
    )


def _dedupe(verts: np.ndarray, seqs: tuple[int, ...]) -> tuple[np.ndarray, tuple[int, ...]]:
    """Drop a vertex equal to the one before it (a zero-length edge, harmless)."""
    keep = [k for k in range(len(verts)) if not np.allclose(verts[k], verts[k - 1], atol=1e-6)] or [0]
    if len(keep) < 3:
        raise FenceError(f"fence item seq {seqs[0]}: polygon has fewer than 3 distinct vertices")
    return verts[keep], tuple(seqs[k] for k in keep)


def _overlaps(obstacle: dict[str, Any], xmin: float, ymin: float, xmax: float, ymax: float) -> bool:
    if obstacle["type"] == "cylinder":
        (cx, cy, _), r = obstacle["base"], obstacle["radius"]
        lo, hi = (cx - r, cy - r), (cx + r, cy + r)
    else:
        v = np.asarray(obstacle["vertices"])
        lo, hi = v.min(axis=0), v.max(axis=0)
    return bool(lo[0] < xmax and hi[0] > xmin and lo[1] < ymax and hi[1] > ymin)


def _tup(verts: np.ndarray) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in verts)


def _prism(verts: np.ndarray, z_lo: float, z_hi: float) -> dict[str, Any]:
    return {"type": "prism", "vertices": [[float(x), float(y)] for x, y in verts], "z": [z_lo, z_hi]}


def _circle_inclusion(center: tuple[float, float], radius: float, sagitta_m: float):
    n = circle_sides(radius, sagitta_m)
    ngon = inscribed_polygon(center, radius, n)
    box, pieces = inclusion_pieces(ngon, INCLUSION_PAD_M)
    return box, pieces, ngon


def validate_fence(
    fence_items: Sequence[MissionItem],
    home: GeoPoint | None = None,
    limits: FenceLimits | Mapping[str, float] | None = None,
    margin_m: float = 0.0,
) -> FenceWorld:
    """The service's fence rules on `fence_items` without a vehicle: `fence_to_world`, or `FenceError`.

    Without `home` the first item's position is the local origin (the rules
    do not depend on it: it only fixes the metres the geometry is checked in).
    """
    if home is None:
        first = next(
            (
                it
                for it in fence_items
                if math.isfinite(it.lat_deg)
                and math.isfinite(it.lon_deg)
                and abs(it.lat_deg) <= 90.0
                and abs(it.lon_deg) <= 180.0
            ),
            None,
        )
        home = GeoPoint(first.lat_deg, first.lon_deg, 0.0) if first is not None else GeoPoint(0.0, 0.0, 0.0)
    return fence_to_world(fence_items, home, limits, margin_m)
