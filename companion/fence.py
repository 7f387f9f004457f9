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

from companion.geodesy import GeoPoint, horizontal_to_enu
from companion.mavlink.items import MissionItem

CMD_RETURN = 5000
CMD_POLY_INCL = 5001
CMD_POLY_EXCL = 5002
CMD_CIRCLE_INCL = 5003
CMD_CIRCLE_EXCL = 5004
FENCE_COMMANDS = frozenset({CMD_RETURN, CMD_POLY_INCL, CMD_POLY_EXCL, CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL})

# ArduPilot FENCE_TYPE bits (AC_Fence.h).
FENCE_TYPE_ALT_MAX = 1
FENCE_TYPE_CIRCLE = 2
FENCE_TYPE_POLYGON = 4
FENCE_TYPE_ALT_MIN = 8

DEFAULT_CEILING_M = 1000.0
DEFAULT_FLOOR_M = -100.0
Z_PAD_M = 10.0
INCLUSION_PAD_M = 10.0
OPEN_PAD_M = 500.0
_EPS = 1e-9


class FenceError(ValueError):
    """A fence the planner refuses; the message names the item's seq and the rule."""


# ====================================================================== limits from parameters

@dataclass(frozen=True)
class FenceLimits:
    """Altitude fence, margin and home circle, relative to home (metres)."""

    alt_max_m: float | None = None
    alt_min_m: float | None = None
    margin_m: float = 0.0
    home_radius_m: float | None = None
    sources: tuple[str, ...] = ()

    @classmethod
    def from_params(cls, params: Mapping[str, float]) -> "FenceLimits":
        """From ArduPilot (FENCE_TYPE, FENCE_ALT_MAX/MIN, FENCE_RADIUS, FENCE_MARGIN)
        or PX4 (GF_MAX_VER_DIST, GF_MAX_HOR_DIST; 0 = off) parameters.

        ArduPilot's FENCE_TYPE is a bitmask: 1 max altitude, 2 circle around
        home of FENCE_RADIUS, 4 polygons, 8 min altitude. Fence items are
        always honoured (a stay-out zone drawn by the operator is avoided even
        when FENCE_TYPE does not enforce it).
        """
        src: list[str] = []
        alt_max = alt_min = radius = None
        margin = 0.0
        if "FENCE_TYPE" in params:
            ftype = int(params["FENCE_TYPE"])
            src.append(f"FENCE_TYPE={ftype}")
            if ftype & FENCE_TYPE_ALT_MAX and "FENCE_ALT_MAX" in params:
                alt_max = float(params["FENCE_ALT_MAX"])
                src.append(f"FENCE_ALT_MAX={alt_max:g} m")
            if ftype & FENCE_TYPE_ALT_MIN and "FENCE_ALT_MIN" in params:
                alt_min = float(params["FENCE_ALT_MIN"])
                src.append(f"FENCE_ALT_MIN={alt_min:g} m")
            if ftype & FENCE_TYPE_CIRCLE and "FENCE_RADIUS" in params:
                radius = float(params["FENCE_RADIUS"])
                src.append(f"FENCE_RADIUS={radius:g} m")
        if "FENCE_MARGIN" in params:
            margin = float(params["FENCE_MARGIN"])
            src.append(f"FENCE_MARGIN={margin:g} m")
        if params.get("GF_MAX_VER_DIST", 0) > 0:
            alt_max = float(params["GF_MAX_VER_DIST"])
            src.append(f"GF_MAX_VER_DIST={alt_max:g} m")
        if params.get("GF_MAX_HOR_DIST", 0) > 0:
            radius = float(params["GF_MAX_HOR_DIST"])
            src.append(f"GF_MAX_HOR_DIST={radius:g} m")
        return cls(alt_max, alt_min, margin, radius, tuple(src))


# ====================================================================== zones and world

@dataclass(frozen=True)
class FenceZone:
    """One fence zone in local ENU metres, with the convex pieces that represent it."""

    kind: str  # "polygon" or "circle"
    inclusion: bool
    seqs: tuple[int, ...]
    vertices_m: tuple[tuple[float, float], ...] = ()
    center_m: tuple[float, float] | None = None
    radius_m: float | None = None
    pieces_m: tuple[tuple[tuple[float, float], ...], ...] = ()

    @property
    def first_seq(self) -> int:
        return self.seqs[0]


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

    def scene(self, start: Sequence[float], goal: Sequence[float], r1: float = 0.0, r2: float = 0.0,
              name: str = "geofence") -> dict[str, Any]:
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
            return (f"altitude {p[2]:.1f} m is outside the fence's altitude range "
                    f"[{self.bounds_min[2]:.1f}, {self.bounds_max[2]:.1f}] m (with clearance {c:g} m)")
        for z in self.zones:
            if z.kind == "circle":
                d = math.dist(p[:2], z.center_m) - z.radius_m  # >0 outside
            else:
                d = signed_distance(np.asarray(z.vertices_m), p[:2])
            if z.inclusion and d > -c:
                return f"outside inclusion {z.kind} (seq {z.first_seq}) or within {c:g} m of its edge"
            if not z.inclusion and d < c:
                return f"inside exclusion {z.kind} (seq {z.first_seq}) or within {c:g} m of it"
        return None


# ====================================================================== parsing the items

def _check_position(item: MissionItem) -> None:
    lat, lon = item.lat_deg, item.lon_deg
    if not (math.isfinite(lat) and math.isfinite(lon)):
        raise FenceError(f"fence item seq {item.seq}: latitude/longitude is NaN or infinite")
    if abs(lat) > 90.0 or abs(lon) > 180.0:
        raise FenceError(f"fence item seq {item.seq}: latitude/longitude ({lat}, {lon}) out of range")


def group_zones(items: Sequence[MissionItem]) -> list[tuple[int, list[MissionItem]]]:
    """Split fence items into (command, items) zones by the vertex counts in param1.

    Checks the run rules, positions and radii; geometry rules come later.
    """
    zones: list[tuple[int, list[MissionItem]]] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command not in FENCE_COMMANDS:
            raise FenceError(f"fence item seq {it.seq}: unknown fence command {it.command}")
        _check_position(it)
        if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            count = it.params[0]
            if not (math.isfinite(count) and count == int(count) and count >= 1):
                raise FenceError(f"fence item seq {it.seq}: vertex count {count} is not a positive integer")
            n = int(count)
            run = list(items[i:i + n])
            for k, v in enumerate(run):
                if v.command != it.command or v.params[0] != count:
                    raise FenceError(f"fence item seq {v.seq}: vertex count does not match its run "
                                     f"(zone from seq {it.seq} declares {n} vertices, item {k + 1} of them "
                                     f"has command {v.command} and count {v.params[0]:g})")
                _check_position(v)
            if len(run) < n:
                raise FenceError(f"fence item seq {it.seq}: vertex count does not match its run "
                                 f"(declares {n} vertices, only {len(run)} follow)")
            if n < 3:
                raise FenceError(f"fence item seq {it.seq}: polygon has fewer than 3 vertices ({n})")
            zones.append((it.command, run))
            i += n
            continue
        if it.command in (CMD_CIRCLE_INCL, CMD_CIRCLE_EXCL):
            r = it.params[0]
            if not (math.isfinite(r) and r > 0):
                raise FenceError(f"fence item seq {it.seq}: circle radius {r} must be positive")
        zones.append((it.command, [it]))
        i += 1
    return zones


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
        raise FenceError(f"altitude fence: ceiling {ceiling:g} m and floor {floor:g} m leave no room "
                         f"for the clearance {clearance:g} m")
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
        if command == CMD_RETURN:
            x, y = enu[id(run[0])]
            return_point = (x, y, float(run[0].alt_m))
            continue
        if command in (CMD_POLY_INCL, CMD_POLY_EXCL):
            verts, seqs = _dedupe(np.array([enu[id(it)] for it in run]), seqs)
            check_simple(verts, seqs)
            if command == CMD_POLY_EXCL:
                pieces = convex_decompose(verts)
                zones.append(FenceZone("polygon", False, seqs, _tup(verts), pieces_m=tuple(map(_tup, pieces))))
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
            obstacles.append({"type": "cylinder", "base": [center[0], center[1], z_lo], "radius": radius,
                              "height": z_hi - z_lo})
        else:
            box, pieces, ngon = _circle_inclusion(center, radius, circle_sagitta_m)
            inclusion_boxes.append(box)
            zones.append(FenceZone("circle", True, seqs, _tup(ngon), center, radius, tuple(map(_tup, pieces))))
            obstacles += [_prism(p, z_lo, z_hi) for p in pieces]

    if limits.home_radius_m is not None:
        if not limits.home_radius_m > 0:
            raise FenceError(f"circle fence around home: radius {limits.home_radius_m} must be positive")
        box, pieces, ngon = _circle_inclusion((0.0, 0.0), limits.home_radius_m, circle_sagitta_m)
        inclusion_boxes.append(box)
        zones.append(FenceZone("circle", True, (-1,), _tup(ngon), (0.0, 0.0), limits.home_radius_m,
                               tuple(map(_tup, pieces))))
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
                xy += [(z.center_m[0] - z.radius_m, z.center_m[1] - z.radius_m),
                       (z.center_m[0] + z.radius_m, z.center_m[1] + z.radius_m)]
        a = np.array(xy)
        xmin, ymin = a.min(axis=0) - OPEN_PAD_M
        xmax, ymax = a.max(axis=0) + OPEN_PAD_M
    if inclusion_boxes:  # pieces wholly outside the bounds cannot meet a path: leave them out
        obstacles = [o for o in obstacles if _overlaps(o, xmin - clearance, ymin - clearance,
                                                       xmax + clearance, ymax + clearance)]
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


def circle_sides(radius_m: float, sagitta_m: float = 0.5) -> int:
    """Smallest multiple of 4 (16..256) whose inscribed N-gon is within sagitta_m of the circle."""
    n = 16
    while n < 256 and radius_m * (1.0 - math.cos(math.pi / n)) > sagitta_m:
        n += 4
    return n


def inscribed_polygon(center: tuple[float, float], radius_m: float, n: int) -> np.ndarray:
    """Regular n-gon with its vertices on the circle (CCW, a vertex due east)."""
    t = 2.0 * np.pi * np.arange(n) / n
    return np.column_stack([center[0] + radius_m * np.cos(t), center[1] + radius_m * np.sin(t)])


# ====================================================================== polygon geometry

def signed_area(verts: np.ndarray) -> float:
    """Shoelace area: positive for counter-clockwise vertices."""
    x, y = verts[:, 0], verts[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (b[..., 0] - o[..., 0])


def _scale(verts: np.ndarray) -> float:
    return max(1.0, float(np.abs(verts).max()))


def check_simple(verts: np.ndarray, seqs: Sequence[int]) -> None:
    """Raise FenceError unless the polygon is simple (no repeated vertex, no crossing or touching edges)."""
    n = len(verts)
    tol = 1e-9 * _scale(verts) ** 2
    a, b = verts, np.roll(verts, -1, axis=0)
    for i in range(n):
        for j in range(i + 1, n):
            if np.allclose(verts[i], verts[j], atol=1e-6):
                raise FenceError(f"fence item seq {seqs[j]}: polygon (from seq {seqs[0]}) repeats the vertex "
                                 f"of seq {seqs[i]}")
    # Orientation of every edge pair, vectorised.
    A, B = a[:, None, :], b[:, None, :]
    C, D = a[None, :, :], b[None, :, :]
    d1 = _cross(A, B, C)
    d2 = _cross(A, B, D)
    d3 = _cross(C, D, A)
    d4 = _cross(C, D, B)
    proper = (((d1 > tol) & (d2 < -tol)) | ((d1 < -tol) & (d2 > tol))) & \
             (((d3 > tol) & (d4 < -tol)) | ((d3 < -tol) & (d4 > tol)))
    idx = np.arange(n)
    gap = (idx[None, :] - idx[:, None]) % n
    nonadjacent = (gap > 1) & (gap < n - 1)
    bad = proper & nonadjacent
    # Touching: a vertex lying on a non-adjacent edge (or on a collinear adjacent edge that folds back).
    for i in range(n):
        for j in range(n):
            if j == i or j == (i + 1) % n:
                continue
            p = verts[j]
            if abs(_cross(a[i], b[i], p)) <= tol and _on_segment(a[i], b[i], p):
                bad[i, (j - 1) % n] = True
    if bad.any():
        i, j = map(int, np.argwhere(bad)[0])
        raise FenceError(f"fence item seq {seqs[i]}: polygon (from seq {seqs[0]}) is self-intersecting: "
                         f"edge seq {seqs[i]}-{seqs[(i + 1) % n]} meets edge seq {seqs[j]}-{seqs[(j + 1) % n]}")
    if abs(signed_area(verts)) <= tol:
        raise FenceError(f"fence item seq {seqs[0]}: polygon has zero area")


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> bool:
    return (min(a[0], b[0]) - 1e-9 <= p[0] <= max(a[0], b[0]) + 1e-9 and
            min(a[1], b[1]) - 1e-9 <= p[1] <= max(a[1], b[1]) + 1e-9)


def _drop_collinear(verts: np.ndarray) -> np.ndarray:
    """Remove vertices on the straight line through their neighbours (keeps the same region)."""
    v = np.asarray(verts, dtype=float)
    tol = 1e-12 * _scale(v) ** 2
    changed = True
    while changed and len(v) > 3:
        changed = False
        c = _cross(np.roll(v, 1, axis=0), v, np.roll(v, -1, axis=0))
        keep = np.abs(c) > tol
        if not keep.all():
            first = int(np.argmin(keep))  # drop one at a time: neighbours change
            v = np.delete(v, first, axis=0)
            changed = True
    return v


def is_convex(verts: np.ndarray) -> bool:
    """True when every turn of the (CCW or CW) polygon has the same sign, collinear allowed."""
    v = np.asarray(verts, dtype=float)
    c = _cross(np.roll(v, 1, axis=0), v, np.roll(v, -1, axis=0))
    tol = 1e-9 * _scale(v) ** 2
    return bool((c >= -tol).all() or (c <= tol).all())


def triangulate(verts: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clipping triangulation of a simple CCW polygon: index triples, CCW."""
    n = len(verts)
    idx = list(range(n))
    tol = 1e-12 * _scale(verts) ** 2
    tris: list[tuple[int, int, int]] = []
    guard = 0
    while len(idx) > 3:
        m = len(idx)
        ear_found = False
        for k in range(m):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % m]
            a, b, c = verts[i0], verts[i1], verts[i2]
            if _cross(a, b, c) <= tol:
                continue  # reflex or flat corner: not an ear
            others = np.array([verts[j] for j in idx if j not in (i0, i1, i2)])
            if len(others):
                inside = ((_cross(a, b, others) >= -tol) & (_cross(b, c, others) >= -tol)
                          & (_cross(c, a, others) >= -tol))
                if inside.any():
                    continue
            tris.append((i0, i1, i2))
            idx.pop(k)
            ear_found = True
            break
        if not ear_found:
            # Only flat corners are left on some chain: clip a zero-area one to make progress.
            guard += 1
            if guard > n:
                raise FenceError("polygon could not be triangulated (degenerate geometry)")
            for k in range(len(idx)):
                i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % len(idx)]
                if abs(_cross(verts[i0], verts[i1], verts[i2])) <= tol:
                    idx.pop(k)
                    break
            else:
                raise FenceError("polygon could not be triangulated (no ear found)")
    if len(idx) == 3 and _cross(verts[idx[0]], verts[idx[1]], verts[idx[2]]) > tol:
        tris.append((idx[0], idx[1], idx[2]))
    return tris


def convex_decompose(verts: np.ndarray) -> list[np.ndarray]:
    """Convex pieces (CCW vertex arrays) whose union is the simple polygon `verts`.

    Ear clipping, then Hertel-Mehlhorn: remove a diagonal whenever the two
    pieces it separates form a convex polygon. At most 4x the minimum number
    of pieces; a convex input comes back as one piece.
    """
    v = np.asarray(verts, dtype=float)
    if signed_area(v) < 0:
        v = v[::-1]
    v = _drop_collinear(v)
    if is_convex(v):
        return [v]
    pieces: list[list[int]] = [list(t) for t in triangulate(v)]
    merged = True
    while merged:
        merged = False
        edge_owner: dict[tuple[int, int], int] = {}
        for pi, piece in enumerate(pieces):
            for k in range(len(piece)):
                edge_owner[(piece[k], piece[(k + 1) % len(piece)])] = pi
        for (a, b), pa in edge_owner.items():
            pb = edge_owner.get((b, a))
            if pb is None or pb == pa:
                continue
            cand = _merge(pieces[pa], pieces[pb], a, b)
            if is_convex(v[cand]):
                pieces[pa] = cand
                pieces.pop(pb)
                merged = True
                break
    return [_drop_collinear(v[p]) for p in pieces]


def _merge(p: list[int], q: list[int], a: int, b: int) -> list[int]:
    """Join piece p (with edge a->b) and piece q (with edge b->a) across that edge."""
    k = p.index(b)
    p_from_b = p[k:] + p[:k]  # b ... a
    k = q.index(a)
    q_from_a = q[k:] + q[:k]  # a ... b
    return p_from_b[:-1] + q_from_a[:-1]


def inclusion_pieces(verts: np.ndarray, pad_m: float) -> tuple[tuple[float, float, float, float], list[np.ndarray]]:
    """Convex pieces covering (polygon's bbox padded by pad_m) minus the polygon.

    Returns (xmin, ymin, xmax, ymax) of the padded box and the pieces: the
    pockets between the polygon and its bounding box, each split into convex
    pieces, plus four pad rectangles that reach 1 m past the padded box.
    """
    v = np.asarray(verts, dtype=float)
    if signed_area(v) < 0:
        v = v[::-1]
    v = _drop_collinear(v)
    (x0, y0), (x1, y1) = v.min(axis=0), v.max(axis=0)
    pieces: list[np.ndarray] = []
    for pocket in _pockets(v, x0, y0, x1, y1):
        pieces += convex_decompose(pocket)
    X0, Y0, X1, Y1 = x0 - pad_m, y0 - pad_m, x1 + pad_m, y1 + pad_m
    o = 1.0
    pieces += [
        np.array([[X0 - o, Y0 - o], [X1 + o, Y0 - o], [X1 + o, y0], [X0 - o, y0]]),  # south
        np.array([[X0 - o, y1], [X1 + o, y1], [X1 + o, Y1 + o], [X0 - o, Y1 + o]]),  # north
        np.array([[X0 - o, y0], [x0, y0], [x0, y1], [X0 - o, y1]]),  # west
        np.array([[x1, y0], [X1 + o, y0], [X1 + o, y1], [x1, y1]]),  # east
    ]
    return (X0, Y0, X1, Y1), pieces


def _pockets(v: np.ndarray, x0: float, y0: float, x1: float, y1: float) -> list[np.ndarray]:
    """The simple polygons between a CCW polygon and its bounding box [x0,x1]x[y0,y1].

    Between two consecutive polygon vertices on the box's boundary a and b,
    the pocket is the chain a..b closed by the box boundary from b back to a
    clockwise (the pocket lies to the right of the CCW chain).
    """
    w, h = x1 - x0, y1 - y0
    perim = 2 * (w + h)

    def s_of(p: np.ndarray) -> float | None:  # CCW perimeter coordinate from (x0, y0)
        x, y = p
        if y == y0:
            return x - x0
        if x == x1:
            return w + (y - y0)
        if y == y1:
            return w + h + (x1 - x)
        if x == x0:
            return (2 * w + h + (y1 - y)) % perim
        return None

    corners = [(0.0, (x0, y0)), (w, (x1, y0)), (w + h, (x1, y1)), (2 * w + h, (x0, y1))]
    on = [k for k in range(len(v)) if s_of(v[k]) is not None]
    out = []
    n = len(v)
    for t in range(len(on)):
        ia, ib = on[t], on[(t + 1) % len(on)]
        chain = [v[(ia + k) % n] for k in range(((ib - ia) % n) + 1)] if ib != ia else None
        if chain is None:
            continue
        sa, sb = s_of(v[ia]), s_of(v[ib])
        # Walk clockwise from b to a: perimeter coordinate decreasing from sb to sa.
        span = (sb - sa) % perim
        between = sorted(((sb - sc) % perim, c) for sc, c in corners if 0 < (sb - sc) % perim < span)
        ring = np.array(chain + [np.array(c) for _, c in between])
        if len(ring) >= 3 and abs(signed_area(ring)) > 1e-9 * _scale(ring) ** 2:
            out.append(ring[::-1])  # the ring runs clockwise; give it CCW
    return out


def signed_distance(verts: np.ndarray, p: np.ndarray) -> float:
    """Distance from p to the polygon's boundary: negative inside, positive outside."""
    a, b = verts, np.roll(verts, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    d = float(np.min(np.hypot(*(a + t[:, None] * ab - p).T)))
    return -d if point_in_polygon(verts, p) else d


def point_in_polygon(verts: np.ndarray, p: np.ndarray) -> bool:
    """Even-odd rule (the boundary counts as either side)."""
    x, y = float(p[0]), float(p[1])
    a, b = verts, np.roll(verts, -1, axis=0)
    cond = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return bool(np.count_nonzero(cond & (x < xs)) % 2)
