"""Polygon geometry of fence zones in local metres: simplicity, convex pieces, inclusion pockets, zone tests.

numpy only; areas use the planner's `polygon_signed_area`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from companion.geo.fence_items import FenceError, FenceZone
from planner.geometry.kernels import polygon_signed_area

_EPS = 1e-9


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


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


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
                raise FenceError(
                    f"fence item seq {seqs[j]}: polygon (from seq {seqs[0]}) repeats the vertex "
                    f"of seq {seqs[i]}"
                )
    # Orientation of every edge pair, vectorised.
    A, B = a[:, None, :], b[:, None, :]
    C, D = a[None, :, :], b[None, :, :]
    d1 = _cross(A, B, C)
    d2 = _cross(A, B, D)
    d3 = _cross(C, D, A)
    d4 = _cross(C, D, B)
    proper = (((d1 > tol) & (d2 < -tol)) | ((d1 < -tol) & (d2 > tol))) & (
        ((d3 > tol) & (d4 < -tol)) | ((d3 < -tol) & (d4 > tol))
    )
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
        raise FenceError(
            f"fence item seq {seqs[i]}: polygon (from seq {seqs[0]}) is self-intersecting: "
            f"edge seq {seqs[i]}-{seqs[(i + 1) % n]} meets edge seq {seqs[j]}-{seqs[(j + 1) % n]}"
        )
    if abs(polygon_signed_area(verts)) <= tol:
        raise FenceError(f"fence item seq {seqs[0]}: polygon has zero area")


def _on_segment(a: np.ndarray, b: np.ndarray, p: np.ndarray) -> bool:
    return (
        min(a[0], b[0]) - 1e-9 <= p[0] <= max(a[0], b[0]) + 1e-9
        and min(a[1], b[1]) - 1e-9 <= p[1] <= max(a[1], b[1]) + 1e-9
    )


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
                inside = (
                    (_cross(a, b, others) >= -tol)
                    & (_cross(b, c, others) >= -tol)
                    & (_cross(c, a, others) >= -tol)
                )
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
    if polygon_signed_area(v) < 0:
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


def inclusion_pieces(
    verts: np.ndarray, pad_m: float
) -> tuple[tuple[float, float, float, float], list[np.ndarray]]:
    """Convex pieces covering (polygon's bbox padded by pad_m) minus the polygon.

    Returns (xmin, ymin, xmax, ymax) of the padded box and the pieces: the
    pockets between the polygon and its bounding box, each split into convex
    pieces, plus four pad rectangles that reach 1 m past the padded box.
    """
    v = np.asarray(verts, dtype=float)
    if polygon_signed_area(v) < 0:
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
    s_on = {k: sk for k in range(len(v)) if (sk := s_of(v[k])) is not None}  # vertices on the box
    on = list(s_on)
    out = []
    n = len(v)
    for t in range(len(on)):
        ia, ib = on[t], on[(t + 1) % len(on)]
        chain = [v[(ia + k) % n] for k in range(((ib - ia) % n) + 1)] if ib != ia else None
        if chain is None:
            continue
        sa, sb = s_on[ia], s_on[ib]
        # Walk clockwise from b to a: perimeter coordinate decreasing from sb to sa.
        span = (sb - sa) % perim
        between = sorted(((sb - sc) % perim, c) for sc, c in corners if 0 < (sb - sc) % perim < span)
        ring = np.array(chain + [np.array(c) for _, c in between])
        if len(ring) >= 3 and abs(polygon_signed_area(ring)) > 1e-9 * _scale(ring) ** 2:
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


# ====================================================================== zone tests on straight legs


def _segment_distance(p: np.ndarray, q: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Least distance between 2D segments pq and ab."""

    def point_seg(x: np.ndarray, u: np.ndarray, v: np.ndarray) -> float:
        d = v - u
        t = 0.0 if not d.any() else float(np.clip(np.dot(x - u, d) / np.dot(d, d), 0.0, 1.0))
        return float(np.linalg.norm(u + t * d - x))

    def cross(o, u, v):
        return (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])

    d1, d2, d3, d4 = cross(a, b, p), cross(a, b, q), cross(p, q, a), cross(p, q, b)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 * d2 < 0 and d3 * d4 < 0:
        return 0.0
    return min(point_seg(p, a, b), point_seg(q, a, b), point_seg(a, p, q), point_seg(b, p, q))


def breaks(
    zone: FenceZone,
    start: np.ndarray | Sequence[float],
    goal: np.ndarray | Sequence[float],
    clearance_m: float,
) -> bool:
    """Whether the straight leg start->goal enters the zone or its clearance (leaves it, for inclusion)."""
    p, q = np.asarray(start[:2], float), np.asarray(goal[:2], float)
    if zone.kind == "circle" and not zone.inclusion:
        center, radius = zone.circle
        c = np.asarray(center, float)
        d = q - p
        t = 0.0 if not d.any() else float(np.clip(np.dot(c - p, d) / np.dot(d, d), 0.0, 1.0))
        return float(np.linalg.norm(p + t * d - c)) < radius + clearance_m
    verts = np.asarray(zone.vertices_m, float)
    edges = zip(verts, np.roll(verts, -1, axis=0))
    near_edge = min(_segment_distance(p, q, a, b) for a, b in edges) < clearance_m
    if zone.inclusion:
        return near_edge or not (point_in_polygon(verts, p) and point_in_polygon(verts, q))
    return near_edge or point_in_polygon(verts, p) or point_in_polygon(verts, q)
