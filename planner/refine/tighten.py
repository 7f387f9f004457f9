"""Tightening a shortcut path: slide vertices towards their optimum while the collision world agrees.

The sub-goal search returns vertices from finite sets (edge points on a 1/16
grid, points of polygons circumscribing curved solids), which keeps its
closed set working but leaves a little length on the table. Each pass here
moves every interior vertex v (neighbours a, c) to a shorter position, in
this order, each move accepted only when `world.segment_free` accepts both
a -> v' and v' -> c (the clearance is the world's):

1. along the lines `lines_for(v)` names (an obstacle edge the vertex sits
   on, e.g. Theorem 4.1's edge of a box): to the point of the line minimising
   |a v'| + |v' c|;
2. towards the chord a-c (the foot of v on it);
3. vertically (3D): to the height minimising |a v'| + |v' c|;
4. corner cutting, for vertices not on a line: v is replaced by two points
   on a-v and v-c when the segment between them is free (the polyline then
   hugs a curved surface more closely).

|a v'| + |v' c| is convex along any line and each target is its minimum on
that line, so every point between v and the target is no longer than v: the
largest feasible fraction of the move is found by bisection. Passes repeat
until the gain is negligible.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from planner.subgoal.helpers3d import best_on_segment, edge_lines

Array = np.ndarray
LinesFn = Callable[[Array], "Sequence[tuple[Array, Array]]"]

_BISECT = 6  # fraction of a move to 1/64
_CUT_BISECT = 5


def _norm(p: Array) -> float:
    return math.sqrt(float(p @ p))


def _slide(world, a: Array, v: Array, target: Array, c: Array) -> Array | None:
    """The point farthest towards `target` on v -> target with a -> p and p -> c free, else None."""
    if _norm(target - v) < 1e-9:
        return None
    if world.segment_free(a, target) and world.segment_free(target, c):
        return target
    lo, hi = 0.0, 1.0
    for _ in range(_BISECT):
        mid = 0.5 * (lo + hi)
        p = v + mid * (target - v)
        if world.segment_free(a, p) and world.segment_free(p, c):
            lo = mid
        else:
            hi = mid
    return None if lo <= 0.0 else v + lo * (target - v)


def _cut(world, a: Array, v: Array, c: Array) -> tuple[Array, Array] | None:
    """Two points on a-v and v-c, as far from v as bisection finds, whose joining segment is free."""
    la, lc = _norm(a - v), _norm(c - v)
    reach = 0.5 * min(la, lc)
    if reach < 1e-9:
        return None
    ua, uc = (a - v) / la, (c - v) / lc
    lo, hi = 0.0, 1.0
    for _ in range(_CUT_BISECT):
        mid = 0.5 * (lo + hi)
        if world.segment_free(v + mid * reach * ua, v + mid * reach * uc):
            lo = mid
        else:
            hi = mid
    if lo <= 0.0:
        return None
    return v + lo * reach * ua, v + lo * reach * uc


def _length(pts: list[Array]) -> float:
    return sum(_norm(q - p) for p, q in zip(pts, pts[1:]))


def tighten(
    world,
    path: Array,
    lines_for: LinesFn | None = None,
    passes: int = 4,
    cut: Callable[[Array], bool] | bool = True,
    max_vertices: int = 64,
    rel_tol: float = 1e-6,
) -> Array:
    """`path` with its interior vertices slid to shorter positions the world still accepts."""
    pts = [np.asarray(p, float) for p in path]
    if len(pts) < 3:
        return np.array(pts)
    dim = len(pts[0])
    for _ in range(passes):
        before = _length(pts)
        i = 1
        while i + 1 < len(pts):
            a, c = pts[i - 1], pts[i + 1]
            v = pts[i]
            lines = list(lines_for(v)) if lines_for is not None else []
            for e0, e1 in lines:
                q = _slide(world, a, v, best_on_segment(e0, e1, a, c), c)
                if q is not None:
                    v = q
            d = c - a
            L2 = float(d @ d)
            foot = a + (min(1.0, max(0.0, float((v - a) @ d) / L2)) if L2 > 1e-24 else 0.0) * d
            q = _slide(world, a, v, foot, c)
            if q is not None:
                v = q
            if dim == 3 and not lines:
                up = np.array([0.0, 0.0, 1.0])
                q = _slide(world, a, v, best_on_segment(v - 1e3 * up, v + 1e3 * up, a, c), c)
                if q is not None:
                    v = q
            pts[i] = v
            cut_here = cut(v) if callable(cut) else cut
            if cut_here and not lines and len(pts) < max_vertices and _norm(v - foot) > 1e-6:
                pair = _cut(world, a, v, c)
                if pair is not None:
                    pts[i : i + 1] = [pair[0], pair[1]]
                    i += 1
            i += 1
        # Drop vertices a slide put on a straight line (or that now see past each other).
        pts = _drop_collinear(world, pts)
        if before - _length(pts) <= rel_tol * before:
            break
    return np.array(pts)


def _drop_collinear(world, pts: list[Array], tol: float = 1e-9) -> list[Array]:
    out = [pts[0]]
    for k in range(1, len(pts) - 1):
        a, v, c = out[-1], pts[k], pts[k + 1]
        if _norm(v - a) < 1e-9 or (
            abs(_norm(v - a) + _norm(c - v) - _norm(c - a)) < tol and world.segment_free(a, c)
        ):
            continue
        out.append(v)
    out.append(pts[-1])
    return out


class _Padded:
    """The world's segment check with the clearance raised a little (below the sub-goals' margin).

    Tightened vertices end up touching the clearance surface, where fcl's
    GJK answers for curved shapes are not consistent to 1e-7; checking with
    half the search's epsilon extra keeps the certification's answer clear.
    """

    def __init__(self, world, clearance: float):
        self.world = world
        self.clearance = clearance

    def segment_free(self, a, b) -> bool:
        return self.world.segment_free(a, b, self.clearance)


def tighten_path(world, path: Array, margin: float) -> Array:
    """`tighten` with the edges of the 3D extruded obstacles as slide lines; 2D paths are returned as they are.

    In 2D the hull sub-goals are already within 0.33 % of the arcs, and corner
    cutting round 32-vertex hulls cost 20-100 ms per plan on the circle scenes
    for a 0.0003 gain, so it is not run there.
    """
    if world.dim != 3:
        return np.asarray(path, float)

    lines_for = edge_lines(world.obstacles, margin)
    padded = _Padded(world, world.clearance + 0.5 * max(margin - world.clearance, 0.0))
    return tighten(padded, path, lines_for=lines_for, cut=_near_curved(world.obstacles, margin))


_CURVED = ("Circle", "Ellipse", "Sphere", "Ellipsoid", "Cylinder", "Cone")


def _near_curved(obstacles, margin: float) -> Callable[[Array], bool]:
    """Corner cutting only where a vertex wraps a curved solid: on a polygon's corner it only adds kinks."""
    curved = [o for o in obstacles if type(o).__name__ in _CURVED]
    if not curved:
        return lambda v: False
    boxes = [o.aabb() for o in curved]
    lo = np.array([b[0] for b in boxes], float)
    hi = np.array([b[1] for b in boxes], float)
    pad = (margin + 0.1 * (hi - lo).max(axis=1))[:, None]
    lo, hi = lo - pad, hi + pad

    def near(v: Array) -> bool:
        p = np.asarray(v, float)
        idx = np.flatnonzero(np.all((lo <= p) & (p <= hi), axis=1))
        for k in idx.tolist():
            if float(curved[k].signed_distance(p[None, :])[0]) < pad[k, 0]:
                return True
        return False

    return near
