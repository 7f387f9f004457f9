"""The complete 2D fallback: prove the goal enclosed, or find the path the sub-goal search missed.

The sub-goal search (`planner.subgoal.search`) is fast but not complete: in a
pocket entered from the side it can run out of sub-goals although a path
exists. Before the planner says ``unreachable`` it asks this module, which
works on the free space F = bounds minus the union of the obstacles grown by
the clearance, polygonised twice with shapely:

- **outside** (a superset of every grown obstacle): circles and ellipses
  (grown: the ellipse's supporting lines moved out by the clearance) as the
  polygons of `sides` tangent lines, polygon corners rounded with arcs
  whose chords are pushed out beyond the true arc (GEOS's round buffer of
  radius c / cos(pi / (2 q)), q = sides / 4 segments a quarter turn). Every path in the
  outside free space keeps the clearance. If start and goal share a
  component there, the shortest path in it is found on its visibility graph
  (reflex ring vertices, bitangent edges, visibility by shapely's exact
  ``covers``; A* generating and checking edges lazily, `_visibility_path`),
  so the result is at most the polygonisation's overhead above the
  optimum: tan(pi/n) / (pi/n) of a wrapped arc, 0.32 % for n = 32.
- **inside** (a subset of every grown obstacle): vertices on the true
  boundary (inscribed polygons, GEOS's round buffer). If start and goal lie
  in different components of the inside free space, they lie in different
  components of F: the enclosure is proved.

The two differ by the sagitta, R (1 / cos(pi / n) - 1) for a grown radius R
(0.48 % of R at n = 32). A gap narrower than that is undecided; the sides are
multiplied by 4 up to `MAX_SIDES` (sagitta 7.5e-5 R), and a gap narrower
than the last sagitta is reported as too narrow to fly (``unreachable``,
naming it), the only ``unreachable`` that is not a proof.

`shortest_free2d` is the same shortest path without the proof, for the
search's competitor (`planner.complete.fallback.competitor`): only paths
shorter than a given length, over the obstacles a caller picks.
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
MAX_NODES = 20000  # beyond this many reflex vertices the visibility graph (O(n) per closed node) is not tried


@dataclass(frozen=True)
class Fallback:
    """What the fallback decided: a path (start -> goal), or a reason with `proved` or `timeout`."""

    path: Array | None
    reason: str = ""
    proved: bool = False  # the reason is a proof of enclosure
    timeout: bool = False  # the deadline came first
    sides: int = SIDES
    cells: int = 0  # the cells of the 3D grid that decided (planner.complete.grid3d)


def available() -> bool:
    try:
        import shapely  # noqa: F401
    except ImportError:
        return False
    return True


def _tangent_polygon(
    center, a: float, b: float, yaw_deg: float, sides: int, outside: bool, grow: float = 0.0
) -> Array:
    """The polygon of an ellipse grown by `grow`, CCW, from `sides` normal directions.

    Outside: the intersections of consecutive supporting lines (normals
    2 pi k / sides + pi / sides, each line at the support distance plus
    `grow`), a polygon containing the grown ellipse. Inside: its boundary
    points with normals 2 pi k / sides, a polygon inside it. A grown
    ellipse is not an ellipse; its supporting lines and boundary points are
    still those of the ellipse moved by `grow` along the normal, so no
    buffering (which would double the vertices) is needed.
    """
    phi = (np.arange(sides) + (0.5 if outside else 0.0)) * 2 * np.pi / sides
    nx, ny = np.cos(phi), np.sin(phi)
    support = np.sqrt((a * nx) ** 2 + (b * ny) ** 2)
    if outside:
        # consecutive lines n_k . x = s_k meet where x solves a 2 x 2 system
        s = support + grow
        nx2, ny2, s2 = np.roll(nx, -1), np.roll(ny, -1), np.roll(s, -1)
        det = nx * ny2 - ny * nx2
        local = np.column_stack([(s * ny2 - s2 * ny) / det, (nx * s2 - nx2 * s) / det])
    else:
        local = np.column_stack([a * a * nx / support + grow * nx, b * b * ny / support + grow * ny])
    c, s_ = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return local @ np.array([[c, s_], [-s_, c]]) + np.asarray(center, float)


def grown(obstacle, grow: float, sides: int, outside: bool):
    """A shapely polygon containing (outside) or contained in (inside) the obstacle grown by `grow`."""
    from shapely.geometry import Polygon

    quad = max(2, sides // 4)
    if isinstance(obstacle, Circle):
        r = obstacle.radius
        return Polygon(_tangent_polygon(obstacle.center, r, r, 0.0, sides, outside, grow))
    if isinstance(obstacle, Ellipse):
        return Polygon(_tangent_polygon(obstacle.center, *obstacle.axes, obstacle.yaw, sides, outside, grow))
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
            if not isinstance(path, np.ndarray):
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


def shortest_free2d(
    obstacles,
    clearance: float,
    margin: float,
    bounds_lo,
    bounds_hi,
    start,
    goal,
    bound: float = math.inf,
    deadline: float = math.inf,
    sides: int = SIDES,
) -> Array | None:
    """The shortest path in the outside free space if it is shorter than `bound`, else None.

    The competitor of a found path (`planner.complete.fallback.competitor`):
    no proof and no refinement of the sides, only `_visibility_path` with
    entries ranked `bound` or more dropped, None also when start and goal
    are apart in the outside free space or the deadline comes first.
    """
    start = tuple(map(float, start[:2]))
    goal = tuple(map(float, goal[:2]))
    lo, hi = tuple(map(float, bounds_lo[:2])), tuple(map(float, bounds_hi[:2]))
    outer = _free(obstacles, clearance + margin, lo, hi, sides, True)
    k = _component(outer, start)
    part = getattr(outer, "geoms", [outer])[k] if k >= 0 else None
    if part is None or not part.covers(_point(goal)):
        return None
    path = _visibility_path(part, start, goal, deadline, bound)
    return path if isinstance(path, np.ndarray) else None


def _point(p):
    from shapely.geometry import Point

    return Point(*p)


def _rings(part) -> list[Array]:
    from shapely.geometry.polygon import orient

    part = orient(part, sign=1.0)  # free space on the left of every ring
    return [np.asarray(r.coords, float)[:-1] for r in [part.exterior, *part.interiors]]


def _visibility_path(part, start, goal, deadline: float, bound: float = math.inf) -> Array | None | str:
    """The shortest path in `part` (a shapely polygon holding start and goal) on its visibility graph.

    A* from the start with the straight-line heuristic over the reflex ring
    vertices, edges generated and checked lazily: a node closed at cost g
    lists the nodes w its bitangents may reach (the tangency test below,
    vectorised over every node), ranked by g + |u w| + |w goal|; the list is
    checked with shapely's exact ``covers`` a batch at a time as its best
    entry comes to the top of the open list. A* with a consistent
    heuristic closes every node at its shortest distance, so an edge is
    checked only when its rank is below the goal's final cost: the graph is
    never built whole. Entries ranked `bound` or more are dropped (a
    competitor that must beat a known length).

    Returns the path, None when no path shorter than `bound` exists, or
    ``"timeout"`` when the deadline came first.
    """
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
        return "timeout"
    pv = np.vstack([np.full((2, 2), np.nan), *prev]) if prev else np.full((2, 2), np.nan)
    nv = np.vstack([np.full((2, 2), np.nan), *nxt]) if nxt else np.full((2, 2), np.nan)
    pu, nu = pv - xy, nv - xy  # each node's ring neighbours, relative to it (NaN for start and goal)
    h = np.hypot(xy[:, 0] - xy[1, 0], xy[:, 1] - xy[1, 1])
    shapely.prepare(part)
    closed = np.zeros(m, bool)
    back = np.full(m, -1)
    g = np.full(m, math.inf)
    lists: dict[int, tuple[Array, Array]] = {}  # node -> (candidate nodes, their ranks), best first
    heap: list[tuple[float, int, int, int]] = []  # (rank, kind, node, parent or list position)
    VERIFIED, LISTED = 0, 1

    def close(u: int, cost: float, parent: int) -> None:
        closed[u], g[u], back[u] = True, cost, parent
        d = xy - xy[u]
        ok = _tangent(pu[u], nu[u], d) & _tangent(pu, nu, d) & ~closed
        cand = np.flatnonzero(ok)
        rank = cost + np.hypot(d[cand, 0], d[cand, 1]) + h[cand]
        keep = rank < bound
        cand, rank = cand[keep], rank[keep]
        order = np.argsort(rank, kind="stable")
        if len(order):
            lists[u] = (cand[order], rank[order])
            heapq.heappush(heap, (float(rank[order[0]]), LISTED, u, 0))

    close(0, 0.0, -1)
    pops = 0
    while heap:
        pops += 1
        if pops % 32 == 0 and time.perf_counter() > deadline:
            return "timeout"
        rank, kind, u, pos = heapq.heappop(heap)
        if kind == VERIFIED:  # u reached from `pos` along a checked edge
            if closed[u]:
                continue
            if u == 1:
                back[1] = pos
                break
            close(u, rank - float(h[u]), pos)
            continue
        cand, ranks = lists[u]
        stop = min(len(cand), pos + max(8, pos))  # batches of 8, 8, 16, 32, ...: few checks wasted
        batch = np.arange(pos, stop)
        batch = batch[~closed[cand[batch]]]
        if len(batch):
            ends = xy[cand[batch]]
            lines = shapely.linestrings(np.stack([np.broadcast_to(xy[u], ends.shape), ends], axis=1))
            for i in batch[shapely.covers(part, lines)].tolist():
                heapq.heappush(heap, (float(ranks[i]), VERIFIED, int(cand[i]), u))
        if stop < len(cand):
            heapq.heappush(heap, (float(ranks[stop]), LISTED, u, stop))
        else:
            del lists[u]
    else:
        return None
    order = [1]
    while order[-1] != 0:
        order.append(int(back[order[-1]]))
    return xy[order[::-1]]


def _tangent(pu: Array, nu: Array, d: Array) -> Array:
    """The line along d through a node leaves both its ring neighbours (pu, nu: relative) on one side.

    A shortest path bends only where its line is tangent to the obstacle; start and goal (NaN
    neighbours) pass always.
    """
    sp = d[..., 0] * pu[..., 1] - d[..., 1] * pu[..., 0]
    sn = d[..., 0] * nu[..., 1] - d[..., 1] * nu[..., 0]
    return ~(sp * sn < -1e-24 * (np.abs(d[..., 0]) + np.abs(d[..., 1])) ** 4 - 1e-300) | np.isnan(sp)
