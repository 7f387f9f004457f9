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
_SLIDE_STEPS = 16  # sub-goals slide along an edge on a 1/16 grid: a finite set per edge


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
    if t_out - t_in <= 1e-9 or face < 0:  # missed, or only touched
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
        seen = [cur, *chain]
        feet = [q for q in feet if all(np.linalg.norm(q - v) > 1e-9 for v in seen)]
        if not feet:
            break
        a = min(feet, key=lambda q: float(np.linalg.norm(q - p)))
        chain.append(a)
        cur = a
    if not chain:
        return None
    return np.array(chain)


# ---------------------------------------------------------------- curved detours in a plane
#
# A curved detour is walked on the polygon circumscribed about the cut circle,
# one vertex per search step. The vertices sit at fixed angles from the
# direction centre -> F, and the cutting plane is fixed by F, the obstacle and
# a direction k (it is the plane through S, F and k): a step to a vertex stays
# in the same plane, so a whole wrap uses one finite set of points.


def _circle_vertex(s2: Array, rho: float, side: int) -> Array | None:
    """The circumscribed-polygon vertex S sees next when passing a circle |x| = rho on one side.

    Plane coordinates have F on the +x axis; side +1 walks counter-clockwise.
    The vertex chosen lies within half a step of the tangent point from S, so
    S -> vertex stays outside the circle.
    """
    ds = float(np.linalg.norm(s2))
    if ds <= rho * (1 + 1e-9):
        return None
    t_s = side * (math.atan2(s2[1], s2[0]) + side * math.acos(rho / ds))
    k = math.floor(t_s / _STEP + 0.5 + 1e-6)
    theta = side * k * _STEP
    r = rho / math.cos(_STEP / 2)
    return np.array([r * math.cos(theta), r * math.sin(theta)])


def _plane_walk(s: Array, f: Array, c: Array, rho: float, k: Array) -> list[tuple[Array, Array, Array, Array, float]]:
    """The cut of the ball (c, rho) by the plane through S, F and direction k: (o, e1, e2, s2, r)."""
    n = np.cross(s - f, k)
    nn = float(np.linalg.norm(n))
    if nn < 1e-9:
        return []
    n /= nn
    off = float((c - f) @ n)
    if abs(off) >= rho:
        return []
    o = c - off * n
    r = math.sqrt(rho * rho - off * off)
    e1 = f - o
    if np.linalg.norm(e1) < 1e-12:
        return []
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    s2 = np.array([(s - o) @ e1, (s - o) @ e2])
    return [(o, e1, e2, s2, r)]


def _ball_candidates(s: Array, f: Array, c: Array, rho: float, ks: list[Array]) -> list[tuple[float, Array]]:
    """(estimated wrap length, first vertex) per cutting plane and side, in a frame where the solid is a ball."""
    out = []
    for k in ks:
        for o, e1, e2, s2, r in _plane_walk(s, f, c, rho, k):
            f2 = np.array([(f - o) @ e1, 0.0])
            for side in (1, -1):
                v = _circle_vertex(s2, r, side)
                if v is None:
                    continue
                snapped = _snap_to_grid(s, f, c, rho, o + v[0] * e1 + v[1] * e2)
                if snapped is not None:
                    out.append((_wrap_length(s2, f2, r, side), snapped))
    return out


def _snap_to_grid(s: Array, f: Array, c: Array, rho: float, v: Array) -> Array | None:
    """The fixed grid point round the ball nearest to v that S sees past the ball.

    The grid (latitude and longitude every `_STEP`, at radius rho / cos(_STEP))
    is the same for every S and F, so the points a search visits round one
    ball form a finite set, whatever the cutting planes were.
    """
    d = v - c
    d = d / np.linalg.norm(d)
    lat = math.asin(max(-1.0, min(1.0, float(d[2]))))
    lon = math.atan2(d[1], d[0])
    radius = rho / math.cos(_STEP)
    best, best_len = None, math.inf
    for i in (math.floor(lat / _STEP), math.ceil(lat / _STEP)):
        la = max(-math.pi / 2, min(math.pi / 2, i * _STEP))
        for j in (math.floor(lon / _STEP), math.ceil(lon / _STEP)):
            lo = j * _STEP
            q = c + radius * np.array([math.cos(la) * math.cos(lo), math.cos(la) * math.sin(lo), math.sin(la)])
            if np.linalg.norm(q - s) < 1e-9 or not _segment_clear(s - c, q - c, rho):
                continue
            length = float(np.linalg.norm(q - s) + np.linalg.norm(f - q))
            if length < best_len:
                best, best_len = q, length
    return best


def _wrap_length(s2: Array, f2: Array, r: float, side: int) -> float:
    """Length of the whole circumscribed walk from s2 to f2 (for ranking planes)."""
    total, cur = 0.0, s2
    for _ in range(int(2 * math.pi / _STEP) + 2):
        if _segment_clear(cur, f2, r):
            break
        v = _circle_vertex(cur, r, side)
        if v is None or np.linalg.norm(v - cur) < 1e-12:
            break
        total += float(np.linalg.norm(v - cur))
        cur = v
    return total + float(np.linalg.norm(f2 - cur))


def _segment_clear(a: Array, b: Array, r: float) -> bool:
    d = b - a
    t = float(np.clip(-(a @ d) / max(float(d @ d), 1e-18), 0.0, 1.0))
    return float(np.linalg.norm(a + t * d)) >= r * (1 - 1e-9)


def _directions(f: Array, c: Array) -> list[Array]:
    """Cutting-plane directions: towards the centre, horizontal across F's bearing, vertical."""
    z = np.array([0.0, 0.0, 1.0])
    to_c = c - f
    across = np.cross(z, to_c)
    ks = [to_c]
    if np.linalg.norm(across) > 1e-9:
        ks.append(across / np.linalg.norm(across))
    ks.append(z)
    return ks


def candidates_sphere(obstacle: Sphere, s: Array, f: Array, margin: float) -> list[Array]:
    """Both ways round in the plane through S, F and the centre, and in a near-horizontal and a vertical plane."""
    c = np.asarray(obstacle.center, float)
    rho = (obstacle.radius + margin) * _PAD
    return _far_enough([p for _, p in _ball_candidates(s, f, c, rho, _directions(f, c))], s, 1e-6)


def candidates_ellipsoid(obstacle: Ellipsoid, s: Array, f: Array, margin: float) -> list[Array]:
    """The best few of several cutting planes through S and F.

    Works in the frame that maps the ellipsoid with axes grown by `margin` to
    the unit ball (a linear map: planes stay planes, polygon vertices outside
    the ball map to points outside the ellipsoid, which contains the solid
    grown by `margin`). Planes are ranked by the walk's length in that frame.
    """
    axes = (np.asarray(obstacle.axes, float) + margin) * _PAD
    ls = obstacle.to_local(s[None, :])[0] / axes
    lf = obstacle.to_local(f[None, :])[0] / axes
    z = np.array([0.0, 0.0, 1.0])
    ks = _directions(lf, np.zeros(3))
    across = np.cross(z, -lf)
    if np.linalg.norm(across) > 1e-9:
        across /= np.linalg.norm(across)
        ks += [across + z, across - z]
    scored = sorted(_ball_candidates(ls, lf, np.zeros(3), 1.0, ks), key=lambda item: item[0])
    pts = [obstacle.to_world((q * axes)[None, :])[0] for _, q in scored[:4]]
    return _far_enough(pts, s, 1e-6)


def _quantise(z: float, step: float) -> float:
    return round(z / step) * step


def _around_vertical_axis(axis_xy: Array, radius: float, s: Array, f: Array, z_step: float) -> list[Array]:
    """Points passing round a vertical axis at `radius` (horizontal tangents), z following the ground track.

    z is where the straight climb from S to F would be after the horizontal
    distance travelled, rounded to `z_step` (a finite set of points).
    """
    ref = f[:2] - axis_xy
    if np.linalg.norm(ref) < 1e-12:
        return []
    e1 = ref / np.linalg.norm(ref)
    e2 = np.array([-e1[1], e1[0]])
    s2 = np.array([(s[:2] - axis_xy) @ e1, (s[:2] - axis_xy) @ e2])
    f2 = np.array([float(np.linalg.norm(ref)), 0.0])
    out = []
    for side in (1, -1):
        v = _circle_vertex(s2, radius, side)
        if v is None:
            continue
        done = float(np.linalg.norm(v - s2))
        rest = _wrap_length(v, f2, radius, side)
        z = s[2] + (f[2] - s[2]) * done / max(done + rest, 1e-12)
        out.append(np.array([*(axis_xy + v[0] * e1 + v[1] * e2), _quantise(z, z_step)]))
    return out


def _z_step(obstacle, margin: float) -> float:
    """Heights of points round a vertical axis are rounded to 1/16 of the solid's height."""
    return max(obstacle.height / 16.0, margin)


def candidates_cylinder(obstacle: Cylinder, s: Array, f: Array, margin: float) -> list[Array]:
    """Round the side (horizontal tangents) or over the top / under the bottom disc."""
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    r = (obstacle.radius + margin) * _PAD
    out = _around_vertical_axis(axis, r, s, f, _z_step(obstacle, margin))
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
            # Rounded to a fixed angle on the rim so repeated visits reuse points.
            ang = _quantise(math.atan2(q[1] - axis[1], q[0] - axis[0]), _STEP / 8)
            rr = r / math.cos(_STEP / 16)
            out.append(np.array([axis[0] + rr * math.cos(ang), axis[1] + rr * math.sin(ang), z]))
    return out


def candidates_cone(obstacle: Cone, s: Array, f: Array, margin: float) -> list[Array]:
    """Round the side at the radius of the lower end of the pass, or over the apex."""
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    slope = math.hypot(1.0, obstacle.radius / obstacle.height)  # horizontal growth of the slanted side
    step = _z_step(obstacle, margin)
    z_pass = _quantise(min(s[2], f[2]), step) - step
    r = (obstacle.radius_at(min(max(z_pass, zlo), zhi)) + margin * slope) * _PAD
    if z_pass < zlo:
        r = (obstacle.radius + margin * slope) * _PAD
    out = _around_vertical_axis(axis, max(r, margin * slope * _PAD + 1e-9), s, f, step)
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


# ---------------------------------------------------------------- edges for tightening


def edge_lines(obstacles, margin: float, tol: float | None = None):
    """`lines_for(v)` for `planner.tighten`: the grown edges of boxes and prisms that v lies on.

    The edges are those the sub-goals are placed on (`_extruded_frame`): the
    verticals, the top and the bottom edges of the footprint grown by
    `margin` with mitred corners. A vertex within `tol` of an edge may slide
    along it (Theorem 4.1's optimum with its final neighbours).
    """
    e0, e1 = [], []
    for o in obstacles:
        if not isinstance(o, (Box, Prism)):
            continue
        poly, zlo, zhi = _extruded_frame(o, margin)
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
