"""Pulling a 3D sub-goal path taut along the features its vertices stand for, without collision queries.

The 3D search returns each sub-goal with the feature it was placed on
(`planner.subgoal.search.Detour` keys): a vertical, top or bottom edge of a grown box
or prism, a run of points round the vertical axis of a cylinder or cone, a
run of points round a ball. Holding the sequence of features fixed, the
shortest path through them is found by Gauss-Seidel sweeps, each a closed
form given the neighbours a and c:

- an edge vertex moves to the point of its edge minimising |a v| + |v c|
  (Theorem 4.1's optimum; convex along the edge);
- a run round a vertical axis becomes tangent, arc, tangent in the ground
  track (the arc as a circumscribed polygon of `ARC_STEP_DEG` steps, its
  edges tangent to the grown circle), the height following the ground
  distance from a to c; a run that a and c no longer need disappears;
- a run round a ball does the same in the plane through a, c and the centre
  (the shortest way round one ball lies in that plane), on the side the
  search went.

Other vertices (a cone's apex, a cylinder's rim, an ellipsoid's cells, plain
points) stay where they are. Every point produced lies outside its own
obstacle grown by the sub-goal margin, but a move may bring a segment into
another obstacle: the caller certifies the result with the collision world
and falls back to the checked `planner.refine.tighten` when it fails.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.shapes import Box, Cone, Cylinder, Prism, Sphere
from planner.subgoal import rules as subgoal_rules
from planner.subgoal.helpers3d import best_on_edge, clears_circle, cumulative_lengths, extruded_frame
from planner.subgoal.registry import Detour

Array = np.ndarray
Point = tuple[float, float, float]
ARC_STEP_DEG = 5.0  # arcs as circumscribed polygons: length within 0.07 % of the arc
ARC_TOL = 1e-3  # or coarser steps while the polygon is at most this much longer than the arc
_PAD = 1.0 + 1e-6  # the sub-goal rules' relative growth (planner.subgoal.rules3d)


@dataclass
class _Edge:
    """A vertex that slides along a segment (an edge of a grown box or prism)."""

    a0: Point
    a1: Point
    points: list[Point]

    def update(self, a: Point, c: Point) -> None:
        self.points = [best_on_edge(self.a0, self.a1, a, c)]


@dataclass
class _Fixed:
    points: list[Point]

    def update(self, a: Point, c: Point) -> None:
        pass


@dataclass
class _AxisWrap:
    """A run of vertices round a straight axis on one side: a cylinder's or cone's side, a grown edge.

    Coordinates: (x, y) across the axis (e1, e2), w along it (u); the way
    round is the 2D wrap across the axis with w following the distance
    travelled across it (the shortest path round a cylinder, unrolled).
    """

    origin: Array
    e1: Array
    e2: Array
    u: Array
    radius_at: Callable[[float], float]  # w -> radius round the axis there
    side: int  # +1 counter-clockwise in (e1, e2)
    points: list[Point] = field(default_factory=list)
    step_deg: float = ARC_STEP_DEG

    def __post_init__(self) -> None:
        self.vertical = bool(self.u[2] > 1.0 - 1e-12)  # plain float arithmetic for the common case

    def local(self, p: Point) -> tuple[float, float, float]:
        if self.vertical:
            return p[0] - float(self.origin[0]), p[1] - float(self.origin[1]), p[2] - float(self.origin[2])
        d = np.asarray(p) - self.origin
        return float(d @ self.e1), float(d @ self.e2), float(d @ self.u)

    def update(self, a: Point, c: Point) -> None:
        ax, ay, aw = self.local(a)
        cx, cy, cw = self.local(c)
        r = self.radius_at(min(aw, cw) + (float(self.origin[2]) if self.vertical else 0.0))
        xy = _wrap_2d((ax, ay), (cx, cy), r, self.side, self.step_deg)
        if xy is None:
            return  # a or c inside the circle: keep the run as it is
        dist = cumulative_lengths([(ax, ay), *xy, (cx, cy)])
        total = max(dist[-1], 1e-12)
        ws = [aw + (cw - aw) * d / total for d in dist[1:-1]]
        if self.vertical:
            ox, oy, oz = (float(v) for v in self.origin)
            self.points = [(ox + x, oy + y, oz + w) for (x, y), w in zip(xy, ws)]
            return
        local = np.column_stack([np.asarray(xy, float).reshape(-1, 2), ws])
        world = self.origin + local @ np.stack([self.e1, self.e2, self.u])
        self.points = [tuple(p) for p in world.tolist()]


@dataclass
class _BallWrap:
    """A run of vertices round a ball, kept on the side of `hint` (a direction from the centre)."""

    center: Array
    rho: float
    hint: Array
    points: list[Point] = field(default_factory=list)
    step_deg: float = ARC_STEP_DEG

    def update(self, a: Point, c: Point) -> None:
        ox, oy, oz = (float(v) for v in self.center)
        va = (a[0] - ox, a[1] - oy, a[2] - oz)
        vc = (c[0] - ox, c[1] - oy, c[2] - oz)
        n = _cross(va, vc)
        if _dot(n, n) < 1e-18 * (1.0 + _dot(va, va)) ** 2:
            n = _cross(va, tuple(self.hint))  # a, c and the centre in line: the plane of the search's run
        nn = math.sqrt(_dot(n, n))
        da = math.sqrt(_dot(va, va))
        if nn < 1e-12 or da <= self.rho:
            return
        n = (n[0] / nn, n[1] / nn, n[2] / nn)
        e1 = (va[0] / da, va[1] / da, va[2] / da)
        e2 = _cross(n, e1)
        c2 = (_dot(vc, e1), _dot(vc, e2))
        hint = tuple(self.hint)
        h2 = math.atan2(_dot(hint, e2), _dot(hint, e1)) % (2 * math.pi)
        ang_c = math.atan2(c2[1], c2[0]) % (2 * math.pi)
        side = 1 if h2 < ang_c else -1  # counter-clockwise from a passes the angles below c's
        xy = _wrap_2d((da, 0.0), c2, self.rho, side, self.step_deg)
        if xy is None:
            return
        self.points = [
            (ox + x * e1[0] + y * e2[0], oy + x * e1[1] + y * e2[1], oz + x * e1[2] + y * e2[2])
            for x, y in xy
        ]


def _dot(u, v) -> float:
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _cross(u, v) -> tuple[float, float, float]:
    return u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]


@dataclass
class _Rim:
    """A vertex on a horizontal circle: the grown rim of a cylinder's top (`up` +1) or bottom (-1) disc.

    The pass goes over (under) the disc, so a neighbour on the disc's own
    side of its plane (below the bottom, say) would cut through the
    cylinder unless the segment to it leaves the circle at once: the vertex
    may only slide over the angles from which that neighbour is seen
    outwards, within acos(r / distance) of its bearing.
    """

    cx: float
    cy: float
    r: float
    z: float
    up: int
    points: list[Point]

    def update(self, a: Point, c: Point) -> None:
        def at(t: float) -> Point:
            return self.cx + self.r * math.cos(t), self.cy + self.r * math.sin(t), self.z

        def cost(t: float) -> float:
            p = at(t)
            return math.dist(a, p) + math.dist(p, c)

        p0 = self.points[0]
        t0 = math.atan2(p0[1] - self.cy, p0[0] - self.cx)
        lo, hi = t0 - math.pi / 3, t0 + math.pi / 3
        for q in (a, c):
            if (q[2] - self.z) * self.up >= 0:
                continue  # on the far side of the disc's plane: the segment never meets the solid
            dx, dy = q[0] - self.cx, q[1] - self.cy
            d = math.hypot(dx, dy)
            if d <= self.r:
                return
            half = math.acos(self.r / d)
            mid = t0 + (math.atan2(dy, dx) - t0 + math.pi) % (2 * math.pi) - math.pi  # q's bearing next to t0
            lo, hi = max(lo, mid - half), min(hi, mid + half)
        if hi <= lo:
            return
        for _ in range(24):  # golden section to 1e-5 of the arc: |a p| + |p c| is unimodal on it
            m1, m2 = hi - 0.618034 * (hi - lo), lo + 0.618034 * (hi - lo)
            if cost(m1) < cost(m2):
                hi = m2
            else:
                lo = m1
        t = 0.5 * (lo + hi)
        if cost(t) < cost(t0):
            self.points = [at(t)]


def _wrap_2d(
    a: tuple[float, float], c: tuple[float, float], r: float, side: int, step_deg: float = ARC_STEP_DEG
) -> list[tuple[float, float]] | None:
    """Vertices of the shortest way from a round the circle |x| = r on `side` to c.

    The arc between the two tangent points as a circumscribed polygon
    (consecutive vertices' joining edge is tangent to the circle, and so are
    a -> first and last -> c). Empty when a sees c past the circle on that
    side (the circle on the left of a -> c for side +1): on the other side the
    way round is kept, as the search found it blocked (the circle is often one
    end of a longer wall). None when a or c lies inside the circle.
    """
    da, dc = math.hypot(*a), math.hypot(*c)
    if da <= r or dc <= r:
        return None
    # cross(c - a, centre - a) > 0: the centre lies left of a -> c.
    left = (c[0] - a[0]) * (-a[1]) - (c[1] - a[1]) * (-a[0])
    if clears_circle(a[0], a[1], c[0], c[1], r) and left * side >= 0:
        return []
    alpha_a = math.atan2(a[1], a[0]) + side * math.acos(min(1.0, r / da))
    alpha_c = math.atan2(c[1], c[0]) - side * math.acos(min(1.0, r / dc))
    sweep = (side * (alpha_c - alpha_a)) % (2 * math.pi)
    # Steps of ARC_STEP_DEG, coarser where the polygon's extra length r sweep step^2 / 12 stays under ARC_TOL
    # (a corner rounded by a small clearance needs few vertices).
    step = max(math.radians(step_deg), math.sqrt(12.0 * ARC_TOL / max(r * sweep, 1e-300)))
    n = max(1, int(math.ceil(sweep / step - 1e-9)))
    step = sweep / n
    radius = r / math.cos(step / 2)
    return [
        (
            radius * math.cos(alpha_a + side * (j + 0.5) * step),
            radius * math.sin(alpha_a + side * (j + 0.5) * step),
        )
        for j in range(n)
    ]


# ---------------------------------------------------------------- building the elements


def _turn_side(pts: list[Point], prev: Point, nxt: Point, e1: Array, e2: Array) -> int:
    """+1 when the run turns left (counter-clockwise round the axis it wraps) seen in the (e1, e2) plane."""
    chain = np.asarray([prev, *pts, nxt], float)
    xy = np.stack([chain @ e1, chain @ e2], axis=1)
    d = np.diff(xy, axis=0)
    total = float(np.sum(d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]))
    return 1 if total >= 0 else -1


_X, _Y, _Z = np.eye(3)


def _axis(origin, u: Array, radius_at, run: list[Point], prev: Point, nxt: Point) -> _AxisWrap:
    """An `_AxisWrap` round the line origin + w u (u a unit vector), its side read off the run."""
    u = np.asarray(u, float)
    if abs(u[2]) > 0.99:
        e1, e2 = _X, _Y
    else:
        e1 = np.cross(u, _Z)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(u, e1)
    return _AxisWrap(np.asarray(origin, float), e1, e2, u, radius_at, _turn_side(run, prev, nxt, e1, e2), run)


def _elements(world, path: Array | Sequence[Sequence[float]], keys: list, margin: float) -> list:
    by_id = {id(o): o for o in world.obstacles}
    lo = world.bounds.min if world.bounds is not None else None
    hi = world.bounds.max if world.bounds is not None else None
    pts: list[Point] = [(float(p[0]), float(p[1]), float(p[2])) for p in path]
    out: list = []
    i = 0
    while i < len(pts):
        key = keys[i]
        obstacle = (
            by_id.get(key[0])
            if isinstance(key, tuple) and len(key) >= 2 and isinstance(key[1], str)
            else None
        )
        if obstacle is None or i == 0 or i == len(pts) - 1:
            out.append(_Fixed([pts[i]]))
            i += 1
            continue
        kind = key[1]
        if isinstance(obstacle, (Box, Prism)) and kind in ("vertical", "top", "bottom"):
            out.append(_edge_element(obstacle, margin, kind, key[2], lo, hi, pts[i - 1], pts[i], pts[i + 1]))
            i += 1
            continue
        j = i
        while j + 1 < len(pts) - 1 and _same_run(keys[j + 1], key):
            j += 1
        run = pts[i : j + 1]
        if isinstance(obstacle, Cylinder) and kind in ("top", "bottom"):
            out += _rim_elements(obstacle, margin, kind, run)
        else:
            element = _wrap_element(obstacle, kind, margin, run, pts[i - 1], pts[j + 1])
            out.append(element if element is not None else _Fixed(run))
        i = j + 1
    return out


def _same_run(key, first) -> bool:
    return isinstance(key, tuple) and len(key) >= 2 and key[:2] == first[:2]


def _edge_element(obstacle, margin: float, kind: str, index: int, lo, hi, prev: Point, v: Point, nxt: Point):
    """The vertex on a grown edge: slid along the mitred edge, or wrapped round the rounded one.

    The obstacle grown by the clearance has its edges rounded with radius
    `margin`; where that radius is worth the vertices (`ARC_TOL`), the vertex
    becomes a wrap round the original edge, as the grid reference paths use.
    """
    a0, a1 = _edge_of(obstacle, margin, kind, index, lo, hi)
    if margin < 10 * ARC_TOL:  # the mitre's extra length, under 0.43 margin per corner, is negligible
        return _Edge(a0, a1, [v])
    b0, b1 = _edge_of(obstacle, 0.0, kind, index, None, None)
    u = np.subtract(b1, b0)
    u /= np.linalg.norm(u)
    r = margin * _PAD
    return _axis(b0, u, lambda w: r, [v], prev, nxt)


def _edge_of(obstacle, margin: float, kind: str, index: int, lo, hi) -> tuple[Point, Point]:
    poly, zlo, zhi, _ = extruded_frame(obstacle, margin)
    if lo is not None:
        zlo, zhi = max(zlo, float(lo[2])), min(zhi, float(hi[2]))
    x0, y0 = (float(v) for v in poly[index])
    if kind == "vertical":
        return (x0, y0, zlo), (x0, y0, zhi)
    x1, y1 = (float(v) for v in poly[(index + 1) % len(poly)])
    z = zhi if kind == "top" else zlo
    return (x0, y0, z), (x1, y1, z)


def _wrap_element(obstacle, kind: str, margin: float, run: list[Point], prev: Point, nxt: Point):
    if kind == "side" and isinstance(obstacle, Cylinder):
        r = (obstacle.radius + margin) * _PAD
        return _axis((obstacle.base[0], obstacle.base[1], 0.0), _Z, lambda z: r, run, prev, nxt)
    if kind == "side" and isinstance(obstacle, Cone):
        zlo, zhi = obstacle.z_range
        slope = math.hypot(1.0, obstacle.radius / obstacle.height)

        def radius_at(z: float) -> float:
            base = obstacle.radius_at(min(max(z, zlo), zhi)) if z >= zlo else obstacle.radius
            return max((base + margin * slope) * _PAD, margin * slope * _PAD + 1e-9)

        return _axis((obstacle.base[0], obstacle.base[1], 0.0), _Z, radius_at, run, prev, nxt)
    if kind == "cell" and isinstance(obstacle, Sphere):
        c = np.asarray(obstacle.center, float)
        hint = np.mean(np.asarray(run) - c, axis=0)
        return _BallWrap(c, (obstacle.radius + margin) * _PAD, hint, run)
    return None


def _rim_elements(obstacle: Cylinder, margin: float, kind: str, run: list[Point]) -> list[_Rim]:
    """One `_Rim` per point of a pass over (or under) a cylinder's disc: each slides round the rim."""
    r = (obstacle.radius + margin) * _PAD
    up = 1 if kind == "top" else -1
    return [_Rim(float(obstacle.base[0]), float(obstacle.base[1]), r, p[2], up, [p]) for p in run]


# ---------------------------------------------------------------- the sweeps


def _flatten(elements: list) -> list[Point]:
    return [p for e in elements for p in e.points]


def _length(pts: list[Point]) -> float:
    return sum(math.dist(p, q) for p, q in zip(pts, pts[1:]))


COARSE_STEP_DEG = 20.0  # arc steps while the string is pulled; the last sweeps use ARC_STEP_DEG


def _sweep(elements: list, sweeps: int, rel_tol: float) -> int:
    """Gauss-Seidel sweeps to convergence: first with coarse arcs (the tangent points, which the
    neighbours see, converge the same; the arcs have fewer vertices to rebuild), then fine ones."""
    wraps = [e for e in elements if hasattr(e, "step_deg")]
    if not wraps:
        return _sweeps(elements, sweeps, rel_tol)
    for e in wraps:
        e.step_deg = COARSE_STEP_DEG
    n = _sweeps(elements, sweeps, rel_tol)
    for e in wraps:
        e.step_deg = ARC_STEP_DEG
    return n + _sweeps(elements, sweeps, rel_tol)


def _sweeps(elements: list, sweeps: int, rel_tol: float) -> int:
    before = _length(_flatten(elements))
    for n in range(1, sweeps + 1):
        for k in range(1, len(elements) - 1):
            a = next(e.points[-1] for e in reversed(elements[:k]) if e.points)
            c = next(e.points[0] for e in elements[k + 1 :] if e.points)
            elements[k].update(a, c)
        after = _length(_flatten(elements))
        if before - after <= rel_tol * max(before, 1.0):
            return n
        before = after
    return sweeps


class _Checker:
    """Segment checks for the trials, each segment asked once.

    fcl's capsule test answers "free?" (about 11 us a segment whatever the
    shape; an exact entry into a rounded or curved solid costs more); the
    exact first hit is asked only for the segment that is blocked, where the
    repair needs to know the obstacle. Points outside the bounds block.
    Trials re-pull the whole string, but elements away from the change come
    back to the same points, so segments already found free are not asked
    again.
    """

    def __init__(self, world, clearance: float):
        self.world, self.clearance = world, clearance
        self.known_free: set = set()

    def first_blocked(self, pts: list, want_hit: bool = True) -> tuple[int, object] | None:
        """(i, hit) of the first blocked segment pts[i] -> pts[i + 1] (hit None: out of the bounds, or the
        exact entries disagree with fcl at the clearance, or not `want_hit`), or None."""
        world = self.world
        for i, p in enumerate(pts):
            if not world.in_bounds(p):
                return max(i - 1, 0), None
        for i in range(len(pts) - 1):
            seg = (pts[i], pts[i + 1])
            if seg in self.known_free:
                continue
            if world.segment_free(pts[i], pts[i + 1], self.clearance):
                self.known_free.add(seg)
                continue
            hit = (
                world.first_hit(np.asarray(pts[i]), np.asarray(pts[i + 1]), self.clearance)
                if want_hit
                else None
            )
            return i, hit
        return None

    def free(self, pts: list) -> bool:
        return self.first_blocked(pts, want_hit=False) is None


def _first_blocked(check: _Checker, elements: list):
    """(element index the blocked segment leaves from, the one it reaches, its ends, the Hit), or None when free."""
    owner = [k for k, e in enumerate(elements) for _ in e.points]
    pts = _flatten(elements)
    found = check.first_blocked(pts)
    if found is None:
        return None
    i, hit = found
    j = min(i + 1, len(pts) - 1)
    return owner[i], owner[j], pts[i], pts[j], hit


def _repair(
    world, check: _Checker, elements: list, margin: float, sweeps: int, rel_tol: float, rounds: int = 4
) -> list | None:
    """Elements whose taut path is free: where a segment runs into another obstacle, its way round is inserted.

    The sequence of features the search found can miss an obstacle that the
    pulled string now touches (it moved off the search's points). The rule of
    that obstacle gives its alternatives for the blocked segment, as in the
    search; each is inserted between the two elements, pulled taut, and the
    shortest free result is kept.
    """

    for _ in range(rounds):
        blocked = _first_blocked(check, elements)
        if blocked is None:
            return elements
        k_from, k_to, a, b, hit = blocked
        if k_from == k_to or hit is None:
            return None  # inside one wrap, out of the bounds, or no exact hit to go round: give up
        obstacle = world.obstacles[hit.index]
        best, best_len = None, math.inf
        for detour in subgoal_rules.candidates(obstacle, np.asarray(a), np.asarray(b), margin):
            if not isinstance(detour, Detour):
                continue  # a bare point names no feature to pull along
            chain = detour.points
            if not all(world.in_bounds(q) for q in chain):
                continue
            inserted = _elements(world, [a, *chain, b], [None, *detour.keys, None], margin)[1:-1]
            trial = (
                [copy.copy(e) for e in elements[: k_from + 1]]
                + inserted
                + [copy.copy(e) for e in elements[k_to:]]
            )
            _sweep(trial, sweeps, rel_tol)
            length = _length(_flatten(trial))
            if length < best_len and check.free(_flatten(trial)):
                best, best_len = trial, length
        if best is None:
            # Nothing free in one step: take the first alternative and let the next round go on.
            return None
        elements = best
    return elements if check.free(_flatten(elements)) else None


def pull_taut(
    world, path: Array, keys: list, margin: float, sweeps: int = 40, rel_tol: float = 1e-9
) -> Array | None:
    """The shortest path through the sequence of features, certified by `world`; None when it is not free.

    Where the taut path runs into an obstacle the search's sequence did not
    name, that obstacle's way round is inserted (`_repair`). A single vertex
    (an edge point, or one that is no feature: a cone's apex, a plain point)
    may pin the string where it is not needed; each is dropped in turn when
    its neighbours see each other and the path pulled taut without it is free
    and shorter (the shortcut, at the level of features). Segments are
    checked with the clearance raised by half the sub-goal margin's epsilon,
    as `planner.refine.tighten` does.
    """
    clearance = world.clearance + 0.5 * max(margin - world.clearance, 0.0)
    elements = _elements(world, path, keys, margin)
    _sweep(elements, sweeps, rel_tol)
    check = _Checker(world, clearance)
    repaired = _repair(world, check, elements, margin, sweeps, rel_tol)
    if repaired is None or _length(_flatten(repaired)) > _length([tuple(p) for p in path]):
        return None  # no better than the path given: the caller's checked tightening works from that
    elements = repaired
    best = np.array(_flatten(elements))
    length = _length(_flatten(elements))
    k = 1
    while k < len(elements) - 1:
        if isinstance(elements[k], (_Edge, _Fixed, _Rim)) and len(elements[k].points) == 1:
            a = next(e.points[-1] for e in reversed(elements[:k]) if e.points)
            c = next(e.points[0] for e in elements[k + 1 :] if e.points)
            # An edge point is only worth a trial when its neighbours see each other; a lone point
            # may sit between two wraps that will see each other once pulled again.
            if isinstance(elements[k], _Fixed) or check.free([a, c]):
                trial = [copy.copy(e) for e in elements[:k] + elements[k + 1 :]]
                _sweep(trial, sweeps, rel_tol)
                pts = _flatten(trial)
                if _length(pts) < length and check.free(pts):
                    elements, best, length = trial, np.array(pts), _length(pts)
                    continue
        k += 1
    return best
