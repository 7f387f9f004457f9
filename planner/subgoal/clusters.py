"""Overlapping obstacles as one convex obstacle, for the paper's greedy walk (`--method paper`).

The paper's rules (Algorithm 3.1, Theorems 3.1/3.2, Sec. 3.2, Algorithm 4.1)
take a sub-goal on the blocking obstacle's boundary, free space as long as
obstacles are separate. Where obstacles overlap, a vertex or a foot point of
one may lie inside another, and the walk has no way on. The paper describes
every obstacle as a convex polyhedron (Sec. 2.1), and its Fig. 11 scene has
overlapping obstacles; where the walk meets such a sub-goal, the obstacles
concerned are described so: one convex obstacle, the hull of the group (a
polygon in 2D; in 3D a prism, the hull of the footprints between the lowest
and the highest point). The hull holds every member, so a path that keeps
out of it keeps out of the members. This is the `paper` method's one
departure from the paper.

Two obstacles meet when their footprints (curves by circumscribed polygons)
meet and, in 3D, their height ranges meet: conservative for curved solids.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from planner.geometry.kernels import rotation_2d
from planner.shapes import Circle, Ellipse, Ellipsoid, Extruded3D, Obstacle, Polygon, Prism, Sphere, Upright
from planner.subgoal.rules2d import hull as hull_2d

Array = np.ndarray

CURVE_SIDES = 32  # sides of the polygon circumscribing a curved footprint


def _ring(center, a: float, b: float, yaw_rad: float = 0.0) -> Array:
    """CCW polygon circumscribing the ellipse (a, b) turned by yaw about `center` (a circle when a == b)."""
    t = 2 * math.pi * np.arange(CURVE_SIDES) / CURVE_SIDES
    grow = 1.0 / math.cos(math.pi / CURVE_SIDES)
    local = np.column_stack([a * grow * np.cos(t), b * grow * np.sin(t)])
    return local @ rotation_2d(yaw_rad).T + np.asarray(center[:2], float)


def footprint(obstacle) -> Array:
    """A CCW convex polygon holding the obstacle's projection on the ground plane (2D: the obstacle)."""
    if isinstance(obstacle, Extruded3D):
        return np.asarray(obstacle.footprint, float)
    if isinstance(obstacle, Upright):
        return _ring(obstacle.base, obstacle.radius, obstacle.radius)
    if isinstance(obstacle, Sphere):
        return _ring(obstacle.center, obstacle.radius, obstacle.radius)
    if isinstance(obstacle, Ellipsoid):
        return _ring(obstacle.center, obstacle.axes[0], obstacle.axes[1], math.radians(obstacle.yaw))
    if isinstance(obstacle, Circle | Ellipse):
        return hull_2d(obstacle, 0.0, CURVE_SIDES)
    return np.asarray(obstacle.vertices, float)


def convex_hull(points: Array) -> Array:
    """CCW convex hull of 2D points (Andrew's monotone chain), collinear points dropped."""
    pts = sorted(set(map(tuple, np.asarray(points, float).tolist())))
    if len(pts) < 3:
        return np.asarray(pts, float)

    def half(seq):
        out: list = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    return np.asarray(half(pts) + half(pts[::-1]), float)


def _cross(o, a, b) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def polygons_meet(p: Array, q: Array, gap: float = 0.0) -> bool:
    """Convex polygons within `gap` of each other along every edge normal (separating axis test)."""
    for poly in (p, q):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([edges[:, 1], -edges[:, 0]])
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        sp, sq = p @ normals.T, q @ normals.T
        if np.any(sp.min(axis=0) > sq.max(axis=0) + gap) or np.any(sq.min(axis=0) > sp.max(axis=0) + gap):
            return False
    return True


def _z_range(obstacle) -> tuple[float, float]:
    lo, hi = obstacle.aabb()
    return float(lo[2]), float(hi[2])


def _meet(a, b, fa: Array, fb: Array, gap: float) -> bool:
    if a.dim == 3:
        (alo, ahi), (blo, bhi) = _z_range(a), _z_range(b)
        if alo > bhi + gap or blo > ahi + gap:
            return False
    return polygons_meet(fa, fb, gap)


def group_hull(members: Sequence[Obstacle]) -> Obstacle:
    """The convex obstacle holding every member: a Polygon in 2D, a Prism in 3D."""
    ring = convex_hull(np.vstack([footprint(o) for o in members]))
    points = tuple((float(x), float(y)) for x, y in ring)
    if members[0].dim == 2:
        return Polygon(points=points)
    zs = [_z_range(o) for o in members]
    return Prism(points=points, z=(min(z[0] for z in zs), max(z[1] for z in zs)))


def grow_cluster(
    obstacles: Sequence[Obstacle], seed: Sequence[int], keep_out: Sequence[Array], gap: float = 0.0
) -> tuple[list[int], Obstacle] | None:
    """The obstacles round `seed` that must be one, and their hull; None when the hull would hold a point of
    `keep_out` (the start, the goal) within `gap`.

    The hull of the seed takes in every obstacle it meets (within `gap`),
    and again, until it meets no other: what is left outside is separate
    from it, as the paper's obstacles are.
    """
    feet = [footprint(o) for o in obstacles]
    lo = np.array([f.min(axis=0) for f in feet])
    hi = np.array([f.max(axis=0) for f in feet])
    members = sorted(set(seed))
    while True:
        shape = group_hull([obstacles[i] for i in members])
        if any(shape.contains(p, gap) for p in keep_out):
            return None
        ring = footprint(shape)
        near = np.all(lo <= ring.max(axis=0) + gap, axis=1) & np.all(hi >= ring.min(axis=0) - gap, axis=1)
        near[members] = False
        more = [j for j in map(int, np.nonzero(near)[0]) if _meet(shape, obstacles[j], ring, feet[j], gap)]
        if not more:
            return members, shape
        members = sorted(members + more)
