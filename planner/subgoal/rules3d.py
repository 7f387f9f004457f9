"""Sub-goal rules for the 3D shapes (paper Sec. 4), registered with `planner.subgoal.rules`.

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

from planner.geometry.clip import clip_segment_faces
from planner.memo import memo
from planner.shapes import Box, Cone, Cylinder, Ellipsoid, Prism, Sphere
from planner.subgoal import registry
from planner.subgoal.helpers3d import (
    EPS,
    GROW_PAD,
    Array,
    best_on_edge,
    clears_circle,
    cumulative_lengths,
    extruded_frame,
)
from planner.subgoal.registry import Detour

_STEP = math.radians(15.0)  # angular step of the circumscribed polygon on curved detours
_KEY_STEP = math.radians(15.0)  # cells by which the closed set knows points round a ball


def detour_length(s: Array, points: list[Array], f: Array) -> float:
    pts = [s, *points, f]
    return float(sum(np.linalg.norm(q - p) for p, q in zip(pts, pts[1:])))


@memo(4096)
def _float_frame(obstacle, margin: float):
    """`extruded_frame` as plain float tuples plus edge normals, for the search's hot loop."""
    poly, zlo, zhi, core = extruded_frame(obstacle, margin)
    pts = [(float(x), float(y)) for x, y in poly]
    n = len(pts)
    # Inward-facing test per edge i (v_i -> v_i+1): outward normal (ey, -ex), offset n . v_i.
    edges = []
    for i in range(n):
        (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
        edges.append((y1 - y0, x0 - x1, (y1 - y0) * x0 + (x0 - x1) * y0))
    core_pts = [(float(x), float(y)) for x, y in core]
    return pts, edges, zlo, zhi, core_pts


def _silhouette(core: list[tuple[float, float]], px: float, py: float) -> list[int]:
    """Vertices of the convex CCW polygon where the view from (px, py) changes (tangent vertices)."""
    n = len(core)
    seen = []
    for i in range(n):
        (x0, y0), (x1, y1) = core[i], core[(i + 1) % n]
        seen.append((x1 - x0) * (py - y0) - (y1 - y0) * (px - x0) < -EPS)  # p right of edge i: outside it
    if not any(seen):
        return []
    return [i for i in range(n) if seen[i] != seen[i - 1]]


def _crossing(edges, ax: float, ay: float, bx: float, by: float):
    """((entry edge, t), (exit edge, t)) of the line a -> b through the convex polygon (Cyrus-Beck), else None."""
    dx, dy = bx - ax, by - ay
    if dx * dx + dy * dy < 1e-18:
        return None
    found = clip_segment_faces(
        ((h - (nx * ax + ny * ay), nx * dx + ny * dy) for nx, ny, h in edges),
        -math.inf,
        math.inf,
        parallel=1e-15,
    )
    if found is None or found[1] < 0 or found[3] < 0:
        return None
    t_in, i_in, t_out, i_out = found
    return (i_in, t_in), (i_out, t_out)


def candidates_extruded(obstacle, s: Array, f: Array, margin: float) -> list[Detour]:
    """Every usable edge of the grown box/prism, each sub-goal at its best point on the edge.

    Left and right: one vertical edge each, on the silhouette seen from S (or
    from F when S is above or below the footprint). Over the top and under the
    bottom: a chain over the edges where S->F's ground track enters and
    leaves the footprint. Points are keyed by their edge, not their position.
    """
    pts, edges, zlo, zhi, core = _float_frame(obstacle, margin)
    sf, ff = tuple(s.tolist()), tuple(f.tolist())
    key = id(obstacle)
    found: list[tuple[list, tuple]] = []
    views = [_silhouette(core, view[0], view[1]) for view in (sf, ff)]
    for i in views[0] or views[1]:  # S (or else F) sees the silhouette
        x, y = pts[i]
        found.append(([best_on_edge((x, y, zlo), (x, y, zhi), sf, ff)], ((key, "vertical", i),)))
    if not (views[0] or views[1]):  # both over or under the footprint, a climb through it: out sideways first
        for i, (x, y) in enumerate(pts):
            found.append(([(x, y, sf[2])], ((key, "out", i),)))
    crossing = _crossing(edges, sf[0], sf[1], ff[0], ff[1])
    if crossing is not None:
        n = len(pts)
        (i_in, t_in), (i_out, t_out) = crossing
        # The edges where the ground track enters (unless S is over the footprint) and leaves (unless F is);
        # S standing on the boundary (a sub-goal at a corner) enters there.
        over = ([i_in] if t_in > -1e-9 else []) + ([i_out] if t_out < 1 + 1e-9 and i_out != i_in else [])
        for z, tag in ((zhi, "top"), (zlo, "bottom")):
            chain, prev = [], sf
            for i in over:
                (x0, y0), (x1, y1) = pts[i], pts[(i + 1) % n]
                prev = best_on_edge((x0, y0, z), (x1, y1, z), prev, ff)
                chain.append(prev)
            if chain:
                found.append((chain, tuple((key, tag, i) for i in over)))
    tol2 = max(1e-6, 1e-3 * margin) ** 2
    return [
        Detour(np.array(chain), keys)
        for chain, keys in found
        if (chain[0][0] - sf[0]) ** 2 + (chain[0][1] - sf[1]) ** 2 + (chain[0][2] - sf[2]) ** 2 > tol2
    ]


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
    t_in, t_out, face, best_den = -math.inf, 1.0, -1, math.inf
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
            # The entering face is the one of the largest t, also when S lies on the solid's boundary (t <= 0).
            if face < 0 or t > t_in + 1e-9 or (t > t_in - 1e-9 and abs(den) < best_den):
                t_in, face, best_den = max(t, t_in), k, abs(den)
        else:
            t_out = min(t_out, t)
    t_in = max(t_in, 0.0)
    if t_out - t_in <= 1e-9 or face < 0:  # missed, or only touched
        return None
    return face, t_in


def _foot_point(p: Array, a: Array, b: Array) -> Array:
    d = b - a
    t = float(np.clip((p - a) @ d / max(float(d @ d), 1e-24), 0.0, 1.0))
    return a + t * d


def _faces_through(normals: Array, offsets: Array, p: Array, d: Array, first: int) -> list[int]:
    """`first`, then the other faces S->F enters at P too: at a vertex or an edge P lies on several."""
    tol = 1e-9 * (1.0 + float(np.abs(p).max()))
    on = np.nonzero((np.abs(normals @ p - offsets) <= tol) & (normals @ d < 0))[0]
    return [first, *(int(k) for k in on if k != first)]


def _usable(q: Array, seen: list[Array], in_bounds) -> bool:
    """A foot point not yet visited on this chain, inside the world when `in_bounds` is given."""
    return all(np.linalg.norm(q - v) > 1e-9 for v in seen) and (in_bounds is None or in_bounds(q))


def paper_extruded(
    obstacle, s: Array, f: Array, hit_point: Array, margin: float, in_bounds=None
) -> Array | None:
    """Algorithm 4.1: first face hit at P, nearest foot point on its edges (bar the bottom), repeat.

    Returns the chain of sub-goals (k, 3) after which the segment to F no
    longer meets this obstacle, or None when S->F does not meet it. With
    `in_bounds`, foot points outside the world (a top edge above the
    ceiling) are not candidates: the nearest one inside is taken.
    """
    poly, zlo, zhi, _ = extruded_frame(obstacle, margin)
    normals, offsets, edges = _faces(poly, zlo, zhi)
    chain: list[Array] = []
    cur = np.asarray(s, float)
    for _ in range(len(poly) + 2):  # at most one step per side face, and the top
        hit = first_face(normals, offsets, cur, f)
        if hit is None or hit[1] >= 1.0 - 1e-12:
            break
        p = cur + hit[1] * (f - cur)
        seen = [cur, *chain]
        feet: list[Array] = []
        for face in _faces_through(normals, offsets, p, f - cur, hit[0]):
            feet = [q for q in (_foot_point(p, a, b) for a, b in edges[face]) if _usable(q, seen, in_bounds)]
            if feet:
                break
        if not feet:
            break
        a = min(feet, key=lambda q: float(np.linalg.norm(q - p)))
        chain.append(a)
        cur = a
    if not chain:
        return None
    return np.array(chain)


# ---------------------------------------------------------------- curved detours
#
# A curved detour is a whole chain: from the vertex S sees next on the polygon
# circumscribed about the cut circle (vertices `_STEP` apart, edges tangent to
# the circle) round to the first vertex that sees F. One chain per side and
# cutting plane is one search alternative, so the search does not branch at
# every step of a wrap. Each vertex is keyed by the feature it stands for (a
# fixed angle round a vertical axis, a latitude/longitude cell of a ball), so
# the closed set stays finite while the points themselves are exact.

_TURN = int(round(2 * math.pi / _STEP))
_X, _Y = np.eye(3)[:2]


def _first_vertex(p: Array, r: float, side: int) -> int | None:
    """Index k (angle k * _STEP) of the circumscribed vertex p sees next passing |x| = r on `side`.

    The vertex lies within half a step of the tangent point from p, so the
    segment p -> vertex stays outside the circle. Side +1 walks
    counter-clockwise. None when p is on or inside the circle.
    """
    px, py = float(p[0]), float(p[1])
    d = math.hypot(px, py)
    if d <= r * (1 + 1e-9):
        return None
    t = side * (math.atan2(py, px) + side * math.acos(r / d))
    return side * math.floor(t / _STEP + 0.5 + 1e-6)


def _wrap(s2: Array, f2: Array, r: float, side: int) -> list[tuple[int, float, float]] | None:
    """The circumscribed vertices (k, x, y) from s2's view round to the first that sees f2, or None.

    When f2 lies inside the circle (F is a sub-goal of another obstacle that
    this one covers) no vertex sees it: the walk then ends at f2's bearing,
    from where the search carries on towards its goal.
    """
    k = _first_vertex(s2, r, side)
    if k is None:
        return None
    radius = r / math.cos(_STEP / 2)
    fx, fy = float(f2[0]), float(f2[1])
    steps = _TURN
    if fx * fx + fy * fy <= r * r:
        remaining = (side * (math.atan2(fy, fx) - k * _STEP)) % (2 * math.pi)
        steps = int(math.ceil(remaining / _STEP - 1e-9)) + 1
    out = []
    for _ in range(steps):
        x, y = radius * math.cos(k * _STEP), radius * math.sin(k * _STEP)
        out.append((k, x, y))
        if clears_circle(x, y, fx, fy, r):
            return out
        k += side
    return out if steps < _TURN else None


def _round_axis(key: object, axis_xy: Array, r: float, s: Array, f: Array, side: int) -> Detour | None:
    """Round a vertical axis at horizontal radius r on one side, z following the ground track from S to F."""
    s2 = s[:2] - axis_xy
    f2 = f[:2] - axis_xy
    if float(s2 @ s2) <= r * r:
        return _step_out(key, axis_xy, r, s, f, side)
    wrap = _wrap(s2, f2, r, side)
    if not wrap:
        return None
    ground = [(float(s2[0]), float(s2[1]))] + [(x, y) for _, x, y in wrap] + [(float(f2[0]), float(f2[1]))]
    dist = cumulative_lengths(ground)
    total = max(dist[-1], 1e-12)
    sz, fz = float(s[2]), float(f[2])
    pts = np.array(
        [
            [axis_xy[0] + x, axis_xy[1] + y, sz + (fz - sz) * dist[i + 1] / total]
            for i, (_, x, y) in enumerate(wrap)
        ]
    )
    return Detour(pts, tuple((key, "side", k % _TURN) for k, _, _ in wrap))


def _step_out(key: object, axis_xy: Array, r: float, s: Array, f: Array, side: int) -> Detour:
    """From over or under the disc |x| < r, out sideways at S's height: a quarter turn either side of F's bearing.

    (The way a climb or descent straight through a solid passes it; the search
    then goes round or over from outside.)
    """
    d = f[:2] - axis_xy
    base = math.atan2(d[1], d[0]) if float(d @ d) > 1e-18 else 0.0
    k = int(round((base + side * math.pi / 2) / _STEP))
    radius = r / math.cos(_STEP / 2)
    x, y = radius * math.cos(k * _STEP), radius * math.sin(k * _STEP)
    return Detour(np.array([[axis_xy[0] + x, axis_xy[1] + y, float(s[2])]]), ((key, "side", k % _TURN),))


def _plane(s: Array, f: Array, c: Array, rho: float, k: Array):
    """The cut of the ball (c, rho) by the plane through S, F and direction k: (o, e1, e2, r), or None."""
    n = np.cross(s - f, k)
    nn = float(np.linalg.norm(n))
    if nn < 1e-9:
        return None
    n /= nn
    off = float((c - f) @ n)
    if abs(off) >= rho:
        return None
    o = c - off * n
    e1 = f - o
    le = float(np.linalg.norm(e1))
    if le < 1e-12:
        return None
    e1 /= le
    return o, e1, np.cross(n, e1), math.sqrt(rho * rho - off * off)


def _ball_detours(s: Array, f: Array, c: Array, rho: float, ks: list[Array]) -> list[tuple[float, Array]]:
    """(length, chain) per cutting plane and side round the ball (c, rho): chains of points outside it."""
    out = []
    for k in ks:
        cut = _plane(s, f, c, rho, k)
        if cut is None:
            continue
        o, e1, e2, r = cut
        s2 = np.array([(s - o) @ e1, (s - o) @ e2])
        f2 = np.array([(f - o) @ e1, 0.0])
        for side in (1, -1):
            wrap = _wrap(s2, f2, r, side)
            if not wrap:
                continue
            ground = [(float(s2[0]), float(s2[1]))] + [(x, y) for _, x, y in wrap] + [(float(f2[0]), 0.0)]
            xy = np.array([(x, y) for _, x, y in wrap])
            chain = o[None, :] + xy[:, :1] * e1[None, :] + xy[:, 1:] * e2[None, :]
            out.append((cumulative_lengths(ground)[-1], chain))
    return out


def _cell_keys(key: object, directions: Array) -> tuple:
    """Latitude/longitude cells (`_KEY_STEP` wide) of unit-ish directions from a ball's centre."""
    d = directions / np.linalg.norm(directions, axis=1, keepdims=True)
    lat = np.floor(np.arcsin(np.clip(d[:, 2], -1.0, 1.0)) / _KEY_STEP).astype(int)
    lon = np.floor(np.arctan2(d[:, 1], d[:, 0]) / _KEY_STEP).astype(int)
    return tuple((key, "cell", int(a), int(b)) for a, b in zip(lat, lon))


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


def candidates_sphere(obstacle: Sphere, s: Array, f: Array, margin: float) -> list[Detour]:
    """Both ways round in the plane through S, F and the centre, and in a near-horizontal and a vertical plane."""
    c = np.asarray(obstacle.center, float)
    rho = (obstacle.radius + margin) * GROW_PAD
    key = id(obstacle)
    detours = _ball_detours(s, f, c, rho, _directions(f, c)) or _ball_detours(s, f, c, rho, [_X, _Y])
    return _distinct([Detour(chain, _cell_keys(key, chain - c)) for _, chain in detours])


def containing_axes(axes, margin: float) -> Array:
    """Semi-axes of an ellipsoid (same centre and frame) containing the ellipsoid `axes` grown by `margin`.

    Adding the margin to each axis is not enough (the grown solid pokes out
    between the axes of an elongated ellipsoid). Two sufficient choices, by
    support functions h(u) = |A u|, h + margin <= h' for every direction u:
    scaling every axis by 1 + margin / a_min (as h >= a_min), or adding t to
    every axis with 2 t a_min + t^2 = 2 margin a_max + margin^2. The smaller wins.
    """
    a = np.asarray(axes, float)
    lo, hi = float(a.min()), float(a.max())
    scaled = a * (1.0 + margin / lo)
    added = a + (-lo + math.sqrt(lo * lo + 2.0 * margin * hi + margin * margin))
    return scaled if scaled.sum() <= added.sum() else added


def candidates_ellipsoid(obstacle: Ellipsoid, s: Array, f: Array, margin: float) -> list[Detour]:
    """Both ways round in each of several cutting planes through S and F.

    Works in the frame that maps an ellipsoid containing the solid grown by
    `margin` (`containing_axes`) to the unit ball (a linear map: planes stay
    planes, a polygon outside the ball maps to one outside that ellipsoid).
    Planes are ranked by the chain's length in that frame.
    """
    axes = containing_axes(obstacle.axes, margin) * GROW_PAD
    ls = obstacle.to_local(s[None, :])[0] / axes
    lf = obstacle.to_local(f[None, :])[0] / axes
    key = id(obstacle)
    r = float(np.linalg.norm(ls))
    if r <= 1.0:
        # S is outside the grown solid but inside the (larger) containing ellipsoid: first straight out,
        # along the ray from the centre through S (beyond S it only gets farther from the convex solid).
        out = ls / r * (1.0 + 1e-6)
        return [Detour(obstacle.to_world((out * axes)[None, :]), _cell_keys((key, "out"), out[None, :]))]
    z = np.array([0.0, 0.0, 1.0])
    ks = _directions(lf, np.zeros(3))
    across = np.cross(z, -lf)
    if np.linalg.norm(across) > 1e-9:
        across /= np.linalg.norm(across)
        ks += [across + z, across - z]
    scored = sorted(
        _ball_detours(ls, lf, np.zeros(3), 1.0, ks) or _ball_detours(ls, lf, np.zeros(3), 1.0, [_X, _Y]),
        key=lambda item: item[0],
    )
    return _distinct([Detour(obstacle.to_world(chain * axes), _cell_keys(key, chain)) for _, chain in scored])


def candidates_cylinder(obstacle: Cylinder, s: Array, f: Array, margin: float) -> list[Detour]:
    """Round the side (horizontal tangents) either way, or over the top / under the bottom disc."""
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    r = (obstacle.radius + margin) * GROW_PAD
    key = id(obstacle)
    out = [_round_axis(key, axis, r, s, f, side) for side in (1, -1)]
    out.append(_over_disc(key, "top", axis, r, zhi + margin * GROW_PAD, s, f))
    out.append(_over_disc(key, "bottom", axis, r, zlo - margin * GROW_PAD, s, f))
    return _distinct([d for d in out if d is not None])


def _over_disc(key: object, tag: str, axis: Array, r: float, z: float, s: Array, f: Array) -> Detour | None:
    """Over (or under) a disc of radius r at height z: where S->F's ground track crosses its rim, at that height."""
    d = f[:2] - s[:2]
    w = s[:2] - axis
    a = float(d @ d)
    if a < 1e-18:
        return None
    b = float(w @ d)
    c = float(w @ w) - r * r
    disc = b * b - a * c
    if disc <= 0:
        return None
    root = math.sqrt(disc)
    pts, keys = [], []
    for t in ((-b - root) / a, (-b + root) / a):
        if 1e-9 < t < 1 - 1e-9:
            q = s[:2] + t * d
            ang = math.atan2(q[1] - axis[1], q[0] - axis[0])
            pts.append([q[0], q[1], z])
            keys.append((key, tag, math.floor(ang / (_STEP / 8))))
    return Detour(np.array(pts), tuple(keys)) if pts else None


def candidates_cone(obstacle: Cone, s: Array, f: Array, margin: float) -> list[Detour]:
    """Round the side at the radius of the lower end of the pass, or over the apex."""
    axis = np.asarray(obstacle.base[:2], float)
    zlo, zhi = obstacle.z_range
    slope = math.hypot(1.0, obstacle.radius / obstacle.height)  # horizontal growth of the slanted side
    z_pass = min(float(s[2]), float(f[2]))
    r = obstacle.radius_at(min(max(z_pass, zlo), zhi)) if z_pass >= zlo else obstacle.radius
    r = max((r + margin * slope) * GROW_PAD, margin * slope * GROW_PAD + 1e-9)
    key = id(obstacle)
    out = [_round_axis(key, axis, r, s, f, side) for side in (1, -1)]
    out.append(Detour(np.array([[axis[0], axis[1], zhi + margin * slope * GROW_PAD]]), ((key, "apex"),)))
    return _distinct([d for d in out if d is not None])


def _distinct(detours: list[Detour]) -> list[Detour]:
    """Detours with different key sequences (two cutting planes may coincide)."""
    seen, out = set(), []
    for d in detours:
        if len(d.keys) and d.keys not in seen:
            seen.add(d.keys)
            out.append(d)
    return out


# ---------------------------------------------------------------- registration


def _greedy(candidates_fn):
    """The paper leaves smooth solids to IFDS (Sec. 4.2); its greedy walk takes the shortest S-p-F here."""

    def paper(obstacle, s: Array, f: Array, hit_point: Array, margin: float, in_bounds=None) -> Array | None:
        options = [
            d.points
            for d in candidates_fn(obstacle, s, f, margin)
            if in_bounds is None or all(in_bounds(q) for q in d.points)
        ]
        if not options:
            return None
        return min(options, key=lambda chain: detour_length(s, list(chain), f))

    return paper


for _extruded in (Box, Prism):
    registry.register(_extruded, candidates=candidates_extruded, paper=paper_extruded, paper_in_bounds=True)
for _cls, _fn in (
    (Sphere, candidates_sphere),
    (Ellipsoid, candidates_ellipsoid),
    (Cylinder, candidates_cylinder),
    (Cone, candidates_cone),
):
    registry.register(_cls, candidates=_fn, paper=_greedy(_fn), paper_in_bounds=True)
