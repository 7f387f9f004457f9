"""Sub-goal rules for the 2D shapes (paper Sec. 3.1 and 3.2), registered on import.

Every shape is handled through a *hull*: a convex CCW polygon circumscribing
the obstacle grown by the margin, built from the shape's support function
h(n) = max_{x in O} n.x + margin at a set of outward normals: its vertices are
the intersections of consecutive support lines, so every hull edge lies
outside the grown obstacle and a path along the hull keeps the clearance.
Polygons use their edge normals (plus a few extra normals at sharp corners,
where the mitre would reach far out); circles and ellipses use evenly spaced
normals, so hull vertices hug the curve and a long arc gets many sub-goals.

Search candidates (`candidates`) are the two ways around the hull: from the
tangent vertex seen from s, along the hull, to the vertex where f comes into
view. Each is returned as a chain (k, 2) of hull vertices; its last point is
the sub-goal. The paper's greedy rules (`paper_*`) use the mitred offset
polygon (the obstacle's own vertices pushed out by the margin), as the paper
reasons on vertices.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.geometry.clip import clip_segment
from planner.memo import memo
from planner.shapes import Circle, Ellipse, Polygon, Rectangle
from planner.subgoal.registry import register

Array = np.ndarray

CURVE_NORMALS = 32  # hull vertices around a circle or ellipse (search): arc detour < 0.33 %
PAPER_CURVE_NORMALS = 128  # finer hull for the paper's tangent lines
MAX_CORNER_TURN = math.pi / 4  # polygon corners turning more than this get extra normals


# ---------------------------------------------------------------- hulls


def _support(obstacle, normals: Array) -> Array:
    """h(n) of the obstacle (without margin) for unit normals (k, 2)."""
    if isinstance(obstacle, Circle):
        return normals @ np.asarray(obstacle.center, float) + obstacle.radius
    if isinstance(obstacle, Ellipse):
        local = normals @ obstacle.rotation  # normals in the ellipse frame
        a, b = obstacle.axes
        return normals @ np.asarray(obstacle.center, float) + np.hypot(a * local[:, 0], b * local[:, 1])
    return (normals @ obstacle.vertices.T).max(axis=1)


def _after(a: Array) -> Array:
    """`a` shifted by one row, row i holding a[i + 1] (np.roll(a, -1, axis=0) without its per-call cost)."""
    return np.concatenate((a[1:], a[:1]))


def _before(a: Array) -> Array:
    """`a` shifted by one row, row i holding a[i - 1] (np.roll(a, 1, axis=0))."""
    return np.concatenate((a[-1:], a[:-1]))


def _polygon_normals(vertices: Array, split_corners: bool) -> Array:
    e = _after(vertices) - vertices
    ang = np.arctan2(-e[:, 0], e[:, 1]).tolist()  # outward normal angle of each edge (CCW polygon)
    out = []
    for i, a in enumerate(ang):
        out.append(a)
        if split_corners:
            turn = (ang[(i + 1) % len(ang)] - a) % (2 * math.pi)
            pieces = int(math.ceil(turn / MAX_CORNER_TURN - 1e-9))
            out.extend(a + turn * k / pieces for k in range(1, pieces))
    angles = np.asarray(out)
    normals = np.empty((len(out), 2))
    normals[:, 0], normals[:, 1] = np.cos(angles), np.sin(angles)
    return normals


def _hull_from_support(normals: Array, h: Array) -> Array:
    """Vertices where consecutive support lines n_i . x = h_i meet (CCW normals)."""
    n1, n2 = normals, _after(normals)
    h1, h2 = h, _after(h)
    det = n1[:, 0] * n2[:, 1] - n1[:, 1] * n2[:, 0]
    x = (h1 * n2[:, 1] - h2 * n1[:, 1]) / det
    y = (n1[:, 0] * h2 - n2[:, 0] * h1) / det
    return np.column_stack([x, y])


@memo(64)
def _unit_circle_hull(curve_normals: int) -> Array:
    """Vertices of the unit circle's circumscribed polygon for `curve_normals` support lines from angle 0."""
    ang = 2 * math.pi * np.arange(curve_normals) / curve_normals
    normals = np.column_stack([np.cos(ang), np.sin(ang)])
    return _hull_from_support(normals, np.ones(curve_normals))


@memo(65536)
def _hull_cached(obstacle, margin: float, curve_normals: int, split_corners: bool) -> Array:
    if isinstance(obstacle, Circle):  # the unit hull scaled and moved: the same vertices, without the solve
        hull = _unit_circle_hull(curve_normals) * (obstacle.radius + margin) + np.asarray(
            obstacle.center, float
        )
        hull.setflags(write=False)
        return hull
    if isinstance(obstacle, Ellipse):
        ang = 2 * math.pi * np.arange(curve_normals) / curve_normals
        normals = np.column_stack([np.cos(ang), np.sin(ang)])
    else:
        normals = _polygon_normals(obstacle.vertices, split_corners)
    if len(normals) <= FLOAT_HULL_MAX:
        hull = _small_hull(normals.tolist(), (_support(obstacle, normals) + margin).tolist())
    else:
        hull = _hull_from_support(normals, _support(obstacle, normals) + margin)
        # Corner normals at margin 0 give repeated vertices: keep one of each.
        keep = np.linalg.norm(hull - _before(hull), axis=1) > 1e-12 * (1.0 + np.abs(hull).max())
        hull = np.ascontiguousarray(hull[keep])
    hull.setflags(write=False)
    return hull


FLOAT_HULL_MAX = 32  # support lines up to which float loops beat numpy's per-call cost


def _small_hull(normals: list, h: list) -> Array:
    """`_hull_from_support` and the repeated-vertex filter in float loops: the same operations, the same results."""
    k = len(h)
    pts = []
    for i in range(k):
        (a0, a1), (b0, b1) = normals[i], normals[(i + 1) % k]
        h1, h2 = h[i], h[(i + 1) % k]
        det = a0 * b1 - a1 * b0
        pts.append(((h1 * b1 - h2 * a1) / det, (a0 * h2 - b0 * h1) / det))
    tol = 1e-12 * (1.0 + max(abs(c) for p in pts for c in p))
    kept = []
    for p, q in zip(pts, pts[-1:] + pts[:-1]):
        dx, dy = p[0] - q[0], p[1] - q[1]
        if math.sqrt(dx * dx + dy * dy) > tol:
            kept.append(p)
    return np.array(kept, dtype=float).reshape(-1, 2)


def hull(obstacle, margin: float, curve_normals: int = CURVE_NORMALS) -> Array:
    """CCW polygon circumscribing `obstacle` grown by `margin` (search flavour)."""
    return _hull_cached(obstacle, float(margin), curve_normals, True)


def mitred(obstacle, margin: float, curve_normals: int = PAPER_CURVE_NORMALS) -> Array:
    """The obstacle's own vertices pushed out by `margin` (edges offset, corners mitred)."""
    return _hull_cached(obstacle, float(margin), curve_normals, False)


# ---------------------------------------------------------------- tangents


def _cross(o: Array, a: Array, b: Array) -> Array:
    """cross(a - o, b - o) for arrays of points a, b (k, 2) and one point o."""
    return (a[..., 0] - o[0]) * (b[..., 1] - o[1]) - (a[..., 1] - o[1]) * (b[..., 0] - o[0])


@dataclass(frozen=True)
class _Ring:
    """A convex CCW polygon with its neighbour offsets as plain floats, prepared once per hull.

    The candidate functions run a few dozen to a few hundred times per plan
    on the same hulls, each on a few to a few dozen vertices: at that size
    numpy's per-call overhead cost more than the arithmetic, so the tests
    below are float loops over these lists (same operations, same order as
    the vectorised expressions they replaced, so the same results).
    """

    poly: Array
    xs: tuple  # vertex coordinates
    ys: tuple
    prev: tuple  # (poly[i - 1] - poly[i]) per vertex, (x, y)
    next: tuple  # (poly[i + 1] - poly[i]) per vertex, (x, y)
    centroid: tuple

    @classmethod
    def of(cls, poly: Array) -> _Ring:
        poly = np.asarray(poly, float)
        nxt = _after(poly)
        prv = _before(poly)
        cx, cy = poly.mean(axis=0).tolist()
        return cls(
            poly,
            tuple(poly[:, 0].tolist()),
            tuple(poly[:, 1].tolist()),
            tuple(map(tuple, (prv - poly).tolist())),
            tuple(map(tuple, (nxt - poly).tolist())),
            (cx, cy),
        )


@memo(65536)
def _hull_ring(obstacle, margin: float) -> _Ring:
    return _Ring.of(hull(obstacle, margin))


def _tangents(ring: _Ring, sx: float, sy: float, tol: float = 1e-12) -> list[int]:
    dx = [x - sx for x in ring.xs]
    dy = [y - sy for y in ring.ys]
    m = max(max(dx), -min(dx), max(dy), -min(dy))  # the largest |coordinate| of v - s
    scale = tol * (1.0 + m**2)
    # cross(v_i - s, v_{i+1} - s) > scale: edge i is seen counter-clockwise from s.
    facing = [x0 * y1 - y0 * x1 > scale for x0, y0, x1, y1 in zip(dx, dy, dx[1:] + dx[:1], dy[1:] + dy[:1])]
    if all(facing):
        return []  # s inside (every edge seen counter-clockwise)
    # i is a tangent vertex where the edge before and the edge after face s differently.
    return [i for i, (before, after) in enumerate(zip(facing[-1:] + facing[:-1], facing)) if before != after]


def tangent_indices(poly: Array, s: Array, tol: float = 1e-12) -> list[int]:
    """Vertices of the convex CCW polygon where a line from s touches it without entering.

    Empty when s lies inside the polygon.
    """
    s = np.asarray(s, float)
    return _tangents(_Ring.of(poly), float(s[0]), float(s[1]), tol)


def _wrap(ring: _Ring, sx: float, sy: float, i_s: int, fx: float, fy: float) -> list[int]:
    """Indices of the hull vertices from tangent vertex i_s around the far side until f is in view.

    It stops at the first vertex j where the ray j -> f keeps the polygon
    on its left (a CCW wrap) or right (CW): with both neighbours on one side
    of the ray, the way on to f does not enter the polygon.
    """
    xs, ys, prev, nxt = ring.xs, ring.ys, ring.prev, ring.next
    k = len(xs)
    cx, cy = ring.centroid
    ax, ay = xs[i_s], ys[i_s]
    ccw_turn = (ax - sx) * (cy - sy) - (ay - sy) * (cx - sx) > 0  # obstacle on the left: go CCW
    step = 1 if ccw_turn else -1
    chain = []
    j = i_s
    for _ in range(k):
        chain.append(j)
        dx, dy = fx - xs[j], fy - ys[j]
        px, py = prev[j]
        nx, ny = nxt[j]
        c1 = dx * py - dy * px  # cross(f - v, v_prev - v)
        c2 = dx * ny - dy * nx  # cross(f - v, v_next - v)
        t = 1.0 + max(abs(dx), abs(dy))
        scale = 1e-12 * (t * t)
        if (c1 >= -scale and c2 >= -scale) if ccw_turn else (c1 <= scale and c2 <= scale):
            return chain
        j = (j + step) % k
    chain.append(i_s)  # f never comes into view: once round
    return chain


def wrap_chain(poly: Array, s: Array, f: Array, i_s: int) -> Array:
    """Hull vertices from tangent vertex i_s around the far side until f is in view."""
    ring = _Ring.of(poly)
    s = np.asarray(s, float)
    f = np.asarray(f, float)
    return ring.poly[_wrap(ring, float(s[0]), float(s[1]), i_s, float(f[0]), float(f[1]))]


def _ring_candidates(ring: _Ring, s: Array, f: Array) -> list[Array]:
    poly = ring.poly
    sx, sy = float(s[0]), float(s[1])
    fx, fy = float(f[0]), float(f[1])
    tangents = _tangents(ring, sx, sy)
    if not tangents:
        return [p.copy() for p in poly]
    k = len(ring.xs)
    out = []
    for i in tangents:
        dx, dy = ring.xs[i] - sx, ring.ys[i] - sy
        if dx * dx + dy * dy <= 1e-24:  # s is this vertex: go on to its neighbours
            for j in ((i - 1) % k, (i + 1) % k):
                out.append(poly[_wrap(ring, sx, sy, j, fx, fy)])
        else:
            out.append(poly[_wrap(ring, sx, sy, i, fx, fy)])
    return out


def polygon_candidates(poly: Array, s: Array, f: Array) -> list[Array]:
    """Both ways around a hull polygon as chains; every vertex when s is inside it."""
    return _ring_candidates(_Ring.of(poly), np.asarray(s, float), np.asarray(f, float))


def candidates_2d(obstacle, s: Array, f: Array, margin: float) -> list[Array]:
    """Search alternatives: both ways around the obstacle's hull, as chains."""
    return _ring_candidates(_hull_ring(obstacle, float(margin)), s[:2], f[:2])


# ---------------------------------------------------------------- the paper's rules


def _segments_cross(p1: Array, p2: Array, q1: Array, q2: Array) -> bool:
    """Closed segments p1p2 and q1q2 intersect."""
    d1 = _cross(q1, q2, p1)
    d2 = _cross(q1, q2, p2)
    d3 = _cross(p1, p2, q1)
    d4 = _cross(p1, p2, q2)
    return bool(d1 * d2 <= 0 and d3 * d4 <= 0)


def segment_enters(poly: Array, a: Array, b: Array, tol: float = 1e-9) -> bool:
    """The open segment a -> b passes through the interior of the convex CCW polygon."""
    e = np.roll(poly, -1, axis=0) - poly
    normals = np.column_stack([e[:, 1], -e[:, 0]]) / np.linalg.norm(e, axis=1)[:, None]
    h = np.einsum("ij,ij->i", normals, poly)
    d = b - a
    span = clip_segment(zip((h - normals @ a).tolist(), (normals @ d).tolist()), slack=tol)
    return span is not None and (span[1] - span[0]) * float(np.linalg.norm(d)) > tol


def first_edge(poly: Array, s: Array, f: Array) -> tuple[int, Array] | None:
    """The edge (index i: v_i -> v_{i+1}) that s -> f crosses first, and the crossing P."""
    best = None
    d = f - s
    k = len(poly)
    for i in range(k):
        a, b = poly[i], poly[(i + 1) % k]
        e = b - a
        den = d[0] * e[1] - d[1] * e[0]
        if abs(den) < 1e-15:
            continue
        w = a - s
        t = (w[0] * e[1] - w[1] * e[0]) / den
        u = (w[0] * d[1] - w[1] * d[0]) / den
        if -1e-12 <= t <= 1 + 1e-12 and -1e-12 <= u <= 1 + 1e-12 and (best is None or t < best[0]):
            best = (t, i)
    if best is None:
        return None
    return best[1], s + best[0] * d


def _second_vertex(poly: Array, i2: int, i1: int, f: Array) -> Array:
    """Sub-goal i2, and its other neighbour (away from i1) when i2 -> f still crosses the obstacle."""
    k = len(poly)
    if not segment_enters(poly, poly[i2], f):
        return poly[i2].copy()
    i3 = (i2 + 1) % k if (i2 - 1) % k == i1 else (i2 - 1) % k
    return np.vstack([poly[i2], poly[i3]])


def paper_rectangle(obstacle, s: Array, f: Array, hit_point: Array, margin: float) -> Array | None:
    """Algorithm 3.1: first edge hit, the diagonal test, the nearer vertex, the second vertex."""
    poly = mitred(obstacle, margin)
    if len(poly) != 4:
        return paper_polygon(obstacle, s, f, hit_point, margin)
    hit = first_edge(poly, s[:2], f[:2])
    if hit is None:
        return None
    i, p = hit
    i1, i2 = i, (i + 1) % 4
    diag_1 = _segments_cross(poly[i1], poly[(i1 + 2) % 4], s[:2], f[:2])  # O1 O3
    diag_2 = _segments_cross(poly[i2], poly[(i2 + 2) % 4], s[:2], f[:2])  # O2 O4
    if diag_1 != diag_2:
        # Only one diagonal crosses SF: its end on the hit edge is the sub-goal (Fig. 3c).
        chosen, other = (i1, i2) if diag_1 else (i2, i1)
    else:
        near_1 = np.linalg.norm(poly[i1] - p) <= np.linalg.norm(poly[i2] - p)
        chosen, other = (i1, i2) if near_1 else (i2, i1)
    return _second_vertex(poly, chosen, other, f[:2])


def paper_polygon(obstacle, s: Array, f: Array, hit_point: Array, margin: float) -> Array | None:
    """Sec. 3.1.2 (Theorems 3.1/3.2): of the first edge's ends, the one with smaller |Sv| + |vF|."""
    poly = mitred(obstacle, margin)
    hit = first_edge(poly, s[:2], f[:2])
    if hit is None:
        return None
    i, _ = hit
    i1, i2 = i, (i + 1) % len(poly)
    cost = [np.linalg.norm(poly[j] - s[:2]) + np.linalg.norm(f[:2] - poly[j]) for j in (i1, i2)]
    chosen, other = (i1, i2) if cost[0] <= cost[1] else (i2, i1)
    return _second_vertex(poly, chosen, other, f[:2])


def _line_intersection(p: Array, u: Array, q: Array, v: Array) -> tuple[float, float] | None:
    """Parameters (a, b) with p + a u = q + b v, or None for parallel lines."""
    den = u[0] * v[1] - u[1] * v[0]
    if abs(den) < 1e-15:
        return None
    w = q - p
    return (w[0] * v[1] - w[1] * v[0]) / den, (w[0] * u[1] - w[1] * u[0]) / den


def paper_curve(obstacle, s: Array, f: Array, hit_point: Array, margin: float) -> Array | None:
    """Sec. 3.2: tangents from S and F, their crossings P and Q, the shorter of S-P-F and S-Q-F.

    Where the two tangents of a side do not meet beyond the obstacle (S or F
    close to a large curve), that side's tangent point from S stands in.
    """
    poly = mitred(obstacle, margin)
    s2, f2 = s[:2], f[:2]
    ts = tangent_indices(poly, s2)
    tf = tangent_indices(poly, f2)
    if len(ts) < 2 or len(tf) < 2:
        return None
    centroid = poly.mean(axis=0)
    best = None
    for i in ts:
        side = np.sign(_cross(s2, poly[i], centroid))
        for j in tf:
            if np.sign(_cross(f2, poly[j], centroid)) != -side:
                continue  # F's tangent on the other side of the obstacle
            u, v = poly[i] - s2, poly[j] - f2
            ab = _line_intersection(s2, u, f2, v)
            point = s2 + ab[0] * u if ab is not None and ab[0] >= 1.0 and ab[1] >= 1.0 else poly[i]
            cost = np.linalg.norm(point - s2) + np.linalg.norm(f2 - point)
            if best is None or cost < best[0]:
                best = (cost, point)
    return None if best is None else best[1].copy()


register(Rectangle, candidates=candidates_2d, paper=paper_rectangle)
register(Polygon, candidates=candidates_2d, paper=paper_polygon)
register(Circle, candidates=candidates_2d, paper=paper_curve)
register(Ellipse, candidates=candidates_2d, paper=paper_curve)
