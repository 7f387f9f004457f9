"""The wall-aware lower bound (planner.subgoal.walls): exact round one wall, a lower bound of planned lengths, consistent."""

import math

import numpy as np
import pytest

from planner.planning import plan
from planner.scene import Scene
from planner.subgoal.walls import wall_bound

WALL = {
    "type": "box",
    "center": [20, 20, 5],
    "size": [2, 30, 12],
}  # x 19..21, y 5..35, floor to above the ceiling


def _scene(obstacles, start, goal, clearance=0.0):
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [40, 40, 10]},
            "start": start,
            "goal": goal,
            "vehicle": {"clearance": clearance},
            "obstacles": obstacles,
        }
    )


def test_no_full_height_obstacle_gives_no_bound():
    low = {"type": "box", "center": [20, 20, 2], "size": [2, 30, 4]}
    scene = _scene([low], [5, 20, 1], [35, 20, 1])
    assert wall_bound(scene.obstacles, 0.0, scene.bounds, scene.goal_point) is None


def test_round_one_wall_is_exact():
    scene = _scene([WALL], [5, 20, 1], [35, 20, 4])
    bound = wall_bound(scene.obstacles, 0.0, scene.bounds, scene.goal_point)
    # Ground track: (5, 20) -> corner (19, 35) -> corner (21, 35) -> (35, 20); height 1 -> 4 along it.
    ground = math.hypot(14, 15) + 2 + math.hypot(14, 15)
    assert bound.distance_2d(scene.start_point) == pytest.approx(ground, rel=1e-6)
    assert bound(scene.start_point) == pytest.approx(math.hypot(ground, 3), rel=1e-6)
    # A point that sees the goal gets the straight line.
    p = np.array([30.0, 20.0, 2.0])
    assert bound(p) == pytest.approx(float(np.linalg.norm(p - scene.goal_point)))


def test_bound_never_exceeds_the_planned_length_and_is_consistent():
    rng = np.random.default_rng(3)
    walls = [
        WALL,
        {"type": "cylinder", "base": [30, 12, -1], "radius": 3, "height": 12},
        {"type": "prism", "vertices": [[5, 28], [12, 26], [10, 34]], "z": [-1, 11]},
    ]
    goal = [36.0, 30.0, 5.0]
    scene = _scene(walls, [2, 2, 1], goal, clearance=0.5)
    bound = wall_bound(scene.obstacles, 0.5, scene.bounds, scene.goal_point)
    tested = 0
    for _ in range(40):
        p = rng.uniform([1, 1, 0.5], [39, 39, 9.5])
        if min(float(o.signed_distance(p[None, :])[0]) for o in scene.obstacles) < 0.6:
            continue
        s = _scene(walls, p.tolist(), goal, clearance=0.5)
        r = plan(s)
        if not r.ok:
            continue
        tested += 1
        h = bound(p)
        assert h >= float(np.linalg.norm(p - s.goal_point)) - 1e-9
        assert h <= r.length + 1e-6
        # Consistency along the planned path: h(a) <= |a b| + h(b).
        pts = np.asarray(r.path)
        for a, b in zip(pts, pts[1:]):
            assert bound(a) <= float(np.linalg.norm(b - a)) + bound(b) + 1e-6
    assert tested >= 20
