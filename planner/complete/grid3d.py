"""The complete fallback for general 3D scenes: a uniform grid, refined where undecided.

The bounds are cut into equal cells, each classified against the obstacles
grown by the clearance c (the proof) and by the margin m >= c (the path):

- FREE: every point of the cell is farther than m from every obstacle
  (the centre's distance exceeds m plus half the cell's diagonal);
- BLOCKED: every point of the cell is nearer than c to one obstacle (the
  centre's signed distance plus half the diagonal is below c): no path of
  the vehicle touches it;
- MIXED: the rest.

The shapes of `EXACT` give an exact signed distance outside and one never
deeper than the truth inside (the cone's counts its axis), so both tests
are sound by the distance's Lipschitz bound; any other shape is bounded
from below by its box and is never BLOCKED. Cells are closed: a continuous
path of the vehicle lies in the cells that are not BLOCKED, and passes from
one to the next through a shared face, edge or corner. So when start and
goal lie in different 26-connected components of the cells that are not
BLOCKED, the goal is enclosed: a proof at that resolution. The segment
between the centres of two 26-adjacent FREE cells lies in their union, so a
26-connected chain of FREE cells is a path; start and goal join nearby FREE
centres by segments the collision world checks, and the chain is pulled
taut by checked segments and tightened by checked slides
(`planner.refine.tighten`). Otherwise every cell is halved (the children of a
FREE or BLOCKED cell inherit its class; only MIXED cells are classified
again) until `MAX_CELLS` or the deadline, which is reported as a timeout.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from itertools import product

import numpy as np

from planner.collision import CollisionWorld
from planner.collision.world import obstacle_boxes
from planner.complete.free2d import Fallback
from planner.refine.tighten import tighten_path
from planner.shapes import Box, Cone, Cylinder, Ellipsoid, Prism, Sphere

Array = np.ndarray

FREE, MIXED, BLOCKED = 0, 1, 2
EXACT = (Box, Prism, Sphere, Ellipsoid, Cylinder, Cone)  # signed distances the classification may trust
START_CELLS = 16  # cells along the longest side of the first grid
MAX_CELLS = 1 << 22  # the finest grid has at most this many cells (about 40 bytes each)
NEAR = 2  # start and goal may join the centres of FREE cells up to this many cells away
JOINS = 4  # and join at most this many of them (the nearest that their checked segments reach)
_STEPS = np.array([d for d in product((-1, 0, 1), repeat=3) if any(d)])  # the 26 neighbours


@dataclass(frozen=True)
class Grid:
    """A uniform grid over the bounds with each cell's class."""

    lo: Array  # the bounds' lower corner
    h: Array  # the cell's size along each axis
    cls: Array  # (nx, ny, nz) int8 classes

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.cls.shape)  # type: ignore[return-value]

    @property
    def cells(self) -> int:
        return int(self.cls.size)

    @property
    def half(self) -> float:
        """Half the cell's diagonal: how far a cell's points lie from its centre at most."""
        return 0.5 * float(np.linalg.norm(self.h))

    def centres(self, ijk: Array) -> Array:
        return self.lo + (np.asarray(ijk, float) + 0.5) * self.h

    def cell_of(self, p) -> Array:
        raw = np.floor((np.asarray(p, float)[:3] - self.lo) / self.h).astype(int)
        return np.clip(raw, 0, np.array(self.shape) - 1)

    def refined(self) -> Grid:
        """Every cell halved along each axis; the children inherit the class."""
        cls = self.cls.repeat(2, axis=0).repeat(2, axis=1).repeat(2, axis=2)
        return Grid(self.lo, self.h / 2, cls)

    def padded(self) -> tuple[int, int, int]:
        nx, ny, nz = self.shape
        return nx + 2, ny + 2, nz + 2

    def flat(self, ijk: Array) -> Array:
        """Indices into the grid padded by one cell on every side (the flood fills' space)."""
        return np.ravel_multi_index(tuple((np.atleast_2d(ijk) + 1).T), self.padded())

    def unflat(self, index: Array) -> Array:
        return np.column_stack(np.unravel_index(index, self.padded())) - 1

    def mask(self, classes: tuple[int, ...]) -> Array:
        """The padded flat mask of the cells of these classes (the padding is never in it)."""
        return np.pad(np.isin(self.cls, classes), 1, constant_values=False).ravel()


def first_grid(lo, hi) -> Grid:
    lo, hi = np.asarray(lo, float)[:3], np.asarray(hi, float)[:3]
    span = hi - lo
    n = np.maximum(1, np.ceil(span / (span.max() / START_CELLS) - 1e-9)).astype(int)
    return Grid(lo, span / n, np.full(tuple(n), MIXED, np.int8))


def _distance_bounds(obstacle, points: Array, box_lo: Array, box_hi: Array) -> tuple[Array, Array]:
    """(a lower, an upper) bound of the obstacle's signed distance at the points."""
    if isinstance(obstacle, EXACT):
        d = obstacle.signed_distance(points)
        return d, d
    gap = np.maximum(0.0, np.maximum(box_lo - points, points - box_hi))
    return np.linalg.norm(gap, axis=1), np.full(len(points), math.inf)


def classify(
    grid: Grid, obstacles, boxes, clearance: float, margin: float, tol: float, deadline: float
) -> bool:
    """Classify the grid's MIXED cells in place; False when the deadline came first.

    An obstacle is asked only about the cells near its box: a cell farther
    than the margin plus half its diagonal from the box is FREE of it.
    """
    todo = grid.cls == MIXED
    low = np.full(grid.shape, math.inf)
    high = np.full(grid.shape, math.inf)
    reach = margin + grid.half + tol
    n = np.array(grid.shape)
    for obstacle, b_lo, b_hi in zip(obstacles, *boxes):
        if time.perf_counter() > deadline:
            return False
        i0 = np.clip(np.floor((b_lo - reach - grid.lo) / grid.h).astype(int), 0, n)
        i1 = np.clip(np.ceil((b_hi + reach - grid.lo) / grid.h).astype(int), 0, n)
        block = tuple(slice(a, b) for a, b in zip(i0, i1))
        near = np.nonzero(todo[block])
        if not len(near[0]):
            continue
        ijk = np.column_stack(near) + i0
        d_lo, d_hi = _distance_bounds(obstacle, grid.centres(ijk), b_lo, b_hi)
        view_lo, view_hi = low[block], high[block]
        view_lo[near] = np.minimum(view_lo[near], d_lo)
        view_hi[near] = np.minimum(view_hi[near], d_hi)
    grid.cls[todo & (low > margin + grid.half + tol)] = FREE
    grid.cls[todo & (high < clearance - grid.half - tol)] = BLOCKED
    return True


def flood(
    shape: tuple[int, int, int], passable: Array, sources: Array, target: Array, deadline: float
) -> tuple[int, Array]:
    """A breadth-first fill of the 26-neighbours from the sources, in a padded grid of this shape.

    Returns (the first target cell reached, -1 when none is, -2 at the
    deadline; each reached cell's parent, -1 for the sources), as padded
    flat indices.
    """
    steps = _STEPS @ np.array([shape[1] * shape[2], shape[2], 1])
    seen = np.zeros(passable.size, bool)
    parent = np.full(passable.size, -1, np.int64)
    slot = np.zeros(passable.size, np.int64)  # scratch: which candidate last claimed a cell
    frontier = np.unique(sources)
    seen[frontier] = True
    while frontier.size:
        hit = frontier[target[frontier]]
        if hit.size:
            return int(hit[0]), parent
        if time.perf_counter() > deadline:
            return -2, parent
        nb = (frontier[:, None] + steps[None, :]).ravel()
        pos = np.flatnonzero(passable[nb] & ~seen[nb])
        slot[nb[pos]] = pos  # the last claim on each cell survives: the new cells without a sort
        won = pos[slot[nb[pos]] == pos]
        new = nb[won]
        seen[new] = True
        parent[new] = frontier[won // len(steps)]
        frontier = new
    return -1, parent


def joins(grid: Grid, world: CollisionWorld, p, clearance: float | None) -> Array:
    """Up to `JOINS` FREE cells within `NEAR` cells of p whose centres p reaches by a checked segment, nearest first."""
    cell = grid.cell_of(p)
    lo, hi = np.maximum(cell - NEAR, 0), np.minimum(cell + NEAR + 1, grid.shape)
    block = grid.cls[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
    ijk = np.argwhere(block == FREE) + lo
    centres = grid.centres(ijk)
    kept: list[int] = []
    for k in np.argsort(np.linalg.norm(centres - np.asarray(p, float), axis=1)).tolist():
        if world.segment_free(p, centres[k], clearance):
            kept.append(k)
            if len(kept) == JOINS:
                break
    return grid.flat(ijk[kept]) if kept else np.zeros(0, np.int64)


def pull(world: CollisionWorld, points: Array, margin: float, leg: float | None) -> Array | None:
    """The chain pulled taut: from each kept point, the farthest point up to which every segment is free.

    Every segment is checked (at `leg` when it starts at the start or ends
    at the goal, at `margin` otherwise); None when a link of the chain
    itself fails the check.
    """
    n = len(points) - 1

    def free(i: int, k: int) -> bool:
        return world.segment_free(points[i], points[k], leg if i == 0 or k == n else margin)

    kept, a = [0], 0
    while a < n:
        if not free(a, a + 1):
            return None
        k = a + 1
        while k < n and free(a, k + 1):
            k += 1
        kept.append(k)
        a = k
    return points[kept]


def _chain(parent: Array, end: int) -> list[int]:
    out = [end]
    while parent[out[-1]] >= 0:
        out.append(int(parent[out[-1]]))
    return out[::-1]


def _size(grid: Grid) -> str:
    return f"3D grid of {grid.cells} cells, {float(grid.h.max()):.3g} m"


def undecided(grid: Grid, what: str) -> Fallback:
    """A timeout: the deadline or the cell budget came before a path or a proof."""
    joined = " (start and goal are joined only through cells partly inside the grown obstacles)"
    return Fallback(
        None,
        f"undecided: the {what} ran out at a {_size(grid)} before a free path or a proof of enclosure "
        f"was found{joined if what == 'cell budget' else ''}",
        timeout=True,
        cells=grid.cells,
    )


@dataclass(frozen=True)
class _Problem:
    world: CollisionWorld
    start: Array
    goal: Array
    margin: float
    leg: float | None  # the clearance of the segments from the start and to the goal
    deadline: float


def decide(grid: Grid, q: _Problem) -> Fallback | None:
    """The proof of enclosure, or the path over FREE cells, at this grid; None when neither."""
    shape = grid.padded()
    target = np.zeros(int(np.prod(shape)), bool)
    target[grid.flat(grid.cell_of(q.goal))] = True
    hit, _ = flood(shape, grid.mask((FREE, MIXED)), grid.flat(grid.cell_of(q.start)), target, q.deadline)
    if hit == -1:
        return Fallback(
            None,
            "no free path: start and goal are in different components of the space not inside the grown "
            f"obstacles ({_size(grid)})",
            proved=True,
            cells=grid.cells,
        )
    if hit == -2:
        return undecided(grid, "deadline")
    sources, targets = joins(grid, q.world, q.start, q.leg), joins(grid, q.world, q.goal, q.leg)
    if not (sources.size and targets.size):
        return None
    target[:] = False
    target[targets] = True
    hit, parent = flood(shape, grid.mask((FREE,)), sources, target, q.deadline)
    if hit == -2:
        return undecided(grid, "deadline")
    if hit < 0:
        return None
    centres = grid.centres(grid.unflat(np.array(_chain(parent, hit))))
    path = pull(q.world, np.vstack([q.start, centres, q.goal]), q.margin, q.leg)
    if path is None:
        return None
    if q.leg is not None:  # slid along the obstacles by checked moves: a cell path's detours shrink
        tight = tighten_path(q.world, path, q.margin)
        if q.world.path_free(tight, q.margin):
            path = tight
    return Fallback(path, cells=grid.cells)


def plan_grid3d(scene, margin: float, deadline: float = math.inf, max_cells: int = MAX_CELLS) -> Fallback:
    """A path checked at `margin`, the proof that the goal is enclosed, or a timeout (see the module)."""
    world = CollisionWorld.from_scene(scene)
    lo, hi = np.asarray(scene.bounds.lo, float), np.asarray(scene.bounds.hi, float)
    tol = 1e-8 * (1.0 + float(np.linalg.norm(hi - lo)))
    b_lo, b_hi = obstacle_boxes(scene.obstacles, 3)
    boxes = (b_lo - tol, b_hi + tol)
    start, goal = np.asarray(scene.start, float), np.asarray(scene.goal, float)
    ends_clear = world.point_free(start, margin) and world.point_free(goal, margin)
    q = _Problem(world, start, goal, margin, margin if ends_clear else None, deadline)
    grid = first_grid(lo, hi)
    clearance = scene.vehicle.clearance
    while True:
        if time.perf_counter() > deadline or not classify(
            grid, scene.obstacles, boxes, clearance, margin, tol, deadline
        ):
            return undecided(grid, "deadline")
        verdict = decide(grid, q)
        if verdict is not None:
            return verdict
        if grid.cells * 8 > max_cells:
            return undecided(grid, "cell budget")
        grid = grid.refined()
