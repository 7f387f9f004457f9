"""A distance-to-goal lower bound that knows the walls: the 2D shortest path round full-height obstacles.

An obstacle whose heights cover the bounds from floor to ceiling cannot be
passed over or under: in the ground track it is a 2D obstacle. Every 3D path
avoids those footprints, so a path from p to the goal G is at least

    h(p) = sqrt(D(p)^2 + (p_z - G_z)^2)

long, D being the 2D shortest distance from p to G round the footprints
(Minkowski's inequality on the path's horizontal and vertical parts). h is a
shortest-path distance, hence consistent, and at least the straight line.
The 3D search (`planner.subgoal.search`) ranks its open list with it where walls
make the straight line a poor guess, as round the paper's Fig. 11 walls.

D comes from a visibility graph: the footprints' vertices (convex, shrunk a
hair so that paths along their edges stay visible), Dijkstra from G once,
then per query the vertex v minimising |p v| + D(v) among those p sees.
Footprints are taken inside the true grown footprint, so h stays a lower
bound: polygons grown by a little less than the clearance (so that their
mitred corners stay inside its rounding), cylinders as inscribed polygons.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field

import numpy as np

from planner.geometry.clip import clip_segment
from planner.memo import memo
from planner.shapes import Box, Cylinder, Prism
from planner.subgoal.helpers3d import grow_polygon

Array = np.ndarray
CIRCLE_SIDES = 8  # inscribed: a bound that is 8 % of the radius weaker, at half the visibility work
MAX_VERTICES = 400  # beyond this the O(V^2) visibility graph costs more than it saves
_SHRINK = 1e-7


@dataclass(frozen=True)
class WallBound:
    """h(p) for one goal; see the module docstring."""

    goal: Array  # (3,)
    polygons: tuple  # per footprint: (xmin, ymin, xmax, ymax, ((nx, ny, h), ...)), plain floats
    reachable: tuple  # (x, y, D(v)) of the vertices from which the goal can be reached, plain floats

    _known: dict = field(default_factory=dict, compare=False, repr=False)  # D by ground point

    def __call__(self, p) -> float:
        dz = float(p[2]) - float(self.goal[2])
        return math.sqrt(self.distance_2d(p) ** 2 + dz * dz)

    def distance_2d(self, p) -> float:
        """D(p); remembered per ground point (an edge's sub-goals at any height share it)."""
        key = (float(p[0]), float(p[1]))
        d = self._known.get(key)
        if d is None:
            d = self._known[key] = self._distance_2d(*key)
        return d

    def _distance_2d(self, px: float, py: float) -> float:
        gx, gy = float(self.goal[0]), float(self.goal[1])
        if self.sees(px, py, gx, gy):
            return math.hypot(gx - px, gy - py)
        hypot = math.hypot
        for via, vx, vy in sorted((hypot(vx - px, vy - py) + dv, vx, vy) for vx, vy, dv in self.reachable):
            if self.sees(px, py, vx, vy):
                return via
        return hypot(gx - px, gy - py)  # p inside a footprint (or walled in): the straight line still bounds

    def sees(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """The segment a-b crosses no footprint's interior (one segment, in plain floats)."""
        dx, dy = bx - ax, by - ay
        sx0, sx1 = (ax, bx) if ax < bx else (bx, ax)
        sy0, sy1 = (ay, by) if ay < by else (by, ay)
        for x0, y0, x1, y1, planes in self.polygons:
            if sx1 < x0 or sx0 > x1 or sy1 < y0 or sy0 > y1:
                continue
            span = clip_segment((h - (nx * ax + ny * ay), nx * dx + ny * dy) for nx, ny, h in planes)
            if span is not None and span[1] - span[0] > 1e-9:
                return False  # through the footprint's interior, not only along its boundary
        return True


def _visible(normals: Array, offsets: Array, a: Array, b: Array) -> Array:
    """Per segment a_i -> b_i: True when it crosses no footprint's interior (Cyrus-Beck, vectorised)."""
    d = b - a
    nx, ny = normals[None, :, :, 0], normals[None, :, :, 1]
    num = offsets[None] - (nx * a[:, 0, None, None] + ny * a[:, 1, None, None])  # (S, P, k)
    den = nx * d[:, 0, None, None] + ny * d[:, 1, None, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    entering = den < 0
    t_lo = np.where(entering, t, -np.inf).max(axis=2)
    t_hi = np.where(den > 0, t, np.inf).min(axis=2)
    outside = ((den == 0) & (num < 0)).any(axis=2)
    lo = np.maximum(t_lo, 0.0)
    hi = np.minimum(t_hi, 1.0)
    blocked = (hi - lo > 1e-9) & ~outside
    return ~blocked.any(axis=1)


def _grown_inside(poly: Array, c: float) -> Array:
    """The convex CCW polygon grown by c * cos(phi_max / 2), phi_max its sharpest exterior angle.

    Every mitred corner then lies within c of the polygon: the result is
    inside the polygon grown by c (rounded corners), with no extra vertices.
    """
    if c <= 0:
        return poly
    e = np.roll(poly, -1, axis=0) - poly
    heading = np.arctan2(e[:, 1], e[:, 0])
    turn = (heading - np.roll(heading, 1)) % (2 * np.pi)  # exterior angle at each vertex

    return grow_polygon(poly, c * float(np.cos(turn.max() / 2)))


def _footprints(obstacles, clearance: float, zmin: float, zmax: float) -> list[Array]:
    out = []
    for o in obstacles:
        if isinstance(o, (Box, Prism)):
            zlo, zhi = o.z_range
            if zlo - clearance <= zmin and zhi + clearance >= zmax:
                out.append(_grown_inside(np.asarray(o.footprint, float), clearance))
        elif isinstance(o, Cylinder):
            zlo, zhi = o.z_range
            if zlo - clearance <= zmin and zhi + clearance >= zmax:
                ang = 2 * math.pi * np.arange(CIRCLE_SIDES) / CIRCLE_SIDES
                r = o.radius + clearance
                out.append(np.column_stack([o.base[0] + r * np.cos(ang), o.base[1] + r * np.sin(ang)]))
    return out


def _half_planes(polys: list[Array]) -> tuple[Array, Array, tuple]:
    """Per footprint: outward unit normals and offsets (n . x <= h inside, shrunk a hair), padded to one size,
    and the same as plain floats with the footprint's bounding box (`WallBound.polygons`)."""
    k = max(len(p) for p in polys)
    rows_all, plain = [], []
    for poly in polys:
        pts = poly.tolist()
        xs, ys = [x for x, _ in pts], [y for _, y in pts]
        shrink = _SHRINK * (1.0 + max(max(map(abs, xs)), max(map(abs, ys))))
        rows = []
        for j in range(len(pts)):
            (x0, y0), (x1, y1) = pts[j], pts[(j + 1) % len(pts)]
            ex, ey = x1 - x0, y1 - y0
            length = math.hypot(ex, ey)
            nx, ny = ey / length, -ex / length
            rows.append((nx, ny, nx * x0 + ny * y0 - shrink))
        plain.append((min(xs), min(ys), max(xs), max(ys), tuple(rows)))
        rows_all.append(rows + [rows[0]] * (k - len(rows)))
    arr = np.array(rows_all)
    return np.ascontiguousarray(arr[:, :, :2]), np.ascontiguousarray(arr[:, :, 2]), tuple(plain)


@dataclass(frozen=True)
class _Graph:
    """The goal-independent part: footprints as half-planes, the vertices where paths may bend, their visibility."""

    normals: Array
    offsets: Array
    polygons: tuple
    vertices: Array  # (V, 2)
    neighbours: tuple  # per vertex, ((other vertex, length), ...) of the pairs that see each other


@memo(64)
def _graph(obstacles: tuple, clearance: float, lo: tuple, hi: tuple) -> _Graph | None:
    polys = _footprints(obstacles, clearance, lo[2], hi[2])
    if not polys:
        return None
    normals, offsets, polygons = _half_planes(polys)
    verts = np.vstack(polys)
    # A vertex inside (or on) another footprint is never where a shortest path bends.
    inside = np.einsum("pkj,vj->vpk", normals, verts) - offsets[None] < 2 * _SHRINK * (
        1.0 + np.abs(verts).max()
    )
    owner = np.repeat(np.arange(len(polys)), [len(p) for p in polys])
    covered = inside.all(axis=2)
    covered[np.arange(len(verts)), owner] = False
    # Outside the bounds no path bends either (segments between points inside stay inside).
    keep = ~covered.any(axis=1) & np.all(
        (verts >= np.asarray(lo[:2])) & (verts <= np.asarray(hi[:2])), axis=1
    )
    verts = verts[keep]
    if len(verts) > MAX_VERTICES:
        return None
    n = len(verts)
    ii, jj = np.triu_indices(n, 1)
    vis = _visible(normals, offsets, verts[ii], verts[jj])
    lengths = np.hypot(*(verts[ii] - verts[jj]).T)
    neighbours: list[list] = [[] for _ in range(n)]
    for i, j, length in zip(ii[vis].tolist(), jj[vis].tolist(), lengths[vis].tolist()):
        neighbours[i].append((j, length))
        neighbours[j].append((i, length))
    return _Graph(normals, offsets, polygons, verts, tuple(map(tuple, neighbours)))


def wall_bound(obstacles, clearance: float, bounds, goal) -> WallBound | None:
    """The bound for `goal`, or None when no obstacle spans floor to ceiling (the straight line is as good).

    The graph of the footprints is memoised by value (`planner.memo`): the
    legs of a mission in one fence world share it, each adds its goal.
    """
    if bounds is None or len(bounds.min) != 3:
        return None
    graph = _graph(
        tuple(obstacles), float(clearance), tuple(map(float, bounds.min)), tuple(map(float, bounds.max))
    )
    if graph is None:
        return None
    goal = np.asarray(goal, float)
    verts = graph.vertices
    n = len(verts)
    g_vis = _visible(graph.normals, graph.offsets, verts, np.repeat(goal[None, :2], n, axis=0))
    dist = np.where(g_vis, np.hypot(*(verts - goal[:2]).T), np.inf).tolist()
    # Dijkstra from the goal on the dense graph (plain floats: a few dozen vertices).
    heap = [(d, i) for i, d in enumerate(dist) if d < math.inf]
    heapq.heapify(heap)
    done = [False] * n
    while heap:
        d, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        for v, w in graph.neighbours[u]:
            if d + w < dist[v]:
                dist[v] = d + w
                heapq.heappush(heap, (dist[v], v))
    reachable = tuple((x, y, d) for (x, y), d in zip(verts.tolist(), dist) if d < math.inf)
    return WallBound(goal, graph.polygons, reachable)
