"""The complete 3D fallback (planner.complete.grid3d): proofs of enclosure, paths through gaps, timeouts.

Shells of spheres and hollow boxes around the goal, closed or with a gap on a side, behind or
above; a nested pocket the sub-goal search misses; deadlines and cell budgets that run out; the
cell classes against fcl's point queries for every 3D shape; and random pockets against an oracle
independent of the planner (a fine voxel flood fill with its own distance formulas), which never
says reachable without a path, so a planner's ``unreachable`` where it says reachable is false.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from planner import plan
from planner.collision import CollisionWorld
from planner.collision.world import obstacle_boxes
from planner.complete.grid3d import BLOCKED, FREE, classify, first_grid, plan_grid3d
from planner.pipeline import margin_for
from planner.result import Status
from planner.scene import Scene

PROOF = "different components of the space not inside the grown obstacles"


def _scene(obstacles: list, start, goal, size: float = 20.0, clearance: float = 0.2) -> Scene:
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [size] * 3},
            "start": [float(x) for x in start],
            "goal": [float(x) for x in goal],
            "vehicle": {"clearance": clearance},
            "obstacles": obstacles,
        }
    )


def _fibonacci(n: int) -> np.ndarray:
    """n unit vectors spread evenly over the sphere."""
    i = np.arange(n) + 0.5
    polar, turn = np.arccos(1 - 2 * i / n), math.pi * (1 + 5**0.5) * i
    return np.column_stack([np.cos(turn) * np.sin(polar), np.sin(turn) * np.sin(polar), np.cos(polar)])


def _sphere_shell(centre, n: int, shell: float, radius: float, gap=None, cos_gap: float = 0.8) -> list:
    """Spheres on a shell round `centre`, those within the cone about `gap` left out."""
    dirs = _fibonacci(n)
    keep = np.ones(n, bool) if gap is None else dirs @ np.asarray(gap, float) <= cos_gap
    c = np.asarray(centre, float)
    return [{"type": "sphere", "center": (c + shell * d).tolist(), "radius": radius} for d in dirs[keep]]


def _hollow_box(centre, half, wall: float, window=None, yaw_deg: float = 0.0) -> list:
    """The six walls of a hollow box (outer half-sizes half + wall); `window` = (axis, side, width) cuts a square hole."""
    c, half = np.asarray(centre, float), np.asarray(half, float)
    t = math.radians(yaw_deg)
    rot = np.array([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
    out = []
    for axis in range(3):
        for side in (-1, 1):
            size = 2 * (half + wall)
            size[axis] = wall
            mid = np.zeros(3)
            mid[axis] = side * (half[axis] + wall / 2)
            pieces = [(mid, size)]
            if window is not None and tuple(window[:2]) == (axis, side):
                pieces = _window_pieces(mid, size, axis, window[2])
            for m, s in pieces:
                out.append(
                    {"type": "box", "center": (c + rot @ m).tolist(), "size": s.tolist(), "yaw": yaw_deg}
                )
    return out


def _window_pieces(mid, size, axis: int, width: float) -> list:
    """A wall cut into four boxes round a width x width hole at its middle."""
    u, v = (k for k in range(3) if k != axis)
    pieces = []
    for side in (-1, 1):
        s = size.copy()
        s[u] = (size[u] - width) / 2
        m = mid.copy()
        m[u] = side * (width / 2 + s[u] / 2)
        pieces.append((m, s))
        s2 = size.copy()
        s2[u], s2[v] = width, (size[v] - width) / 2
        m2 = mid.copy()
        m2[v] = side * (width / 2 + s2[v] / 2)
        pieces.append((m2, s2))
    return pieces


def _sphere_pocket(gap=None) -> Scene:
    """50 spheres round the goal (closed: every point of the shell is inside a sphere grown by the clearance)."""
    return _scene(_sphere_shell((10, 10, 10), 50, 4.0, 1.5, gap), (18, 10, 10), (10, 10, 10))


def _free_at(scene: Scene, path, clearance: float) -> bool:
    return CollisionWorld.from_scene(scene).path_free(np.asarray(path, float), clearance)


def _crossings(path, centre, radius: float, band: float = 0.5) -> np.ndarray:
    """Unit directions from `centre` of the path's points within `band` of the sphere of this radius."""
    pts = np.asarray(path, float)
    dense = np.vstack([a + np.linspace(0, 1, 200)[:, None] * (b - a) for a, b in zip(pts, pts[1:])])
    rel = dense - np.asarray(centre, float)
    r = np.linalg.norm(rel, axis=1)
    near = np.abs(r - radius) < band
    return rel[near] / r[near, None]


def test_a_closed_shell_of_spheres_is_proved_enclosed():
    result = plan(_sphere_pocket(), max_expansions=500)  # the search gives up sooner than its 5 s
    assert result.status is Status.UNREACHABLE
    assert "no free path" in result.reason and PROOF in result.reason and "3D grid" in result.reason


@pytest.mark.parametrize("gap", [(0, 1, 0), (-1, 0, 0), (0, 0, 1)], ids=["side", "behind", "above"])
@pytest.mark.parametrize("budget", [{}, {"max_expansions": 2}], ids=["search", "fallback"])
def test_a_gap_in_the_shell_is_found(gap, budget):
    scene = _sphere_pocket(gap)
    result = plan(scene, **budget)
    assert result.ok, result.reason
    assert np.allclose(result.path[0], scene.start) and np.allclose(result.path[-1], scene.goal)
    assert _free_at(scene, result.path, scene.vehicle.clearance)
    through = _crossings(result.path, (10, 10, 10), 4.0)
    assert len(through) and (through @ np.asarray(gap, float)).min() > 0.7  # crosses the shell in the gap
    if budget:
        assert result.extra.get("complete_fallback")


@pytest.mark.parametrize("gap", [(0, 1, 0), (-1, 0, 0), (0, 0, 1)], ids=["side", "behind", "above"])
def test_the_fallback_path_keeps_the_margin_on_every_segment(gap):
    scene = _sphere_pocket(gap)
    found = plan_grid3d(scene, margin_for(scene))
    assert found.path is not None and not found.timeout and found.cells > 0
    assert _free_at(scene, found.path, margin_for(scene))
    assert np.allclose(found.path[0], scene.start) and np.allclose(found.path[-1], scene.goal)
    assert (_crossings(found.path, (10, 10, 10), 4.0) @ np.asarray(gap, float)).min() > 0.7


def test_hollow_boxes_closed_and_with_a_window():
    closed = _scene(_hollow_box((10, 10, 10), (3, 3, 3), 0.6), (18, 10, 10), (10, 10, 10))
    result = plan(closed, max_expansions=2)
    assert result.status is Status.UNREACHABLE and PROOF in result.reason
    opened = _scene(_hollow_box((10, 10, 10), (3, 3, 3), 0.6, (1, 1, 1.5)), (18, 10, 10), (10, 10, 10))
    result = plan(opened, max_expansions=2)
    assert result.ok and result.extra.get("complete_fallback")
    assert _free_at(opened, result.path, opened.vehicle.clearance)
    assert (_crossings(result.path, (10, 10, 10), 3.3, 0.3)[:, 1] > 0.9).all()  # through the window at +y


def test_a_nested_pocket_the_search_misses_is_found_by_the_fallback():
    # inner box open at -x (away from the start), outer box open at the top
    obstacles = _hollow_box((10, 10, 10), (2, 2, 2), 0.5, (0, -1, 1.4)) + _hollow_box(
        (10, 10, 10), (4.5, 4.5, 4.5), 0.5, (2, 1, 1.4)
    )
    scene = _scene(obstacles, (18, 10, 10), (10, 10, 10))
    result = plan(scene)
    assert result.ok and result.extra.get("complete_fallback")
    assert _free_at(scene, result.path, scene.vehicle.clearance)


def test_no_time_is_a_timeout_never_unreachable():
    scene = _sphere_pocket()
    result = plan(scene, time_limit_s=0.0)
    assert result.status is Status.TIMEOUT
    found = plan_grid3d(scene, margin_for(scene), deadline=time.perf_counter())
    assert found.timeout and not found.proved and found.path is None and "undecided" in found.reason


def test_a_spent_cell_budget_is_a_timeout():
    scene = _sphere_pocket()  # proved only at 64^3 cells
    found = plan_grid3d(scene, margin_for(scene), max_cells=40000)
    assert found.timeout and not found.proved and "cell budget" in found.reason


SHAPES = [
    {"type": "box", "center": [5.2, 4.8, 5.1], "size": [3.0, 1.6, 2.2], "yaw": 31.0},
    {"type": "prism", "vertices": [[3, 3], [7, 4], [6, 7], [3.5, 6]], "z": [3.5, 6.5]},
    {"type": "sphere", "center": [5.1, 5.0, 4.9], "radius": 2.1},
    {"type": "ellipsoid", "center": [5.0, 5.2, 5.0], "axes": [2.8, 1.4, 1.9], "yaw": 20.0},
    {"type": "cylinder", "base": [5.0, 5.0, 3.0], "radius": 1.8, "height": 3.5},
    {"type": "cone", "base": [5.0, 5.0, 2.5], "radius": 2.4, "height": 4.5},
]


@pytest.mark.parametrize("shape", SHAPES, ids=[s["type"] for s in SHAPES])
def test_cell_classes_agree_with_the_collision_world(shape):
    scene = _scene([shape], (0.5, 0.5, 0.5), (9.5, 9.5, 9.5), size=10.0, clearance=0.3)
    margin = margin_for(scene)
    world = CollisionWorld.from_scene(scene)
    rng = np.random.default_rng(7)
    grid = first_grid(scene.bounds.lo, scene.bounds.hi)
    for _ in range(3):  # 16^3, 32^3 and 64^3 cells
        classify(grid, scene.obstacles, obstacle_boxes(scene.obstacles, 3), 0.3, margin, 1e-9, math.inf)
        for cls, free, clearance in ((FREE, True, margin - 1e-3), (BLOCKED, False, 0.3 + 1e-3)):
            cells = np.argwhere(grid.cls == cls)
            assert len(cells)
            pick = cells[rng.choice(len(cells), min(150, len(cells)), replace=False)]
            pts = grid.lo + (pick + rng.uniform(0, 1, pick.shape)) * grid.h
            assert all(world.point_free(p, clearance) is free for p in pts), (cls, shape["type"])
        grid = grid.refined()


# ---------------------------------------------------------------- random pockets against a voxel oracle

ORACLE_CELL = 0.25  # the oracle's voxel size (m)
POCKET_ROOM = 14.0  # the bounds' side; the pocket sits at its middle


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def _snap(p) -> np.ndarray:
    """The centre of the oracle's voxel that holds p."""
    return (np.floor(np.asarray(p, float) / ORACLE_CELL) + 0.5) * ORACLE_CELL


def random_pocket(seed: int) -> tuple[Scene, bool]:
    """A random shell of spheres or hollow box round the goal, with a gap or closed; (scene, closed)."""
    rng = np.random.default_rng(seed)
    centre = _snap([POCKET_ROOM / 2] * 3)
    closed = rng.random() < 0.3
    direction = _rotation(rng)[:, 0]
    if rng.random() < 0.5:
        s = rng.uniform(0.75, 0.95)  # 80 spheres of 1.5 s on a shell of 4 s: every shell point 0.31 s deep
        dirs = _fibonacci(80) @ _rotation(rng).T
        keep = (
            np.ones(80, bool) if closed else dirs @ direction <= math.cos(math.radians(rng.uniform(15, 45)))
        )
        obstacles = [
            {"type": "sphere", "center": (centre + 4 * s * d).tolist(), "radius": 1.5 * s} for d in dirs[keep]
        ]
        reach = 5.5 * s + 1.5
    else:
        half, wall = rng.uniform(1.8, 2.8, 3), rng.uniform(0.4, 0.7)
        window = None if closed else (int(rng.integers(3)), int(rng.choice([-1, 1])), rng.uniform(0.5, 2.0))
        obstacles = _hollow_box(centre, half, wall, window, rng.uniform(0, 90))
        reach = float(np.linalg.norm(half + wall)) + 1.0
    start = np.clip(centre + reach * _rotation(rng)[:, 0], 0.6, POCKET_ROOM - 0.6)
    return _scene(obstacles, _snap(start), centre, size=POCKET_ROOM), closed


def _oracle_distance(o, pts: np.ndarray) -> np.ndarray:
    """Distance from points to a sphere or a yawed box, by the oracle's own formulas."""
    if o.kind == "sphere":
        return np.linalg.norm(pts - np.asarray(o.center), axis=1) - o.radius
    t = math.radians(o.yaw)
    local = (pts - np.asarray(o.center)) @ np.array(
        [[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]]
    )
    return np.linalg.norm(np.maximum(np.abs(local) - np.asarray(o.size) / 2, 0.0), axis=1)


def oracle_reachable(scene: Scene) -> bool:
    """A 6-connected flood fill over voxels wholly farther than the clearance from every obstacle.

    The segment between face-adjacent voxel centres lies in the two voxels, start and goal are
    voxel centres: a chain of such voxels is a path, so True means a path exists (False means
    only that the oracle found none at its resolution).
    """
    n = int(round(POCKET_ROOM / ORACLE_CELL))
    axis = (np.arange(n) + 0.5) * ORACLE_CELL
    pts = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    keep = scene.vehicle.clearance + ORACLE_CELL * math.sqrt(3) / 2 + 1e-9
    free = np.ones(len(pts), bool)
    for o in scene.obstacles:
        free &= _oracle_distance(o, pts) > keep
    free = free.reshape(n, n, n)
    reach = np.zeros_like(free)
    s, g = (tuple(int(k) for k in np.asarray(p) // ORACLE_CELL) for p in (scene.start, scene.goal))
    if not (free[s] and free[g]):
        return False
    reach[s] = True
    while True:
        grown = reach.copy()
        grown[1:] |= reach[:-1]
        grown[:-1] |= reach[1:]
        grown[:, 1:] |= reach[:, :-1]
        grown[:, :-1] |= reach[:, 1:]
        grown[:, :, 1:] |= reach[:, :, :-1]
        grown[:, :, :-1] |= reach[:, :, 1:]
        grown &= free
        if grown[g]:
            return True
        if (grown == reach).all():
            return False
        reach = grown


def test_random_pockets_never_falsely_unreachable():
    t0 = time.perf_counter()
    reachable = closed_count = 0
    for seed in range(24):
        scene, closed = random_pocket(seed)
        result = plan(scene, max_expansions=2)  # the search starved: the grid decides
        if closed:
            closed_count += 1
            assert result.status is Status.UNREACHABLE and PROOF in result.reason, (seed, result.reason)
            continue
        if result.ok:
            assert _free_at(scene, result.path, scene.vehicle.clearance), seed
        if oracle_reachable(scene):
            reachable += 1
            assert result.ok, (seed, result.status, result.reason)
    assert closed_count >= 3 and reachable >= 10  # the draw still holds both kinds
    assert time.perf_counter() - t0 < 30
