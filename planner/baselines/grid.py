"""Occupancy rasterisation shared by the grid baselines (A*, GA).

The grid's nodes are the lattice points ``bounds.min + i * resolution`` (so a
100 x 100 map at resolution 1 has the paper's integer coordinates, and the
benchmark scenes' starts and goals fall on nodes). Each node stores its
*margin*: the exact signed distance to the nearest obstacle minus the
vehicle's clearance, capped a little above the longest move.

Why a margin and not a boolean: the signed distance is 1-Lipschitz, so a
straight move of length L between nodes a and b keeps the clearance
everywhere when

    margin(a) >= 0,  margin(b) >= 0  and  margin(a) + margin(b) >= L

(the worst point of the segment lies at most L/2 from both ends, weighted by
their margins). A move that passes this test cannot clip an obstacle corner,
however thin the obstacle, so every grid path is valid by construction, and
the test is far less conservative than growing every obstacle by half a
diagonal. `blocked` is the plain occupancy (margin < 0) for plots and tests.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from functools import cache

import numpy as np

from planner.errors import PlannerError
from planner.scene import Scene

Array = np.ndarray

# Margins are compared with this slack so that a move grazing a grown
# obstacle exactly (margin sum == L) is not left to fcl's rounding.
EPS = 1e-6


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """Node margins (signed distance minus clearance) on a regular lattice."""

    origin: Array  # coordinates of node (0, 0[, 0]) = bounds.min
    resolution: float
    margin: Array  # float, one entry per node, shape = nodes per axis
    cap: float  # margins are exact below this value and clipped to it above

    @property
    def dim(self) -> int:
        return self.margin.ndim

    @property
    def shape(self) -> tuple[int, ...]:
        return self.margin.shape

    @property
    def blocked(self) -> Array:
        """Nodes inside an obstacle grown by the clearance."""
        return self.margin < 0.0

    def point_of(self, index) -> Array:
        """World coordinates of node index (or an array of indices, shape (n, dim))."""
        return self.origin + np.asarray(index, float) * self.resolution

    def nearest_index(self, point) -> tuple[int, ...]:
        """The node nearest to `point`, clipped into the grid."""
        i = np.rint((np.asarray(point, float) - self.origin) / self.resolution).astype(int)
        return tuple(int(v) for v in np.clip(i, 0, np.asarray(self.shape) - 1))

    def corner_indices(self, point) -> list[tuple[int, ...]]:
        """The nodes of the grid cell around `point`, nearest first."""
        rel = (np.asarray(point, float) - self.origin) / self.resolution
        base = np.floor(rel).astype(int)
        out = set()
        for delta in itertools.product((0, 1), repeat=self.dim):
            i = np.clip(base + delta, 0, np.asarray(self.shape) - 1)
            out.add(tuple(int(v) for v in i))
        return sorted(out, key=lambda i: float(np.linalg.norm(np.asarray(i) - rel)))

    def margin_at(self, points: Array) -> Array:
        """Margin of the node nearest to each point (n, dim): a lookup, not exact."""
        i = np.rint((np.asarray(points, float) - self.origin) / self.resolution).astype(int)
        i = np.clip(i, 0, np.asarray(self.shape) - 1)
        return self.margin[tuple(i.T)]


def rasterise(scene: Scene, resolution: float = 1.0) -> OccupancyGrid:
    """The scene's margin grid at `resolution`.

    Each obstacle evaluates its exact signed distance only on the nodes within
    its bounding box grown by clearance + cap; everywhere else the margin
    stays at the cap, which is all a move test ever needs.
    """
    if resolution <= 0:
        raise PlannerError(f"grid resolution must be > 0, got {resolution!r}")
    lo = scene.bounds.lo
    hi = scene.bounds.hi
    shape = tuple(int(n) for n in np.floor((hi - lo) / resolution + 1e-9).astype(int) + 1)
    cap = resolution * (np.sqrt(scene.dim) + 1.0)
    clearance = scene.vehicle.clearance
    margin = np.full(shape, cap)
    reach = clearance + cap
    upper = np.asarray(shape) - 1
    for obstacle in scene.obstacles:
        a, b = obstacle.aabb()
        i0 = np.clip(np.ceil((a[: scene.dim] - reach - lo) / resolution), 0, upper).astype(int)
        i1 = np.clip(np.floor((b[: scene.dim] + reach - lo) / resolution), 0, upper).astype(int)
        if np.any(i1 < i0):
            continue
        axes = [np.arange(s, e + 1) for s, e in zip(i0, i1)]
        idx = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, scene.dim)
        pts = lo + idx * resolution
        m = np.minimum(obstacle.signed_distance(pts) - clearance, cap)
        window = tuple(slice(s, e + 1) for s, e in zip(i0, i1))
        margin[window] = np.minimum(margin[window], m.reshape(margin[window].shape))
    return OccupancyGrid(origin=lo.copy(), resolution=float(resolution), margin=margin, cap=float(cap))


@cache
def neighbour_offsets(dim: int) -> tuple[Array, Array]:
    """Integer offsets of the 8- (2D) or 26- (3D) neighbourhood and their lengths in cells."""
    offsets = np.array([d for d in itertools.product((-1, 0, 1), repeat=dim) if any(d)], dtype=int)
    offsets.setflags(write=False)
    lengths = np.linalg.norm(offsets, axis=1)
    lengths.setflags(write=False)
    return offsets, lengths


def move_free(grid: OccupancyGrid, a, b) -> bool:
    """The Lipschitz test for a straight move between two nodes (see the module docstring)."""
    ma, mb = float(grid.margin[tuple(a)]), float(grid.margin[tuple(b)])
    length = float(np.linalg.norm(np.subtract(a, b))) * grid.resolution
    return ma >= EPS and mb >= EPS and ma + mb >= length + 2 * EPS
