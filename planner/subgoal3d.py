"""Sub-goal rules for the 3D shapes (paper Sec. 4), registered with `planner.subgoal_rules`.

Two families:

- Boxes and prisms (convex footprint between two heights): Algorithm 4.1 as
  the paper's greedy rule (`paper_extruded`), and as search alternatives
  (`candidates_extruded`) every usable edge: the two vertical edges on the
  silhouette seen from S (left, right), the top edges where S->F crosses the
  footprint (over the top; the collision world's bounds refuse them under a
  low ceiling) and, for an obstacle that floats, the bottom edges (under it).
  Each sub-goal is slid along its edge to the point that minimises
  |S A| + |A F| (Theorem 4.1 taken to its optimum).
- Smooth solids: a sphere's shortest detour lies in the plane through S, F
  and its centre; an ellipsoid's in the best of a few cutting planes through
  S and F; cylinders and cones are passed around along horizontal tangents
  (z following the horizontal distance) or over the top. The curved part of a
  detour is walked by points on a circumscribed polygon (`_STEP` apart), so
  the path hugs the surface within ``r (1/cos(_STEP/2) - 1)``.

Every point returned lies outside the obstacle grown by `margin`: the
footprint is grown with mitred corners and heights by `margin`, which
contains the rounded grown solid.
"""

from __future__ import annotations

import math

import numpy as np

from . import subgoal_rules
from .obstacles import Box, Cone, Cylinder, Ellipsoid, Prism, Sphere

Array = np.ndarray

_STEP = math.radians(15.0)  # angular step of the circumscribed polygon on curved detours
_PAD = 1.0 + 1e-6  # relative extra growth so points sit strictly outside
_EPS = 1e-9
_SLIDE_STEPS = 64  # sub-goals slide along an edge on a 1/64 grid: a finite set per edge


# ---------------------------------------------------------------- small geometry


def grow_polygon(vertices_ccw: Array, margin: float) -> Array:
    """The convex CCW polygon with every edge moved out by `margin` (mitred corners)."""
    if margin <= 0:
        return vertices_ccw.copy()
    v = vertices_ccw
    e = np.roll(v, -1, axis=0) - v
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    n_prev = np.roll(n, 1, axis=0)  # normal of the edge ending at vertex i
    k = 1.0 + np.einsum("ij,ij->i", n, n_prev)
    return v + margin * (n + n_prev) / np.maximum(k, 1e-9)[:, None]


def best_on_segment(a: Array, b: Array, s: Array, f: Array, steps: int = 0) -> Array:
    """The point of segment a-b minimising |s p| + |p f| (Theorem 4.1's foot point, optimised).

    Unfolding the two triangles about the line puts the optimum where the
    parameter divides the projections of s and f in the ratio of their
    distances to the line; the sum is convex along the line, so clamping to
    the segment is exact. With `steps` the parameter is rounded to a grid.
    """
    d = b - a
    L2 = float(d @ d)
    if L2 < 1e-24:
        return a.copy()
    ts = float((s - a) @ d) / L2
    tf = float((f - a) @ d) / L2
    ds = float(np.linalg.norm(s - a - ts * d))
    df = float(np.linalg.norm(f - a - tf * d))
    t = ts + (tf - ts) * ds / (ds + df) if ds + df > 1e-12 else 0.5 * (ts + tf)
    t = min(1.0, max(0.0, t))
    if steps:
        t = round(t * steps) / steps
    return a + t * d


def detour_length(s: Array, points: list[Array], f: Array) -> float:
    pts = [s, *points, f]
    return float(sum(np.linalg.norm(q - p) for p, q in zip(pts, pts[1:])))


def _tangent_vertices(poly: Array, p: Array) -> list[int]:
    """Indices of the vertices of convex CCW `poly` where the view from p changes (its silhouette)."""
    e = np.roll(poly, -1, axis=0) - poly
    w = p[None, :] - poly
    visible = (e[:, 0] * w[:, 1] - e[:, 1] * w[:, 0]) < -_EPS  # p right of edge i: outside it
    if not visible.any():
        return []
    prev = np.roll(visible, 1)
    return [int(i) for i in np.flatnonzero(visible != prev)]


def _segment_polygon_crossing(poly: Array, a: Array, b: Array) -> tuple[int, int] | None:
    """(entry edge, exit edge) where the 2D line a->b crosses the convex CCW polygon, else None."""
    d = b - a
    if float(d @ d) < 1e-18:
        return None
    e = np.roll(poly, -1, axis=0) - poly
    n = np.stack([e[:, 1], -e[:, 0]], axis=1)
    num = np.einsum("ij,ij->i", n, poly - a[None, :])
    den = n @ d
    t_in, t_out, i_in, i_out = -np.inf, np.inf, -1, -1
    for i in range(len(poly)):
        if abs(den[i]) < 1e-15:
            if num[i] < 0:
                return None
            continue
        t = num[i] / den[i]
        if den[i] < 0:
            if t > t_in:
                t_in, i_in = t, i
        elif t < t_out:
            t_out, i_out = t, i
    if t_in > t_out or i_in < 0 or i_out < 0:
        return None
    return i_in, i_out


def _far_enough(points: list[Array], s: Array, tol: float) -> list[Array]:
    out = []
    for p in points:
        if np.linalg.norm(p - s) > tol and not any(np.linalg.norm(p - q) < tol for q in out):
            out.append(p)
    return out


# ---------------------------------------------------------------- boxes and prisms


def _extruded_frame(obstacle, margin: float):
    poly = grow_polygon(obstacle.footprint, margin * _PAD)
    zlo, zhi = obstacle.z_range
    return poly, zlo - margin * _PAD, zhi + margin * _PAD


def candidates_extruded(obstacle, s: Array, f: Array, margin: float) -> list[Array]:
    """Every usable edge of the grown box/prism, each sub-goal at its best point on the edge."""
    poly, zlo, zhi = _extruded_frame(obstacle, margin)
    core = grow_polygon(obstacle.footprint, 0.5 * margin) if margin > 0 else obstacle.footprint
    out: list[Array] = []
    # Left and right: vertical edges on the silhouette seen from s (or from f when s is above/below).
    for view in (s, f):
        idx = _tangent_vertices(core, view[:2])
        if idx:
            for i in idx:
                a = np.array([*poly[i], zlo])
                b = np.array([*poly[i], zhi])
                out.append(best_on_segment(a, b, s, f, _SLIDE_STEPS))
            break
    # Over the top and under the bottom: the edges where S->F's ground track enters and leaves.
    crossing = _segment_polygon_crossing(poly, s[:2], f[:2])
    if crossing is not None:
        n = len(poly)
        for i in sorted(set(crossing)):
            for z in (zhi, zlo):
                a = np.array([*poly[i], z])
                b = np.array([*poly[(i + 1) % n], z])
                out.append(best_on_segment(a, b, s, f, _SLIDE_STEPS))
    return _far_enough(out, s, max(1e-6, 1e-3 * margin))


def _faces(poly: Array, zlo: float, zhi: float):
    """Outward unit normals, offsets (n.x <= h) and edge lists of the grown prism's faces."""
    n = len(poly)
    e = np.roll(poly, -1, axis=0) - poly
    normals, offsets, edges = [], [], []
    for i in range(n):
        j = (i + 1) % n
        nn = np.array([e[i, 1], -e[i, 0], 0.0]) / np.linalg.norm(e[i])
        normals.append(nn)
        offsets.append(float(nn[:2] @ poly[i]))
        vi_lo, vj_lo = np.array([*poly[i], zlo]), np.array([*poly[j], zlo])
        vi_hi, vj_hi = np.array([*poly[i], zhi]), np.array([*poly[j], zhi])
        # The side face's edges except the bottom one: both verticals and the top.
        edges.append([(vi_lo, vi_hi), (vj_lo, vj_hi), (vi_hi, vj_hi)])
    top = [(np.array([*poly[i], zhi]), np.array([*poly[(i + 1) % n], zhi])) for i in range(n)]
    bottom = [(np.array([*poly[i], zlo]), np.array([*poly[(i + 1) % n], zlo])) for i in range(n)]
    normals += [np.array([0.0, 0.0, 1.0]), np.array([0.0, 0.0, -1.0])]
    offsets += [zhi, -zlo]
    edges += [top, bottom]
    return np.array(normals), np.array(offsets), edges


def first_face(normals: Array, offsets: Array, s: Array, f: Array) -> tuple[int, float] | None:
    """The face S->F enters first and its parameter (Eq. 3-7, clipped as Cyrus-Beck)."""
    d = f - s
    t_in, t_out, face, best_den = 0.0, 1.0, -1, math.inf
    for k in range(len(normals)):
        den = float(normals[k] @ d)  # Eq. 7's denominator
        num = float(offsets[k] - normals[k] @ s)
        if abs(den) < 1e-15:
            if num < 0:
                return None
            continue
        t = num / den
        if den < 0:
            # On an edge two faces tie at the same t: the one met at the shallower angle is entered last.
            if face < 0 or t > t_in + 1e-12 or (t > t_in - 1e-12 and abs(den) < best_den):
                t_in, face, best_den = max(t, t_in), k, abs(den)
        else:
            t_out = min(t_out, t)
    if t_in > t_out or face < 0:
        return None
    return face, t_in


def _foot_point(p: Array, a: Array, b: Array) -> Array:
    d = b - a
    t = float(np.clip((p - a) @ d / max(float(d @ d), 1e-24), 0.0, 1.0))
    return a + t * d


def paper_extruded(obstacle, s: Array, f: Array, hit_point: Array, margin: float) -> Array | None:
    """Algorithm 4.1: first face hit at P, nearest foot point on its edges (bar the bottom), repeat.

    Returns the chain of sub-goals (k, 3) after which the segment to F no
    longer meets this obstacle, or None when S->F does not meet it.
    """
    poly, zlo, zhi = _extruded_frame(obstacle, margin)
    normals, offsets, edges = _faces(poly, zlo, zhi)
    chain: list[Array] = []
    cur = np.asarray(s, float)
    for _ in range(8):
        hit = first_face(normals, offsets, cur, f)
        if hit is None or hit[1] >= 1.0 - 1e-12:
            break
        face, t = hit
        p = cur + t * (f - cur)
        feet = [_foot_point(p, a, b) for a, b in edges[face]]
        feet = [q for q in feet if np.linalg.norm(q - cur) > 1e-9] or feet
        a = min(feet, key=lambda q: float(np.linalg.norm(q - p)))
        if chain and np.linalg.norm(a - chain[-1]) < 1e-9:
            break
        chain.append(a)
        cur = a
    if not chain:
        return None
    return np.array(chain)


# ---------------------------------------------------------------- curved detours in a plane


def _circle_detour(s2: Array, f2: Array, rho: float, side: int) -> list[Array] | None:
    """The circumscribed-polygon detour of the circle |x| = rho from s2 to f2 on one side.

    side +1 passes with the centre on the left of travel (CCW about it), -1 on
    the right. Returns the points after s2 (without f2): either the single
    intersection of the two tangents, when the wrap is short, or the first
    vertex of the circumscribed polygon past the tangent point from s2.
    """
    ds, df = float(np.linalg.norm(s2)), float(np.linalg.norm(f2))
    if ds <= rho * (1 + 1e-9) or df <= rho * (1 + 1e-9):
        return None
    a_s = math.atan2(s2[1], s2[0])
    a_f = math.atan2(f2[1], f2[0])
    # Tangent point from s on the chosen side: angle a_s + side*acos(rho/ds) when walking CCW (side +1).
    t_s = a_s + side * math.acos(rho / ds)
    t_f = a_f - side * math.acos(rho / df)
    wrap = ((t_f - t_s) * side) % (2 * math.pi)
    if wrap > 2 * math.pi - 1e-9:
        wrap = 0.0
    if wrap <= _STEP:
        mid = t_s + side * wrap / 2
        r = rho / math.cos(wrap / 2)
        return [np.array([r * math.cos(mid), r * math.sin(mid)])]
    mid = t_s + side * _STEP / 2
    r = rho / math.cos(_STEP / 2)
    return [np.array([r * math.cos(mid), r * math.sin(mid)])]


def _plane_basis(origin: Array, s: Array, f: Array, normal: Array) -> tuple[Array, Array]:
    n = normal / np.linalg.norm(normal)
    e1 = s - origin
    e1 = e1 - (e1 @ n) * n
    if np.linalg.norm(e1) < 1e-12:
        e1 = np.cross(n, [0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.cross(n, [1.0, 0.0, 0.0])
    e1 = e1 / np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _normals_through(s: Array, f: Array, center: Array, count: int) -> list[Array]:
    """Normals of planes through S and F: the one through `center`, then `count` evenly turned about SF."""
    d = f - s
    d = d / max(np.linalg.norm(d), 1e-12)
    out = []
    n0 = np.cross(center - s, d)
    if np.linalg.norm(n0) > 1e-9:
        out.append(n0 / np.linalg.norm(n0))
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(d, helper)
    u /= np.linalg.norm(u)
    w = np.cross(d, u)
    for k in range(count):
        ang = math.pi * k / count
        out.append(math.cos(ang) * u + math.sin(ang) * w)
    return out


def candidates_sphere(obstacle: Sphere, s: Array, f: Array, margin: float) -> list[Array]:
    """Both ways round in the plane through S, F and the centre, and round in a horizontal-ish plane."""
    c = np.asarray(obstacle.center, float)
    rho = (obstacle.radius + margin) * _PAD
    out: list[Array] = []
    for normal in _normals_through(s, f, c, 2)[:3]:
        e1, e2 = _plane_basis(c, s, f, normal)
        # The plane through S and F may miss the centre: cut circle of the sphere.
        off = float((s - c) @ (normal / np.linalg.norm(normal)))
        if abs(off) >= rho:
            continue
        r_cut = math.sqrt(rho * rho - off * off)
        o = c + off * normal / np.linalg.norm(normal)
        s2 = np.array([(s - o) @ e1, (s - o) @ e2])
        f2 = np.array([(f - o) @ e1, (f - o) @ e2])
        for side in (1, -1):
            pts = _circle_detour(s2, f2, r_cut, side)
            if pts:
                out.extend(o + p[0] * e1 + p[1] * e2 for p in pts)
    return _far_enough(out, s, 1e-6)


def candidates_ellipsoid(obstacle: Ellipsoid, s: Array, f: Array, margin: float) -> list[Array]:
    """The best detour over a few cutting planes through S and F, per side.

    Works in the frame that maps the grown ellipsoid (axes + margin) to the
    unit sphere: planes stay planes, the cut is a circle there, and its
    circumscribed-polygon points map back to points outside the ellipsoid.
    The plane is chosen by the true (world) length of S - points - F.
    """
    axes = (np.asarray(obstacle.axes, float) + margin) * _PAD
    ls = obstacle.to_local(s[None, :])[0] / axes
    lf = obstacle.to_local(f[None, :])[0] / axes

    def back(q: Array) -> Array:
        return obstacle.to_world((q * axes)[None, :])[0]

    scored: list[tuple[float, Array]] = []
    for normal in _normals_through(ls, lf, np.zeros(3), 6):
        e1, e2 = _plane_basis(np.zeros(3), ls, lf, normal)
        off = float(ls @ normal)
        if abs(off) >= 1.0:
            continue
        r_cut = math.sqrt(1.0 - off * off)
        o = off * normal
        s2 = np.array([(ls - o) @ e1, (ls - o) @ e2])
        f2 = np.array([(lf - o) @ e1, (lf - o) @ e2])
        for side in (1, -1):
            pts = _circle_detour(s2, f2, r_cut, side)
            if pts:
                p = back(o + pts[0][0] * e1 + pts[0][1] * e2)
                scored.append((_plane_wrap_length(s2, f2, r_cut, side, axes, o, e1, e2, obstacle, s, f), p))
    scored.sort(key=lambda item: item[0])
    return _far_enough([p for _, p in scored[:4]], s, 1e-6)


def _plane_wrap_length(s2, f2, rho, side, axes, o, e1, e2, obstacle, s, f) -> float:
    """World length of the whole circumscribed detour in one cutting plane (for choosing planes)."""
    pts = []
    cur = s2
    for _ in range(40):
        step = _circle_detour(cur, f2, rho, side)
        if not step:
            break
        pts.append(step[0])
        cur = step[0]
        if _circle_detour(cur, f2, rho, side) is None:
            break
        # Stop once the segment to f2 clears the circle.
        d = f2 - cur
        t = float(np.clip(-(cur @ d) / max(d @ d, 1e-18), 0, 1))
        if np.linalg.norm(cur + t * d) >= rho:
            break
    world = [obstacle.to_world(((o + p[0] * e1 + p[1] * e2) * axes)[None, :])[0] for p in pts]
    return detour_length(s, world, f)


def _around_vertical_axis(axis_xy: Array, radius: float, s: Array, f: Array) -> list[Array]:
    """Points passing round a vertical axis at `radius` (horizontal tangents), z following the ground track."""
    s2, f2 = s[:2] - axis_xy, f[:2] - axis_xy
    out = []
    for side in (1, -1):
        pts = _circle_detour(s2, f2, radius, side)
        if not pts:
            continue
        p2 = pts[0]
        # z in proportion to the horizontal distance travelled so far, on the way to f.
        done = float(np.linalg.norm(p2 - s2))
        rest = float(np.linalg.norm(f2 - p2))
        z = s[2] + (f[2] - s[2]) * done / max(done + rest, 1e-12)
        out.append(np.array([*(p2 + axis_xy), z]))
    return out


def candidates_cylinder(obstacle: Cylinder, s: Array, f: Array, margin: float) -> list[Array]:
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    r = (obstacle.radius + margin) * _PAD
    out = _around_vertical_axis(axis, r, s, f)
    out += _over_disc(axis, r, zhi + margin * _PAD, s, f)
    out += _over_disc(axis, r, zlo - margin * _PAD, s, f)
    return _far_enough(out, s, 1e-6)


def _over_disc(axis: Array, r: float, z: float, s: Array, f: Array) -> list[Array]:
    """Over a disc of radius r at height z: where S->F's ground track crosses its rim, at that height."""
    d = f[:2] - s[:2]
    w = s[:2] - axis
    a = float(d @ d)
    if a < 1e-18:
        return []
    b = float(w @ d)
    c = float(w @ w) - r * r
    disc = b * b - a * c
    if disc <= 0:
        return []
    root = math.sqrt(disc)
    out = []
    for t in ((-b - root) / a, (-b + root) / a):
        if -1e-9 <= t <= 1 + 1e-9:
            q = s[:2] + t * d
            out.append(np.array([*q, z]))
    return out


def candidates_cone(obstacle: Cone, s: Array, f: Array, margin: float) -> list[Array]:
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    slope = math.hypot(1.0, obstacle.radius / obstacle.height)  # horizontal growth of the slanted side
    out = []
    # Around: the radius at the lower end of the pass (wider there), grown horizontally.
    z_pass = min(s[2], f[2])
    r = (obstacle.radius_at(min(max(z_pass, zlo), zhi)) + margin * slope) * _PAD
    r = max(r, margin * slope * _PAD)
    if z_pass < zlo:
        r = (obstacle.radius + margin * slope) * _PAD
    out += _around_vertical_axis(axis, r, s, f)
    # Over the apex.
    out.append(np.array([*axis, zhi + margin * slope * _PAD]))
    return _far_enough(out, s, 1e-6)


# ---------------------------------------------------------------- registration


def _greedy(candidates_fn):
    """The paper leaves smooth solids to IFDS (Sec. 4.2); its greedy walk takes the shortest S-p-F here."""

    def paper(obstacle, s: Array, f: Array, hit_point: Array, margin: float) -> Array | None:
        options = candidates_fn(obstacle, s, f, margin)
        if not options:
            return None
        return min(options, key=lambda p: detour_length(s, [p], f))

    return paper


for _cls in (Box, Prism):
    subgoal_rules.register(_cls, candidates=candidates_extruded, paper=paper_extruded)
for _cls, _fn in ((Sphere, candidates_sphere), (Ellipsoid, candidates_ellipsoid),
                  (Cylinder, candidates_cylinder), (Cone, candidates_cone)):
    subgoal_rules.register(_cls, candidates=_fn, paper=_greedy(_fn))
