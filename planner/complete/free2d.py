"""The complete 2D fallback: prove the goal enclosed, or find the path the sub-goal search missed.

The sub-goal search (`planner.subgoal.search`) is fast but not complete: in a
pocket entered from the side it can run out of sub-goals although a path
exists. Before the planner says ``unreachable`` it asks this module, which
works on the free space F = bounds minus the union of the obstacles grown by
the clearance, polygonised twice with shapely:

- **outside** (a superset of every grown obstacle): circles and ellipses as
  the polygons of `sides` tangent lines, polygon corners rounded with arcs
  whose chords are pushed out beyond the true arc (GEOS's round buffer of
  radius c / cos(pi / (2 q)), q = sides / 4 segments a quarter turn). Every path in the
  outside free space keeps the clearance. If start and goal share a
  component there, the shortest path in it is found on its visibility graph
  (reflex ring vertices, bitangent edges, visibility by shapely's exact
  ``covers``, Dijkstra), so the result is at most the polygonisation's
  overhead above the optimum: tan(pi/n) / (pi/n) of a wrapped arc, 0.32 %
  for n = 32.
- **inside** (a subset of every grown obstacle): vertices on the true
  boundary (inscribed polygons, GEOS's round buffer). If start and goal lie
  in different components of the inside free space, they lie in different
  components of F: the enclosure is proved.

The two differ by the sagitta, R (1 / cos(pi / n) - 1) for a grown radius R
(0.48 % of R at n = 32). A gap narrower than that is undecided; the sides are
multiplied by 4 up to `MAX_SIDES` (sagitta 7.5e-5 R), and a gap narrower
than the last sagitta is reported as too narrow to fly (``unreachable``,
naming it), the only ``unreachable`` that is not a proof.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np

from planner.shapes import Circle, Ellipse

Array = np.ndarray

SIDES = 32  # tangent lines per circle or ellipse (and 4 * QUAD arcs per polygon corner turn)
MAX_SIDES = 512
MAX_NODES = 20000  # beyond this many reflex vertices the O(n^2) candidate test is not attempted


@dataclass(frozen=True)
class Fallback:
    """What the fallback decided: a path (start -> goal), or a reason with `proved` or `timeout`."""

    path: Array | None
    reason: str = ""
    proved: bool = False  # the reason is a proof of enclosure
    timeout: bool = False  # the deadline came first
    sides: int = SIDES


def available() -> bool:
    try:
        import shapely  # noqa: F401
    except ImportError:
        return False
    return True


def _tangent_polygon(center, a: float, b: float, yaw_deg: float, sides: int, outside: bool) -> Array:
    """An ellipse's polygon: `sides` tangent lines (outside) or `sides` points on it (inside), CCW."""
    theta = (np.arange(sides) + (0.5 if outside else 0.0)) * 2 * np.pi / sides
    scale = 1.0 / math.cos(math.pi / sides) if outside else 1.0
    local = np.column_stack([a * np.cos(theta), b * np.sin(theta)]) * scale
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center, float)


def grown(obstacle, grow: float, sides: int, outside: bool):
    """A shapely polygon containing (outside) or contained in (inside) the obstacle grown by `grow`."""
    from shapely.geometry import Polygon

    quad = max(2, sides // 4)
    if isinstance(obstacle, Circle):
        r = obstacle.radius + grow
        return Polygon(_tangent_polygon(obstacle.center, r, r, 0.0, sides, outside))
    if isinstance(obstacle, Ellipse):
        base = Polygon(_tangent_polygon(obstacle.center, *obstacle.axes, obstacle.yaw, sides, outside))
    else:
        base = Polygon(np.asarray(obstacle.vertices, float))
    if grow <= 0:
        return base
    if outside:
        # GEOS rounds a fillet's segment count to the nearest integer, so a segment may span up to 1.5
        # quanta (pi / (2 quad)): vertices at grow / cos(pi / (2 quad)) keep every chord outside the arc.
        return base.buffer(grow / math.cos(math.pi / (2 * quad)), quad_segs=quad)
    return base.buffer(grow, quad_segs=quad)


def _free(obstacles, grow: float, bounds_lo, bounds_hi, sides: int, outside: bool):
    from shapely import union_all
    from shapely.geometry import box

    polys = [grown(o, grow, sides, outside) for o in obstacles]
    room = box(*bounds_lo, *bounds_hi)
    if not polys:
        return room
    return room.difference(union_all(polys))


def _component(free, p) -> int:
    """The index of the part of `free` that covers p, -1 when none does."""
    q = _point(p)
    for k, part in enumerate(getattr(free, "geoms", [free])):
        if part.covers(q):
            return k
    return -1


def plan_free2d(
    obstacles,
    clearance: float,
    margin: float,
    bounds_lo,
    bounds_hi,
    start,
    goal,
    deadline: float = math.inf,
    sides: int = SIDES,
) -> Fallback:
    """The shortest path in the outside free space, or the proof that start and goal are separated.

    `margin` (>= 0) grows the outside polygons a little more than the
    clearance, as the sub-goals sit (`planner.pipeline.margin_for`).
    """
    start = tuple(map(float, start[:2]))
    goal = tuple(map(float, goal[:2]))
    lo, hi = tuple(map(float, bounds_lo[:2])), tuple(map(float, bounds_hi[:2]))
    while True:
        outer = _free(obstacles, clearance + margin, lo, hi, sides, True)
        k = _component(outer, start)
        part = getattr(outer, "geoms", [outer])[k] if k >= 0 else None
        if part is not None and part.covers(_point(goal)):
            if time.perf_counter() > deadline:
                return Fallback(None, "the complete fallback ran out of time", timeout=True, sides=sides)
            path = _visibility_path(part, start, goal, deadline)
            if path is None:
                return Fallback(
                    None, "the complete fallback ran out of time or size budget", timeout=True, sides=sides
                )
            return Fallback(path, sides=sides)
        inner = _free(obstacles, clearance, lo, hi, sides, False)
        a, b = _component(inner, start), _component(inner, goal)
        if a < 0 or b < 0 or a != b:
            return Fallback(
                None,
                "start and goal lie in different connected components of the free space (bounds minus "
                f"the obstacles grown by the clearance, polygonised inside them with {sides} sides a turn): "
                "the goal is enclosed",
                proved=True,
                sides=sides,
            )
        if sides * 4 > MAX_SIDES or time.perf_counter() > deadline:
            sagitta = clearance + margin
            return Fallback(
                None,
                "start and goal are joined only through gaps narrower than the polygonisation's sagitta "
                f"({sides} sides a turn, {100 * (1 / math.cos(math.pi / sides) - 1):.4f} % of a grown radius, "
                f"plus a margin of {sagitta - clearance:.2g} m): too narrow to fly",
                sides=sides,
            )
        sides *= 4


def _point(p):
    from shapely.geometry import Point

    return Point(*p)


def _rings(part) -> list[Array]:
    from shapely.geometry.polygon import orient

    part = orient(part, sign=1.0)  # free space on the left of every ring
    return [np.asarray(r.coords, float)[:-1] for r in [part.exterior, *part.interiors]]


def _visibility_path(part, start, goal, deadline: float) -> Array | None:
    """Dijkstra on the visibility graph of `part` (a shapely polygon holding start and goal)."""
    import shapely

    pts, prev, nxt = [], [], []
    for ring in _rings(part):
        if len(ring) < 3:
            continue
        p, n = np.roll(ring, 1, axis=0), np.roll(ring, -1, axis=0)
        turn = (ring[:, 0] - p[:, 0]) * (n[:, 1] - ring[:, 1]) - (ring[:, 1] - p[:, 1]) * (
            n[:, 0] - ring[:, 0]
        )
        keep = turn < 0  # reflex for the free space: a shortest path may bend here
        pts.append(ring[keep])
        prev.append(p[keep])
        nxt.append(n[keep])
    xy = np.vstack([np.array([start, goal]), *pts]) if pts else np.array([start, goal])
    m = len(xy)
    if m > MAX_NODES:
        return None
    pv = np.vstack([np.full((2, 2), np.nan), *prev]) if prev else np.full((2, 2), np.nan)
    nv = np.vstack([np.full((2, 2), np.nan), *nxt]) if nxt else np.full((2, 2), np.nan)
    pu, nu = pv - xy, nv - xy  # each node's ring neighbours, relative to it (NaN for start and goal)
    shapely.prepare(part)
    edges: list[tuple[int, int, float]] = []
    cols = np.arange(m)
    for i0 in range(0, m, 128):
        if time.perf_counter() > deadline:
            return None
        rows = slice(i0, min(m, i0 + 128))
        d = xy[None, :, :] - xy[rows, None, :]
        ok = _tangent(pu[rows, None, :], nu[rows, None, :], d) & _tangent(pu[None], nu[None], d)
        ok &= cols[None, :] > cols[rows, None]
        a, b = np.nonzero(ok)
        if not len(a):
            continue
        a = a + i0
        lines = shapely.linestrings(np.stack([xy[a], xy[b]], axis=1))
        seen = shapely.covers(part, lines)
        lengths = np.hypot(*(xy[b] - xy[a]).T)
        edges.extend(zip(a[seen].tolist(), b[seen].tolist(), lengths[seen].tolist()))
    adj: list[list[tuple[int, float]]] = [[] for _ in range(m)]
    for u, v, w in edges:
        adj[u].append((v, w))
        adj[v].append((u, w))
    dist = [math.inf] * m
    back = [-1] * m
    dist[0] = 0.0
    heap = [(0.0, 0)]
    while heap:
        d0, u = heapq.heappop(heap)
        if d0 > dist[u]:
            continue
        if u == 1:
            break
        for v, w in adj[u]:
            if d0 + w < dist[v]:
                dist[v], back[v] = d0 + w, u
                heapq.heappush(heap, (d0 + w, v))
    if not math.isfinite(dist[1]):
        return None
    order = [1]
    while order[-1] != 0:
        order.append(back[order[-1]])
    return xy[order[::-1]]


def _tangent(pu: Array, nu: Array, d: Array) -> Array:
    """The line along d through a node leaves both its ring neighbours (pu, nu: relative) on one side.

    A shortest path bends only where its line is tangent to the obstacle; start and goal (NaN
    neighbours) pass always.
    """
    sp = d[..., 0] * pu[..., 1] - d[..., 1] * pu[..., 0]
    sn = d[..., 0] * nu[..., 1] - d[..., 1] * nu[..., 0]
    return ~(sp * sn < -1e-24 * (np.abs(d[..., 0]) + np.abs(d[..., 1])) ** 4 - 1e-300) | np.isnan(sp)
