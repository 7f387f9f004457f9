"""The complete fallback: paths the search misses, proofs of enclosure, timeouts, start == goal."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from planner import plan
from planner.result import Status
from planner.scene import Scene


def _ring2d(gap: bool, clearance: float = 0.2) -> Scene:
    k = 12
    obstacles = [
        {"type": "circle", "center": [10 + 4 * math.cos(a), 10 + 4 * math.sin(a)], "radius": 1.3}
        for i, a in enumerate(2 * np.pi * np.arange(k) / k)
        if not (gap and i in (3, 4))  # the gap faces sideways (90-120 degrees) from the start's side
    ]
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 2,
            "bounds": {"min": [0, 0], "max": [20, 20]},
            "start": [18, 10],
            "goal": [10, 10],
            "vehicle": {"clearance": clearance},
            "obstacles": obstacles,
        }
    )


def _ring3d(gap: bool) -> Scene:
    k = 12
    obstacles = [
        {
            "type": "cylinder",
            "base": [10 + 4 * math.cos(a), 10 + 4 * math.sin(a), 0],
            "radius": 1.3,
            "height": 10,
        }
        for i, a in enumerate(2 * np.pi * np.arange(k) / k)
        if not (gap and i in (3, 4))
    ]
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [20, 20, 10]},
            "start": [18, 10, 2],
            "goal": [10, 10, 5],
            "vehicle": {"clearance": 0.2},
            "obstacles": obstacles,
        }
    )


def test_a_starved_search_falls_back_to_the_complete_method():
    scene = _ring2d(gap=True)
    full = plan(scene)
    assert full.ok
    starved = plan(scene, max_expansions=3)
    assert starved.ok and starved.extra.get("complete_fallback")
    assert starved.length <= full.length * 1.005


def test_a_closed_ring_is_proved_enclosed():
    result = plan(_ring2d(gap=False))
    assert result.status is Status.UNREACHABLE
    assert "different connected components" in result.reason


def test_full_height_walls_reduce_to_the_ground_track():
    scene = _ring3d(gap=True)
    result = plan(scene, max_expansions=3)
    assert result.ok and result.extra.get("complete_fallback")
    assert np.allclose(result.path[0], scene.start) and np.allclose(result.path[-1], scene.goal)
    closed = plan(_ring3d(gap=False), max_expansions=3)
    assert closed.status is Status.UNREACHABLE and "different connected components" in closed.reason


def test_a_budget_without_a_complete_method_is_a_timeout(monkeypatch):
    monkeypatch.setattr("planner.complete.fallback.available", lambda: False)  # a 2D scene without shapely
    result = plan(_ring2d(gap=True), max_expansions=3)
    assert result.status is Status.TIMEOUT and "budget" in result.reason


def test_a_3d_scene_off_the_ground_track_falls_back_to_the_grid():
    data = _ring3d(gap=True).to_dict()
    data["obstacles"].append({"type": "sphere", "center": [2, 2, 2], "radius": 0.5})
    result = plan(Scene.from_dict(data), max_expansions=3)
    assert result.ok and result.extra.get("complete_fallback")


def test_start_equal_to_goal_is_a_zero_length_path():
    for scene in (_ring2d(gap=True), _ring3d(gap=True)):
        data = scene.to_dict()
        data["goal"] = data["start"]
        for method in ("subgoal", "paper"):
            result = plan(Scene.from_dict(data), method=method)
            assert result.ok and result.length == 0.0 and len(result.path) == 1


def test_the_paper_walk_out_of_steps_is_a_timeout():
    # Fig. 9's walk takes nine steps. (In the ring the first sub-goal lies inside a neighbour whose hull
    # with the ring would hold the goal: that is `unreachable` after one step, planner.subgoal.greedy.)
    fig9 = Scene.load(Path(__file__).resolve().parents[1] / "planner" / "data" / "fig9-rectangles.json")
    result = plan(fig9, method="paper", max_steps=1)
    assert result.status is Status.TIMEOUT and "greedy steps" in result.reason
    ring = plan(_ring2d(gap=True), method="paper")
    assert ring.status is Status.UNREACHABLE and "would hold the start or the goal" in ring.reason
