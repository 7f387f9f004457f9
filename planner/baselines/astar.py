"""A* on a regular grid, the paper's Sec. 5.1.2 baseline (Eqs. 13-14).

f(n) = g(n) + h(n) with g the length travelled on the grid and h the
Euclidean distance to the goal (admissible and consistent for these moves, so
the path is the shortest one on the grid). Moves are 8-connected in 2D and
26-connected in 3D; a move is allowed when the Lipschitz test of
`planner.baselines.grid` proves it keeps the clearance, so the grid path is
collision-free by construction (the caller still certifies it with the
collision world).

The search itself is plain and honest: a numpy margin grid padded with one
blocked layer (no bounds checks in the loop), flat node indices, neighbour
offsets and move lengths precomputed once, a `heapq` open list with lazy
deletion and a bytearray closed set. Rasterising the grid is part of the
method and of its time: the paper's point is that grid methods pay for it.
"""

from __future__ import annotations

import heapq
import math
from time import perf_counter

import numpy as np

from planner.baselines.grid import EPS, OccupancyGrid, neighbour_offsets, rasterise
from planner.collision import CollisionWorld
from planner.result import PlanResult, PlanStats, Status
from planner.scene import Scene

NAME = "astar"


def _attach(grid: OccupancyGrid, point, world_factory) -> tuple[tuple[int, ...] | None, bool]:
    """The node a start/goal point joins the grid at, and whether a straight leg is needed.

    A point on a node is that node; otherwise the nearest corner of its cell
    that is free and joined by a collision-free segment (checked by the
    collision world, since the leg is off the lattice).
    """
    rel = (np.asarray(point, float) - grid.origin) / grid.resolution
    if np.all(np.abs(rel - np.rint(rel)) < 1e-9):
        index = grid.nearest_index(point)
        return (index, False) if grid.margin[index] >= 0.0 else (None, False)
    world = world_factory()
    for index in grid.corner_indices(point):
        if grid.margin[index] >= EPS and world.segment_free(point, grid.point_of(index)):
            return index, True
    return None, True


def grid_search(
    grid: OccupancyGrid, start: tuple[int, ...], goal: tuple[int, ...]
) -> tuple[list[tuple[int, ...]] | None, int]:
    """A* from node `start` to node `goal`: the node sequence (or None) and the expansion count."""
    dim = grid.dim
    padded = np.pad(grid.margin, 1, constant_values=-np.inf)
    strides = np.array([int(np.prod(padded.shape[k + 1 :])) for k in range(dim)])
    offsets, lengths = neighbour_offsets(dim)
    steps = [int(s) for s in offsets @ strides]
    move_len = [float(v) * grid.resolution for v in lengths]
    need = [v + 2 * EPS for v in move_len]
    margin = padded.ravel().tolist()

    # Euclidean heuristic (Eq. 14) for every node at once.
    coords = np.stack(np.meshgrid(*[np.arange(n) - 1 for n in padded.shape], indexing="ij"), axis=-1)
    h_all = (np.linalg.norm((coords - np.asarray(goal)).reshape(-1, dim), axis=1) * grid.resolution).tolist()

    s = int(np.dot(np.asarray(start) + 1, strides))
    t = int(np.dot(np.asarray(goal) + 1, strides))
    g = {s: 0.0}
    parent = {s: -1}
    closed = bytearray(len(margin))
    heap = [(h_all[s], s)]
    expansions = 0
    moves = list(zip(steps, move_len, need))
    while heap:
        _, u = heapq.heappop(heap)
        if closed[u]:
            continue
        if u == t:
            break
        closed[u] = 1
        expansions += 1
        gu = g[u]
        mu = margin[u]
        for step, length, req in moves:
            v = u + step
            mv = margin[v]
            if mv < EPS or closed[v] or mu + mv < req:
                continue
            gv = gu + length
            if gv < g.get(v, math.inf):
                g[v] = gv
                parent[v] = u
                heapq.heappush(heap, (gv + h_all[v], v))
    else:
        return None, expansions

    nodes = []
    u = t
    while u != -1:
        nodes.append(tuple(int(c) - 1 for c in np.unravel_index(u, padded.shape)))
        u = parent[u]
    return nodes[::-1], expansions


def compress(nodes: list[tuple[int, ...]]) -> list[tuple[int, ...]]:
    """Drop the nodes where the move direction does not change (same path, fewer waypoints)."""
    if len(nodes) < 3:
        return list(nodes)
    out = [nodes[0]]
    for prev, cur, nxt in zip(nodes, nodes[1:], nodes[2:]):
        if np.subtract(cur, prev).tolist() != np.subtract(nxt, cur).tolist():
            out.append(cur)
    out.append(nodes[-1])
    return out


def plan_astar(scene: Scene, resolution: float = 1.0) -> PlanResult:
    """A* on a `resolution` grid over the scene (obstacles grown by the vehicle's clearance)."""
    t0 = perf_counter()
    grid = rasterise(scene, resolution)
    t_grid = perf_counter() - t0
    world: list[CollisionWorld] = []

    def world_factory() -> CollisionWorld:
        if not world:
            world.append(CollisionWorld.from_scene(scene))
        return world[0]

    start, start_leg = _attach(grid, scene.start, world_factory)
    goal, goal_leg = _attach(grid, scene.goal, world_factory)
    extra = {"resolution": resolution, "grid_shape": list(grid.shape), "grid_s": t_grid}
    if start is None or goal is None:
        which = "start" if start is None else "goal"
        return PlanResult.failure(
            Status.UNREACHABLE,
            f"{which} cannot join the {resolution:g}-unit grid",
            NAME,
            perf_counter() - t0,
            stats=PlanStats(extra=extra),
        )
    nodes, expansions = grid_search(grid, start, goal)
    if nodes is None:
        return PlanResult.failure(
            Status.UNREACHABLE,
            f"no path on the {resolution:g}-unit grid",
            NAME,
            perf_counter() - t0,
            stats=PlanStats(expansions=expansions, extra=extra),
        )
    pts = [grid.point_of(n) for n in compress(nodes)]
    # The exact start and goal: prepended/appended off the lattice, replacing
    # their (equal up to rounding) node otherwise.
    if start_leg:
        pts.insert(0, scene.start_point)
    else:
        pts[0] = scene.start_point
    if goal_leg:
        pts.append(scene.goal_point)
    else:
        pts[-1] = scene.goal_point
    elapsed = perf_counter() - t0
    checks = world[0].checks if world else 0
    return PlanResult.from_path(
        pts, NAME, elapsed, stats=PlanStats(collision_checks=checks, expansions=expansions, extra=extra)
    )
