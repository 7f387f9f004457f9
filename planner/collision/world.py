"""The collision world: every obstacle of a scene in one fcl broadphase manager.

Built once per scene. A path segment is checked as an ``fcl.Capsule`` of
radius ``clearance`` (exactly the disc or ball swept along it); a turn arc as
a chain of such capsules. fcl stays behind this module: callers see points,
segments, obstacle indices and `Hit`s.

>>> from planner.shapes import Circle
>>> world = CollisionWorld([Circle((5.0, 0.0), 1.0)], clearance=0.5, dim=2)
>>> world.segment_free((0, 0), (10, 0)), world.segment_free((0, 2), (10, 2))
(False, True)
>>> float(round(world.first_hit((0, 0), (10, 0)).point[0], 6))
3.5
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import fcl
import numpy as np

from planner.collision.fcl_shapes import fcl_geometry
from planner.geometry.clip import slab_span
from planner.geometry.entry import entry_parameter
from planner.shapes import Circle, Ellipse, Obstacle, Polygon, Rectangle

Array = np.ndarray

# fcl's capsules and spheres need a positive radius; with clearance 0 a path
# may touch an obstacle, and this radius is far below every tolerance used.
_MIN_RADIUS = 1e-7
_REQUEST_FIRST = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
_REQUEST_ALL = fcl.CollisionRequest(num_max_contacts=100000, enable_contact=False)


@dataclass(frozen=True)
class Hit:
    """Where a segment first enters an obstacle grown by the clearance."""

    index: int  # into the world's obstacle tuple (the scene's order)
    t: float  # entry parameter along a -> b, 0..1
    point: Array


def _quaternion_z_to(ux: float, uy: float, uz: float) -> Array:
    """Unit quaternion (w, x, y, z) turning the z axis onto the unit vector u.

    Plain float arithmetic: this runs once per segment query, where numpy's
    per-call overhead used to dominate.
    """
    w = 1.0 + uz
    if w < 1e-12:  # u = -z: half a turn about x
        return np.array([0.0, 1.0, 0.0, 0.0])
    n = math.sqrt(w * w + uy * uy + ux * ux)
    return np.array([w / n, -uy / n, ux / n, 0.0])


def obstacle_boxes(obstacles: Sequence[Obstacle], dim: int) -> tuple[Array, Array]:
    """Every obstacle's axis-aligned box as (n, dim) lo and hi arrays, the 2D shapes vectorised by kind.

    The same boxes as each shape's ``aabb()``; the per-shape calls cost most of a
    10,000-obstacle plan's set-up.
    """
    n = len(obstacles)
    lo, hi = np.empty((n, dim)), np.empty((n, dim))
    groups: dict[type, list[int]] = {}
    for i, o in enumerate(obstacles):
        groups.setdefault(type(o), []).append(i)
    for kind, idx in groups.items():
        items: list[Any] = [obstacles[i] for i in idx]  # one class per group
        if kind is Circle:
            c = np.array([o.center for o in items], float)
            r = np.array([o.radius for o in items], float)[:, None]
            lo[idx], hi[idx] = c - r, c + r
        elif kind in (Ellipse, Rectangle):
            c = np.array([o.center for o in items], float)
            t = np.radians([o.yaw for o in items])
            ct, st = np.abs(np.cos(t)), np.abs(np.sin(t))
            if kind is Ellipse:
                a, b = np.array([o.axes for o in items], float).T
                ext = np.column_stack([np.hypot(a * ct, b * st), np.hypot(a * st, b * ct)])
            else:
                w, h = 0.5 * np.array([o.size for o in items], float).T
                ext = np.column_stack([w * ct + h * st, w * st + h * ct])
            lo[idx], hi[idx] = c - ext, c + ext
        elif kind is Polygon:
            for i, o in zip(idx, items):
                xs, ys = zip(*o.points)
                lo[i], hi[i] = (min(xs), min(ys)), (max(xs), max(ys))
        else:
            for i, o in zip(idx, items):
                a, b = o.aabb()
                lo[i], hi[i] = a[:dim], b[:dim]
    return lo, hi


class CollisionWorld:
    """Point, segment and path queries against convex obstacles grown by a clearance."""

    def __init__(
        self, obstacles: Sequence[Obstacle], clearance: float, dim: int, bounds=None, lazy: bool | None = None
    ):
        self.obstacles = tuple(obstacles)
        self.clearance = float(clearance)
        self.dim = dim
        self.bounds = bounds
        self.checks = 0  # fcl broadphase queries made, for PlanResult stats
        self._geom_index: dict[int, int] = {}
        # Up to `LAZY_FCL_ABOVE` obstacles: one fcl broadphase manager over all of them. Beyond, the
        # fcl solids are made on first use and a query asks fcl about the obstacles whose box its box
        # meets (`_candidates`): a 10,000-obstacle plan touches a few hundred of them.
        self._lazy = len(self.obstacles) > LAZY_FCL_ABOVE if lazy is None else bool(lazy)
        self._objects: list = [None] * len(self.obstacles)
        self._manager = None
        self._candidate_grid: _BoxGrid | None = None
        if not self._lazy:
            for i in range(len(self.obstacles)):
                self._object(i)
            self._manager = fcl.DynamicAABBTreeCollisionManager()
            if self._objects:
                self._manager.registerObjects(self._objects)
            self._manager.setup()
        # Every shape with an exact entry: first_hit needs no fcl query (see _first_hit_exact).
        self._all_exact = all(getattr(o, "segment_entry", None) is not None for o in self.obstacles)
        self._boxes: tuple[Array, Array] | None = None  # see _grown_boxes
        self._grown: dict[float, tuple[Array, Array]] = {}  # clearance -> grown boxes (d, n)
        self._slack = 0.0  # rounding slack of the grown boxes, set with _boxes
        self._grown_py: dict = {}  # see _grown_lists
        self._grids: dict = {}  # see _grid
        self._exact_queries = 0
        self._bounds_lh = (
            None
            if bounds is None
            else tuple((float(lo), float(hi)) for lo, hi in zip(bounds.min, bounds.max))
        )

    @classmethod
    def from_scene(cls, scene) -> CollisionWorld:
        return cls(scene.obstacles, scene.vehicle.clearance, scene.dim, scene.bounds)

    # ------------------------------------------------------------ helpers

    def _lift(self, p) -> Array:
        p = np.asarray(p, float)
        return np.array([p[0], p[1], 0.0]) if self.dim == 2 else p[:3].copy()

    def _object(self, i: int) -> fcl.CollisionObject:
        """Obstacle i's fcl object, made on first use."""
        obj = self._objects[i]
        if obj is None:
            geom, tf = fcl_geometry(self.obstacles[i])
            self._geom_index[id(geom)] = i
            obj = self._objects[i] = fcl.CollisionObject(geom, tf)
        return obj

    def _candidates(self, lo: list, hi: list):
        """Obstacles whose box (padded by the rounding slack) meets the box lo..hi (the world's dim)."""
        blo, bhi = self._grown_lists(0.0)
        if self._candidate_grid is None:
            self._candidate_grid = _BoxGrid(*self._grown_boxes(0.0), self._slack)
        near = self._candidate_grid.near(lo, hi)
        if near is None:
            glo, ghi = self._grown_boxes(0.0)
            ok = np.ones(glo.shape[1], bool)
            for k in range(self.dim):
                ok &= (glo[k] <= hi[k]) & (ghi[k] >= lo[k])
            near = ok.nonzero()[0].tolist()
        dims = range(self.dim)
        return [i for i in near if all(blo[i][k] <= hi[k] and bhi[i][k] >= lo[k] for k in dims)]

    def _query(
        self, geom: fcl.CollisionGeometry, tf: fcl.Transform, first_only: bool, lo: Array, hi: Array
    ) -> set[int]:
        """The obstacles the solid `geom` at `tf` touches (lo..hi: a box round it, in 3D)."""
        self.checks += 1
        if not self.obstacles:
            return set()
        query = fcl.CollisionObject(geom, tf)
        found: set[int] = set()
        if self._manager is None:
            pad = 1e-9 * (1.0 + float(np.abs(lo).max()) + float(np.abs(hi).max()))
            for i in self._candidates((lo - pad).tolist(), (hi + pad).tolist()):
                if fcl.collide(query, self._object(i), _REQUEST_FIRST, fcl.CollisionResult()):
                    found.add(i)
                    if first_only:
                        break
            return found
        data = fcl.CollisionData(request=_REQUEST_FIRST if first_only else _REQUEST_ALL)
        self._manager.collide(query, data, fcl.defaultCollisionCallback)
        for contact in data.result.contacts:
            for g in (contact.o1, contact.o2):
                index = self._geom_index.get(id(g))
                if index is not None:
                    found.add(index)
        return found

    def _segment_query(self, a, b, clearance: float | None, first_only: bool) -> set[int]:
        radius = max(self.clearance if clearance is None else clearance, _MIN_RADIUS)
        pa, pb = self._lift(a), self._lift(b)
        dx, dy, dz = float(pb[0] - pa[0]), float(pb[1] - pa[1]), float(pb[2] - pa[2])
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        lo, hi = np.minimum(pa, pb) - radius, np.maximum(pa, pb) + radius
        if length < 1e-12:
            return self._query(fcl.Sphere(radius), fcl.Transform(pa), first_only, lo, hi)
        tf = fcl.Transform(_quaternion_z_to(dx / length, dy / length, dz / length), (pa + pb) * 0.5)
        return self._query(fcl.Capsule(radius, length), tf, first_only, lo, hi)

    def in_bounds(self, p, tol: float = 1e-9) -> bool:
        if self._bounds_lh is None:
            return True
        for x, (lo, hi) in zip(p, self._bounds_lh):
            if not lo - tol <= x <= hi + tol:
                return False
        return True

    # ------------------------------------------------------------ queries

    def point_free(self, p, clearance: float | None = None) -> bool:
        """Inside the bounds and at least `clearance` from every obstacle."""
        if not self.in_bounds(p):
            return False
        radius = max(self.clearance if clearance is None else clearance, _MIN_RADIUS)
        q = self._lift(p)
        return not self._query(fcl.Sphere(radius), fcl.Transform(q), True, q - radius, q + radius)

    def segment_free(self, a, b, clearance: float | None = None) -> bool:
        """The capsule swept from a to b touches no obstacle, and both ends lie in the bounds."""
        if not (self.in_bounds(a) and self.in_bounds(b)):
            return False
        return not self._segment_query(a, b, clearance, True)

    def segment_hits(self, a, b, clearance: float | None = None) -> list[int]:
        """Indices of every obstacle the capsule from a to b touches."""
        return sorted(self._segment_query(a, b, clearance, False))

    def path_free(self, path: Iterable, clearance: float | None = None) -> bool:
        pts = [np.asarray(p, float) for p in path]
        if len(pts) == 1:
            return self.point_free(pts[0], clearance)
        return all(self.segment_free(a, b, clearance) for a, b in zip(pts, pts[1:]))

    def first_hit(self, a, b, clearance: float | None = None) -> Hit | None:
        """The obstacle the segment a -> b enters first (grown by clearance), and where.

        Candidates come from the broadphase. Shapes with an exact
        ``segment_entry(a, b, margin)`` (circles, spheres, 2D polygons) answer
        analytically; the others are refined by sampling in the order in which
        the segment reaches their bounding boxes, stopping once no box starts
        before the best entry found. When every obstacle has an exact entry
        (all 2D shapes, spheres) no fcl query is needed: see `_first_hit_exact`.
        """
        c = self.clearance if clearance is None else clearance
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        if self._all_exact:
            return self._first_hit_exact(a, b, c)
        spans = []
        for index in self._segment_query(a, b, clearance, False):
            obstacle = self.obstacles[index]
            exact = getattr(obstacle, "segment_entry", None)
            if exact is not None:
                t = exact(a, b, c)
                if t is not None:
                    spans.append((t, t, index))
                continue
            lo, hi = obstacle.aabb()
            span = slab_span(a, b, lo[: len(a)] - c, hi[: len(a)] + c)
            if span is not None:
                spans.append((span[0], span[1], index))
        best: Hit | None = None
        for t0, t1, index in sorted(spans):
            if best is not None and t0 > best.t:
                break
            if t0 == t1 and getattr(self.obstacles[index], "segment_entry", None) is not None:
                t = t0
            else:
                t = entry_parameter(self.obstacles[index], a, b, c, t0, t1)
            if t is not None and (best is None or t < best.t):
                best = Hit(index, t, a + t * (b - a))
        return best

    def grown_boxes(self, clearance: float | None = None) -> tuple[Array, Array]:
        """Every obstacle's bounding box grown by `clearance` (the world's by default): (n, d) lo and hi."""
        lo, hi = self._grown_boxes(self.clearance if clearance is None else float(clearance))
        return lo.T, hi.T

    def _grown_boxes(self, c: float) -> tuple[Array, Array]:
        """Every obstacle's bounding box grown by c (plus rounding slack) as two (d, n) arrays.

        Built on first use and kept for the world's own clearance, which is
        what the search asks for every time.
        """
        if self._boxes is None:
            lo, hi = obstacle_boxes(self.obstacles, self.dim)
            self._boxes = (lo, hi)
            self._slack = 1e-9 * (1.0 + max(float(np.abs(lo).max()), float(np.abs(hi).max())))
            self._grown = {}
        grown = self._grown.get(c)
        if grown is None:
            pad = c + self._slack
            grown = (
                np.ascontiguousarray((self._boxes[0] - pad).T),
                np.ascontiguousarray((self._boxes[1] + pad).T),
            )
            self._grown[c] = grown
        return grown

    def _grown_lists(self, c: float) -> tuple[list, list]:
        """The grown boxes of `_grown_boxes` as per-obstacle tuples of floats (lo, hi), for scalar slab tests."""
        lists = self._grown_py.get(c)
        if lists is None:
            lo, hi = self._grown_boxes(c)
            lists = ([tuple(col) for col in lo.T.tolist()], [tuple(col) for col in hi.T.tolist()])
            self._grown_py[c] = lists
        return lists

    def _grid(self, c: float) -> _BoxGrid | None:
        """The cell grid for clearance c, built once the world has answered `_GRID_AFTER` segments."""
        grid = self._grids.get(c)
        if grid is None:
            self._exact_queries += 1
            if self._exact_queries <= _GRID_AFTER:
                return None  # a short query life: the per-segment vectorised test is cheaper than a grid
            lo, hi = self._grown_boxes(c)
            grid = self._grids[c] = _BoxGrid(lo, hi, self._slack)
        return grid

    def _exact_hits(self, a: Array, b: Array, c: float, stop_at_first: bool) -> list[Hit | None]:
        """Per segment a[j] -> b[j] (arrays (m, d)): its first hit from the shapes' exact entries.

        An fcl broadphase query with every contact costs up to a millisecond
        on a long segment through 1000 obstacles, and its answer was only a
        filter: the exact entries decide. A segment's candidate obstacles are
        those whose grown box (padded by the boxes' rounding slack, so every
        pair the slab test below accepts is kept) overlaps the segment's
        bounding box: from a uniform grid over the boxes for a short segment
        (the hull edges most queries are), from one vectorised test of every
        box for a long one. A scalar slab test gives each candidate's box
        entry, and the segment asks its shapes in the order of box entry,
        stopping once no box starts before the best entry found. That is the
        same first hit as asking every shape (or an earlier one, never a
        later or missing one: a shape the exact entry says is entered lies in
        its grown box). With `stop_at_first` the list ends at the first
        segment that hits.
        """
        m = len(a)
        out: list[Hit | None] = []
        if not self.obstacles:
            self.checks += m
            return [None] * m
        grid = self._grid(c)
        lo_l, hi_l = self._grown_lists(c) if grid is not None else ([], [])
        pad = self._slack if grid is not None else 0.0
        obstacles = self.obstacles
        a_l, b_l = a.tolist(), b.tolist()
        for j in range(m):
            self.checks += 1
            near = None
            if grid is not None:
                pj, qj = a_l[j], b_l[j]
                smin = [min(u, v) - pad for u, v in zip(pj, qj)]
                smax = [max(u, v) + pad for u, v in zip(pj, qj)]
                near = grid.near(smin, smax)
            spans = []
            if near is None:  # no grid yet, or a long segment: every box at once
                spans = self._row_spans(a[j], b[j], c)
            else:
                for index in near:
                    lo_i, hi_i = lo_l[index], hi_l[index]
                    for lk, hk, s0, s1 in zip(lo_i, hi_i, smin, smax):
                        if lk > s1 or hk < s0:
                            break
                    else:
                        t0 = _box_entry(pj, qj, lo_i, hi_i)
                        if t0 is not None:
                            spans.append((t0, index))
            best: Hit | None = None
            if spans:
                spans.sort()
                best_t = 0.0
                aj, bj = a[j], b[j]
                for t0, index in spans:
                    if best is not None and t0 > best_t:
                        break
                    t = obstacles[index].segment_entry(aj, bj, c)
                    if t is not None and (best is None or t < best_t):
                        best = Hit(index, t, aj + t * (bj - aj))
                        best_t = t
            out.append(best)
            if best is not None and stop_at_first:
                break
        return out

    def _row_spans(self, a: Array, b: Array, c: float) -> list[tuple[float, int]]:
        """(box entry, index) of every grown box the segment a -> b crosses: one vectorised slab test.

        An axis the segment does not move along gives -inf..inf inside the
        slab and an empty (or NaN, never accepted) interval outside it.
        Per-axis columns: reducing (n, 2) arrays along their short axis cost
        more than the arithmetic.
        """
        lo, hi = self._grown_boxes(c)
        d = b - a
        t0, t1 = np.zeros(lo.shape[1]), np.ones(lo.shape[1])  # the segment's own 0..1
        with np.errstate(divide="ignore", invalid="ignore"):
            for k in range(lo.shape[0]):
                inv = 1.0 / d[k] if d[k] != 0.0 else math.copysign(math.inf, d[k])
                u = (lo[k] - a[k]) * inv
                v = (hi[k] - a[k]) * inv
                t0 = np.maximum(t0, np.minimum(u, v))
                t1 = np.minimum(t1, np.maximum(u, v))
        crossed = (t0 <= t1).nonzero()[0]
        return list(zip(t0[crossed].tolist(), crossed.tolist()))

    def _first_hit_exact(self, a: Array, b: Array, c: float) -> Hit | None:
        """first_hit from the shapes' exact entries (see `_exact_hits`); no fcl query."""
        dim = self.dim
        return self._exact_hits(a[None, :dim], b[None, :dim], c, True)[0]

    def first_hit_chain(self, points, clearance: float | None = None) -> tuple[int, Hit] | None:
        """The first segment points[j] -> points[j + 1] of a polyline that enters an obstacle, and its hit.

        `(j, hit)` with `hit` exactly what `first_hit(points[j], points[j + 1])`
        returns; None when every segment is free. In a world of exact shapes
        the segments share one vectorised bounding-box test, which is what a
        chain of hull vertices costs the search instead of one numpy pass per
        vertex; otherwise the segments are asked one by one.
        """
        c = self.clearance if clearance is None else clearance
        pts = np.asarray(points, float)
        if len(pts) < 2:
            return None
        if self._all_exact:
            pts = pts[:, : self.dim]
            hits = self._exact_hits(pts[:-1], pts[1:], c, True)
            return (len(hits) - 1, hits[-1]) if hits[-1] is not None else None
        for j in range(len(pts) - 1):
            hit = self.first_hit(pts[j], pts[j + 1], clearance)
            if hit is not None:
                return j, hit
        return None

    def first_hits(self, starts, ends, clearance: float | None = None) -> list[Hit | None]:
        """`first_hit(starts[j], ends[j])` for every j: one vectorised bounding-box test in a world of exact shapes."""
        c = self.clearance if clearance is None else clearance
        a = np.asarray(starts, float).reshape(len(starts), -1)
        b = np.asarray(ends, float).reshape(len(ends), -1)
        if self._all_exact and len(a):
            return self._exact_hits(a[:, : self.dim], b[:, : self.dim], c, False)
        return [self.first_hit(p, q, clearance) for p, q in zip(a, b)]


LAZY_FCL_ABOVE = 1000  # obstacles beyond which fcl solids are made on first use (see CollisionWorld.__init__)
_GRID_AFTER = 8  # exact first-hit batches a world answers before it builds its cell grid


class _BoxGrid:
    """A uniform grid over the boxes' first two axes: per cell, the boxes that overlap it.

    A query lists the boxes of the cells a segment's bounding box covers (a
    superset of the boxes that bounding box overlaps: cell indices are
    monotone in the coordinates), or None when it covers more than
    `MAX_CELLS` cells and a vectorised test of every box is cheaper. A cell's
    list is made on its first query (a search touches few cells).
    """

    MAX_CELLS = 16

    def __init__(self, lo: Array, hi: Array, pad: float):
        """`lo`, `hi`: the grown boxes as (d, n) arrays; `pad` widens each box for the cell ranges."""
        n = lo.shape[1]
        self.x0 = float(lo[0].min()) - pad
        self.y0 = float(lo[1].min()) - pad
        width = float(hi[0].max()) + pad - self.x0
        height = float(hi[1].max()) + pad - self.y0
        size = float(np.median(np.maximum(hi[0] - lo[0], hi[1] - lo[1])))
        cell = max(size, math.sqrt(width * height / n), 1e-9 * (1.0 + width + height))
        self.nx = max(1, min(256, int(width / cell) + 1))
        self.ny = max(1, min(256, int(height / cell) + 1))
        self.sx = self.nx / width if width > 0 else 0.0
        self.sy = self.ny / height if height > 0 else 0.0
        # Each box's cell ranges, by the same formula as `near` (float for float).
        self._ranges = (
            self._cells_of(lo[0] - pad, self.x0, self.sx, self.nx),
            self._cells_of(hi[0] + pad, self.x0, self.sx, self.nx),
            self._cells_of(lo[1] - pad, self.y0, self.sy, self.ny),
            self._cells_of(hi[1] + pad, self.y0, self.sy, self.ny),
        )
        self._cells: dict[int, tuple] = {}

    @staticmethod
    def _cells_of(x: Array, x0: float, scale: float, count: int) -> Array:
        return np.clip(np.floor((x - x0) * scale), 0, count - 1)

    def _cell(self, i: int, j: int) -> tuple:
        key = i * self.ny + j
        members = self._cells.get(key)
        if members is None:
            i_lo, i_hi, j_lo, j_hi = self._ranges
            members = tuple(((i_lo <= i) & (i_hi >= i) & (j_lo <= j) & (j_hi >= j)).nonzero()[0].tolist())
            self._cells[key] = members
        return members

    def near(self, smin: list, smax: list):
        """Boxes in the cells the box smin..smax covers (an iterable of indices), or None when too many cells."""
        x0, y0, sx, sy, nx, ny = self.x0, self.y0, self.sx, self.sy, self.nx, self.ny
        i0 = min(max(math.floor((smin[0] - x0) * sx), 0), nx - 1)
        i1 = min(max(math.floor((smax[0] - x0) * sx), 0), nx - 1)
        j0 = min(max(math.floor((smin[1] - y0) * sy), 0), ny - 1)
        j1 = min(max(math.floor((smax[1] - y0) * sy), 0), ny - 1)
        if (i1 - i0 + 1) * (j1 - j0 + 1) > self.MAX_CELLS:
            return None
        if i0 == i1 and j0 == j1:
            return self._cell(i0, j0)
        out: set = set()
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                out.update(self._cell(i, j))
        return out


def _box_entry(a: list, b: list, lo: tuple, hi: tuple) -> float | None:
    """Where the segment a -> b (float lists) enters the box lo..hi: t0 of the slab test, or None.

    Float for float the arithmetic of a vectorised slab test (1 / d per
    axis, an axis the segment does not move along is inside only strictly
    between its planes, NaN never accepted).
    """
    t0, t1 = 0.0, 1.0
    for ak, bk, lk, hk in zip(a, b, lo, hi):
        dk = bk - ak
        if dk == 0.0:
            if not lk < ak < hk:
                return None
            continue
        inv = 1.0 / dk
        u = (lk - ak) * inv
        v = (hk - ak) * inv
        if u != u or v != v:
            return None
        if u > v:
            u, v = v, u
        if u > t0:
            t0 = u
        if v < t1:
            t1 = v
    return t0 if t0 <= t1 else None
