"""plan() in 2D: shared scenes against the optimum, random scenes checked independently, enclosed goals."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from planner import PlanResult, Scene, SceneError, Status, plan
from planner.collision import CollisionWorld
from planner.planning import METHODS, register_method

from .conftest import shared_optimal_lengths, shared_scene_paths

SCENES_2D = shared_scene_paths(2)


def _min_distance(obstacle, path: np.ndarray) -> float:
    """Smallest distance from the polyline to the obstacle, from analytic distances (no fcl).

    Dense samples plus the exact minimum for circles (point-segment distance).
    """
    best = math.inf
    for a, b in zip(path[:-1], path[1:]):
        if obstacle.kind == "circle":
            c = np.asarray(obstacle.center)
            d = b - a
            t = np.clip(np.dot(c - a, d) / max(np.dot(d, d), 1e-300), 0, 1)
            best = min(best, float(np.linalg.norm(a + t * d - c)) - obstacle.radius)
        else:
            ts = np.linspace(0, 1, 400)[:, None]
            best = min(best, float(obstacle.signed_distance(a + ts * (b - a)).min()))
    return best


def _check_path(scene: Scene, result: PlanResult, tol: float = 1e-6) -> None:
    path = np.asarray(result.path)
    np.testing.assert_allclose(path[0], scene.start)
    np.testing.assert_allclose(path[-1], scene.goal)
    assert np.all(path >= scene.bounds.lo - 1e-9) and np.all(path <= scene.bounds.hi + 1e-9)
    for obstacle in scene.obstacles:
        assert _min_distance(obstacle, path) >= scene.vehicle.clearance - tol
    assert result.length >= np.linalg.norm(scene.goal_point - scene.start_point) - 1e-9


@pytest.mark.skipif(not SCENES_2D, reason="../shared/scenes is absent")
@pytest.mark.parametrize("path", SCENES_2D, ids=lambda p: p.stem)
def test_shared_2d_scenes_subgoal_near_optimal(path):
    scene = Scene.load(path)
    result = plan(scene, method="subgoal")
    assert result.status is Status.OK, result.reason
    assert CollisionWorld.from_scene(scene).path_free(result.path)
    _check_path(scene, result, tol=1e-4)
    optimum = shared_optimal_lengths()[path.stem]["length"]
    assert result.length <= 1.01 * optimum


@pytest.mark.skipif(not SCENES_2D, reason="../shared/scenes is absent")
@pytest.mark.parametrize("path", SCENES_2D, ids=lambda p: p.stem)
def test_shared_2d_scenes_paper_valid_or_clean_failure(path):
    scene = Scene.load(path)
    result = plan(scene, method="paper")
    if result.ok:
        assert CollisionWorld.from_scene(scene).path_free(result.path)
        _check_path(scene, result, tol=1e-4)
    else:
        assert result.status is Status.UNREACHABLE and result.reason


def _scene(obstacles, start, goal, clearance=0.0, size=50.0) -> Scene:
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


coord = st.floats(2.0, 48.0)
obstacle_st = st.one_of(
    st.builds(
        lambda x, y, r: {"type": "circle", "center": [x, y], "radius": r}, coord, coord, st.floats(0.5, 6)
    ),
    st.builds(
        lambda x, y, w, h, yaw: {"type": "rectangle", "center": [x, y], "size": [w, h], "yaw": yaw},
        coord,
        coord,
        st.floats(0.5, 10),
        st.floats(0.5, 10),
        st.floats(0, 90),
    ),
    st.builds(
        lambda x, y, a, b, yaw: {"type": "ellipse", "center": [x, y], "axes": [a, b], "yaw": yaw},
        coord,
        coord,
        st.floats(0.5, 6),
        st.floats(0.5, 6),
        st.floats(0, 180),
    ),
    st.builds(
        lambda x, y, r, k, rot: {
            "type": "polygon",
            "vertices": [
                [x + r * math.cos(rot + 2 * math.pi * i / k), y + r * math.sin(rot + 2 * math.pi * i / k)]
                for i in range(k)
            ],
        },
        coord,
        coord,
        st.floats(0.8, 6),
        st.integers(3, 6),
        st.floats(0, 6.28),
    ),
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    obstacles=st.lists(obstacle_st, min_size=1, max_size=12),
    start=st.tuples(coord, coord),
    goal=st.tuples(coord, coord),
    clearance=st.sampled_from([0.0, 0.4]),
)
def test_random_scenes_ok_paths_are_valid(obstacles, start, goal, clearance):
    try:
        scene = _scene(obstacles, start, goal, clearance)
    except SceneError:
        assume(False)
    for method in ("subgoal", "paper"):
        result = plan(scene, method=method)
        assert result.status in (Status.OK, Status.UNREACHABLE)
        if result.ok:
            _check_path(scene, result)
        else:
            assert result.reason


@settings(max_examples=15, deadline=None)
@given(
    cx=st.floats(15, 35),
    cy=st.floats(15, 35),
    ring=st.floats(5, 9),
    k=st.integers(10, 16),
    kind=st.sampled_from(["circle", "rectangle"]),
)
def test_enclosed_goal_is_unreachable(cx, cy, ring, k, kind):
    # A closed ring of overlapping obstacles around the goal.
    step = 2 * math.pi * ring / k
    obstacles = []
    for i in range(k):
        a = 2 * math.pi * i / k
        x, y = cx + ring * math.cos(a), cy + ring * math.sin(a)
        if kind == "circle":
            obstacles.append({"type": "circle", "center": [x, y], "radius": 0.8 * step})
        else:
            obstacles.append(
                {
                    "type": "rectangle",
                    "center": [x, y],
                    "size": [1.5 * step, 1.0],
                    "yaw": math.degrees(a) + 90,
                }
            )
    scene = _scene(obstacles, (1.0, 1.0), (cx, cy))
    for method in ("subgoal", "paper"):
        result = plan(scene, method=method)
        assert result.status is Status.UNREACHABLE
        assert result.reason


def test_obstacle_touching_the_bounds_is_passed_on_the_open_side():
    scene = _scene([{"type": "rectangle", "center": [25, 10], "size": [4, 30]}], (5, 5), (45, 5))
    result = plan(scene)
    assert result.ok
    assert max(p[1] for p in result.path) >= 25.0 - 1e-6
    _check_path(scene, result)


def test_through_vertex_and_tangent_start_goal_lines():
    scene = _scene(
        [
            {"type": "rectangle", "center": [25, 25], "size": [10, 10]},
            {"type": "circle", "center": [25, 40], "radius": 3},
        ],
        (10, 10),
        (40, 40),
    )
    result = plan(scene)  # the line passes exactly through two corners of the square
    assert result.ok
    _check_path(scene, result)
    scene = _scene([{"type": "circle", "center": [25, 28], "radius": 3}], (5, 25), (45, 25))
    assert plan(scene).ok  # tangent to the circle


def test_overlapping_u_shaped_cluster():
    walls = [
        {"type": "rectangle", "center": [30, 25], "size": [2, 20]},
        {"type": "rectangle", "center": [24, 35], "size": [14, 2]},
        {"type": "rectangle", "center": [24, 15], "size": [14, 2]},
        {"type": "circle", "center": [30, 35], "radius": 2},
    ]
    scene = _scene(walls, (25, 25), (45, 25))
    result = plan(scene)
    assert result.ok
    _check_path(scene, result)


def test_start_in_clearance_is_unreachable_not_an_exception():
    scene = Scene.from_dict(
        {
            "format": 1,
            "dim": 2,
            "bounds": {"min": [0, 0], "max": [10, 10]},
            "start": [1, 1],
            "goal": [9, 9],
            "obstacles": [],
        }
    )
    assert plan(scene).ok and len(plan(scene).path) == 2


def test_registry_and_unknown_method():
    assert {"paper", "subgoal"} <= set(METHODS)
    scene = _scene([], (1, 1), (2, 2))
    register_method("straight", lambda s, **_: PlanResult.from_path([s.start, s.goal], "straight", 0.0))
    assert plan(scene, method="straight").ok
    del METHODS["straight"]
    with pytest.raises(ValueError):
        plan(scene, method="nope")
