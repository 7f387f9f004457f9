"""Baselines on small scenes: A* optimal on its grid, APF's local minimum as a status,
GA reproducible, visgraph exact, and every method's bad path reported as INVALID."""

from __future__ import annotations

import heapq
import math

import numpy as np
import pytest

from planner.baselines import apf, astar, certify, ga, visgraph
from planner.baselines.astar import grid_search
from planner.baselines.grid import move_free, neighbour_offsets, rasterise
from planner.baselines.visgraph import available as visgraph_available
from planner.collision import CollisionWorld
from planner.planning import methods, plan
from planner.result import PlanResult, Status
from planner.scene import Scene
from planner.shapes import Circle


def scene_2d(obstacles, start=(1, 1), goal=(9, 9), size=10, clearance=0.0) -> Scene:
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 2,
            "bounds": {"min": [0, 0], "max": [size, size]},
            "start": list(start),
            "goal": list(goal),
            "vehicle": {"clearance": clearance},
            "obstacles": obstacles,
        }
    )


def scene_3d(obstacles, start=(1, 1, 1), goal=(9, 9, 4), size=(10, 10, 5)) -> Scene:
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": list(size)},
            "start": list(start),
            "goal": list(goal),
            "obstacles": obstacles,
        }
    )


def rect(cx, cy, w, h) -> dict:
    return {"type": "rectangle", "center": [cx, cy], "size": [w, h]}


def dijkstra_length(grid, start, goal) -> float:
    """Brute-force Dijkstra over the same moves as A* (no heuristic, no padding tricks)."""
    offsets, _ = neighbour_offsets(grid.dim)
    shape = np.asarray(grid.shape)
    dist = {start: 0.0}
    heap = [(0.0, start)]
    done = set()
    while heap:
        d, u = heapq.heappop(heap)
        if u in done:
            continue
        if u == goal:
            return d
        done.add(u)
        for off in offsets:
            v = tuple(int(x) for x in np.add(u, off))
            if any(c < 0 or c >= n for c, n in zip(v, shape)) or not move_free(grid, u, v):
                continue
            nd = d + float(np.linalg.norm(off)) * grid.resolution
            if nd < dist.get(v, math.inf):
                dist[v] = nd
                heapq.heappush(heap, (nd, v))
    return math.inf


# ---------------------------------------------------------------- registry


def test_baselines_are_registered():
    assert {"apf", "astar", "ga", "visgraph"} <= set(methods())
    result = plan(scene_2d([]), "astar")
    assert result.ok and result.planner == "astar"


# ---------------------------------------------------------------- A*


def test_astar_empty_grid_hand_length():
    # (0,0) -> (4,2) on a unit grid: two diagonals and two straight moves.
    result = astar(scene_2d([], start=(0, 0), goal=(4, 2), size=5))
    assert result.ok
    assert result.length == pytest.approx(2 * math.sqrt(2) + 2)


def test_astar_26_connected_hand_length():
    result = astar(scene_3d([], start=(0, 0, 0), goal=(3, 2, 1), size=(4, 4, 4)))
    assert result.ok
    assert result.length == pytest.approx(math.sqrt(3) + math.sqrt(2) + 1)


@pytest.mark.parametrize(
    "obstacles",
    [
        [rect(5, 4, 1.2, 6.5), rect(3, 7.5, 4, 1)],
        [rect(2.5, 5, 0.2, 8), rect(6.5, 5, 0.3, 8.2)],  # walls thinner than a cell, between lattice nodes
        [{"type": "circle", "center": [5, 5], "radius": 2.3}, rect(8, 3, 1, 4)],
    ],
)
def test_astar_is_optimal_on_its_grid(obstacles):
    scene = scene_2d(obstacles, start=(0, 0), goal=(9, 9))
    grid = rasterise(scene, 1.0)
    nodes, _ = grid_search(grid, (0, 0), (9, 9))
    length = sum(math.dist(a, b) for a, b in zip(nodes, nodes[1:]))
    assert length == pytest.approx(dijkstra_length(grid, (0, 0), (9, 9)))
    result = astar(scene)
    assert result.ok and result.length == pytest.approx(length)


def test_astar_never_clips_a_thin_wall_between_nodes():
    # A 0.1-wide wall centred between two node columns; naive node occupancy would miss it.
    scene = scene_2d([rect(4.5, 4, 0.1, 8)], start=(1, 1), goal=(8, 1))
    result = astar(scene)
    assert result.ok
    assert CollisionWorld.from_scene(scene).path_free(result.path)
    assert max(p[1] for p in result.path) >= 8.0  # it went round the top of the wall


def test_astar_respects_clearance_and_reports_unreachable():
    scene = scene_2d([rect(5, 5, 2, 6)], start=(1, 5), goal=(9, 5), clearance=0.7)
    result = astar(scene)
    assert result.ok and CollisionWorld.from_scene(scene).path_free(result.path)
    wall = scene_2d([rect(5, 5, 1, 12)], start=(1, 5), goal=(9, 5))
    assert astar(wall).status is Status.UNREACHABLE


def test_astar_joins_off_lattice_start_and_goal():
    scene = scene_2d([rect(5, 5, 2, 2)], start=(0.3, 0.6), goal=(9.4, 9.7))
    result = astar(scene)
    assert result.ok
    assert result.path[0] == pytest.approx((0.3, 0.6)) and result.path[-1] == pytest.approx((9.4, 9.7))


# ---------------------------------------------------------------- APF


def test_apf_reaches_the_goal_around_a_circle():
    scene = scene_2d([{"type": "circle", "center": [5.3, 4.8], "radius": 1.5}])
    result = apf(scene)
    assert result.ok, result.reason
    assert result.length < 1.15 * math.dist(scene.start, scene.goal)


def test_apf_wide_wall_on_the_line_is_a_local_minimum():
    scene = scene_2d([rect(5, 5, 1, 9)], start=(1, 5), goal=(9, 5), size=10)
    result = apf(scene)
    assert result.status is Status.LOCAL_MINIMUM
    assert "stuck" in result.reason or "zero force" in result.reason
    assert result.path == () and result.extra["stuck_at"][0] < 5


def test_apf_u_trap_is_a_local_minimum():
    trap = [rect(6, 5, 0.6, 6), rect(4.5, 8, 3.6, 0.6), rect(4.5, 2, 3.6, 0.6)]
    result = apf(scene_2d(trap, start=(4.5, 5), goal=(9, 5)))
    assert result.status is Status.LOCAL_MINIMUM


def test_apf_in_3d():
    scene = scene_3d(
        [{"type": "sphere", "center": [5, 5.4, 2.5], "radius": 1.5}], start=(1, 1, 2), goal=(9, 9, 3)
    )
    result = apf(scene)
    assert result.ok, result.reason
    assert CollisionWorld.from_scene(scene).path_free(result.path)


# ---------------------------------------------------------------- GA


def test_ga_is_reproducible_with_a_seed():
    scene = scene_2d([rect(5, 5, 3, 3)], size=10)
    a = ga(scene, population=30, generations=40, seed=7)
    b = ga(scene, population=30, generations=40, seed=7)
    assert a.status is b.status and a.path == b.path
    assert a.ok and a.length < 1.3 * math.dist(scene.start, scene.goal)


def test_ga_in_3d_finds_a_valid_path():
    scene = scene_3d([{"type": "box", "center": [5, 5, 2.5], "size": [3, 3, 6]}])
    result = ga(scene, population=40, generations=60)
    assert result.ok, result.reason
    assert CollisionWorld.from_scene(scene).path_free(result.path)


# ---------------------------------------------------------------- visgraph


@pytest.mark.skipif(not visgraph_available(), reason="extremitypathfinder/shapely not installed")
def test_visgraph_exact_around_a_square():
    scene = scene_2d([rect(5, 5, 4, 4)], start=(1, 5), goal=(9, 5))
    result = visgraph(scene)
    assert result.ok
    assert result.length == pytest.approx(2 * math.hypot(2, 2) + 4, abs=1e-3)


@pytest.mark.skipif(not visgraph_available(), reason="extremitypathfinder/shapely not installed")
def test_visgraph_circle_approximation_is_circumscribed_and_close():
    scene = scene_2d(
        [{"type": "circle", "center": [5, 5], "radius": 2}], start=(1, 5), goal=(9, 5), clearance=0.5
    )
    result = visgraph(scene)
    assert result.ok and CollisionWorld.from_scene(scene).path_free(result.path)
    r, d = 2.5, 4.0
    tangent = math.sqrt(d * d - r * r)
    exact = 2 * tangent + r * (math.pi - 2 * math.acos(r / d))
    assert exact <= result.length <= exact * 1.013


def test_visgraph_is_2d_only():
    assert visgraph(scene_3d([])).status is Status.UNREACHABLE


# ---------------------------------------------------------------- invalid paths


def test_certify_turns_a_colliding_path_into_invalid():
    scene = scene_2d([rect(5, 5, 2, 2)])
    bad = PlanResult.from_path([scene.start, scene.goal], "x", 0.0)
    out = certify(bad, scene)
    assert out.status is Status.INVALID and "segment 0" in out.reason
    assert out.path == () and out.extra["rejected_path"][0] == list(scene.start)
    wrong_end = PlanResult.from_path([scene.start, (5, 9)], "x", 0.0)
    assert certify(wrong_end, scene).status is Status.INVALID


@pytest.mark.parametrize(
    "method, options",
    [
        (astar, {}),
        (apf, {}),
        (ga, {"population": 20, "generations": 10}),
        pytest.param(
            visgraph, {}, marks=pytest.mark.skipif(not visgraph_available(), reason="not installed")
        ),
    ],
)
def test_each_baseline_reports_a_path_the_world_refuses_as_invalid(method, options):
    # The certifying world holds an obstacle the planner was not shown.
    scene = scene_2d([])
    world = CollisionWorld([Circle((5.0, 5.0), 1.0)], clearance=0.0, dim=2, bounds=scene.bounds)
    result = method(scene, world=world, **options)
    assert result.status is Status.INVALID
    assert result.reason and result.path == ()


def test_grid_blocked_cells_include_clearance():
    scene = scene_2d([rect(5, 5, 2, 2)], clearance=1.0)
    grid = rasterise(scene, 1.0)
    assert grid.blocked[4, 5] and grid.blocked[6, 6]
    assert not grid.blocked[8, 5]
    assert not grid.blocked[7, 7]  # the grown obstacle's corner is round: distance sqrt(2) > 1
