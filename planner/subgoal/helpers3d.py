"""Float helpers shared by the 3D sub-goal rules, the taut pull and the tightening.

The grown footprint of a box or prism (`grow_polygon`, `extruded_frame`), the
best point on an edge or segment for |S p| + |p F| (`best_on_edge`,
`best_on_segment`), circle clearance of a segment, polyline lengths, and the
grown edges the tightening slides vertices along (`edge_lines`).
"""

from __future__ import annotations

import math

import numpy as np

from planner.memo import memo
from planner.shapes import Box, Prism

Array = np.ndarray
GROW_PAD = 1.0 + 1e-6  # relative extra growth so points sit strictly outside
EPS = 1e-9


# ---------------------------------------------------------------- small geometry


def grow_polygon(vertices_ccw: Array, margin: float) -> Array:
    """The convex CCW polygon with every edge moved out by `margin` (mitred corners)."""
    if margin <= 0:
        return np.array(vertices_ccw, float)
    v = np.asarray(vertices_ccw, float).tolist()  # plain floats: footprints have a handful of vertices
    m = len(v)
    normals = []
    for i in range(m):
        (x0, y0), (x1, y1) = v[i], v[(i + 1) % m]
        ex, ey = x1 - x0, y1 - y0
        length = math.hypot(ex, ey)
        normals.append((ey / length, -ex / length))
    out = []
    for i in range(m):
        (nx, ny), (px, py) = normals[i], normals[i - 1]  # the edges leaving and ending at vertex i
        k = max(1.0 + nx * px + ny * py, 1e-9)
        out.append((v[i][0] + margin * (nx + px) / k, v[i][1] + margin * (ny + py) / k))
    return np.array(out)


def best_on_segment(a: Array, b: Array, s: Array, f: Array) -> Array:
    """The point of segment a-b minimising |s p| + |p f| (Theorem 4.1's foot point, optimised); arrays.

    See `best_on_edge`, which does the arithmetic.
    """
    return np.array(best_on_edge(*(tuple(float(x) for x in p) for p in (a, b, s, f))))


# ---------------------------------------------------------------- boxes and prisms


@memo(4096)
def extruded_frame(obstacle, margin: float) -> tuple[Array, float, float, Array]:
    """The grown footprint, heights, and the half-grown footprint silhouettes are taken from (cached)."""
    poly = grow_polygon(obstacle.footprint, margin * GROW_PAD)
    zlo, zhi = obstacle.z_range
    core = grow_polygon(obstacle.footprint, 0.5 * margin) if margin > 0 else obstacle.footprint
    return poly, zlo - margin * GROW_PAD, zhi + margin * GROW_PAD, core


def best_on_edge(a: tuple, b: tuple, s: tuple, f: tuple) -> tuple[float, float, float]:
    """The point of segment a-b minimising |s p| + |p f|, in plain floats (the search's hot path).

    Unfolding the two triangles about the line puts the optimum where the
    parameter divides the projections of s and f in the ratio of their
    distances to the line; the sum is convex along the line, so clamping to
    the segment is exact (Theorem 4.1's foot point taken to its optimum).
    """
    dx, dy, dz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    L2 = dx * dx + dy * dy + dz * dz
    if L2 < 1e-24:
        return a

    def foot(p):
        wx, wy, wz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
        t = (wx * dx + wy * dy + wz * dz) / L2
        return t, math.sqrt(max(0.0, (wx - t * dx) ** 2 + (wy - t * dy) ** 2 + (wz - t * dz) ** 2))

    ts, ds = foot(s)
    tf, df = foot(f)
    t = ts + (tf - ts) * ds / (ds + df) if ds + df > 1e-12 else 0.5 * (ts + tf)
    t = min(1.0, max(0.0, t))
    return a[0] + t * dx, a[1] + t * dy, a[2] + t * dz


def clears_circle(ax: float, ay: float, bx: float, by: float, r: float) -> bool:
    """Segment a-b stays outside the circle |x| < r (centre at the origin)."""
    dx, dy = bx - ax, by - ay
    dd = dx * dx + dy * dy
    t = 0.0 if dd < 1e-18 else min(1.0, max(0.0, -(ax * dx + ay * dy) / dd))
    x, y = ax + t * dx, ay + t * dy
    return x * x + y * y >= (r * (1 - 1e-9)) ** 2


def cumulative_lengths(pts: list[tuple[float, float]]) -> list[float]:
    """Cumulative length along a 2D polyline, starting at 0."""
    out = [0.0]
    for (ax, ay), (bx, by) in zip(pts, pts[1:]):
        out.append(out[-1] + math.hypot(bx - ax, by - ay))
    return out


# ---------------------------------------------------------------- edges for tightening


def edge_lines(obstacles, margin: float, tol: float | None = None):
    """`lines_for(v)` for `planner.refine.tighten`: the grown edges of boxes and prisms that v lies on.

    The edges are those the sub-goals are placed on (`extruded_frame`): the
    verticals, the top and the bottom edges of the footprint grown by
    `margin` with mitred corners. A vertex within `tol` of an edge may slide
    along it (Theorem 4.1's optimum with its final neighbours).
    """
    e0, e1 = [], []
    for o in obstacles:
        if not isinstance(o, (Box, Prism)):
            continue
        poly, zlo, zhi, _ = extruded_frame(o, margin)
        n = len(poly)
        for i in range(n):
            j = (i + 1) % n
            e0 += [[*poly[i], zlo], [*poly[i], zhi], [*poly[i], zlo]]
            e1 += [[*poly[i], zhi], [*poly[j], zhi], [*poly[j], zlo]]
    if not e0:
        return lambda v: ()
    A = np.array(e0, float)
    D = np.array(e1, float) - A
    L2 = np.maximum(np.einsum("ij,ij->i", D, D), 1e-24)
    if tol is None:
        tol = max(1e-6, 1e-3 * margin)

    def lines_for(v: Array):
        t = np.clip(((v[None, :] - A) * D).sum(axis=1) / L2, 0.0, 1.0)
        dist = np.linalg.norm(A + t[:, None] * D - v[None, :], axis=1)
        return [(A[k], A[k] + D[k]) for k in np.flatnonzero(dist < tol)[:2]]

    return lines_for
