"""`--method paper` on overlapping obstacles: each overlapping group walked round as its convex hull."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.planning import plan
from planner.scene import Scene
from planner.shapes import Box, Cylinder, Sphere
from planner.subgoal.clusters import group_hull, grow_cluster, polygons_meet
from planner.subgoal.rules3d import _faces, first_face

DATA = Path(__file__).resolve().parents[1] / "planner" / "data"


def _two_boxes(b_center_y: float) -> Scene:
    """Box 0 is hit first; its nearer vertical edge (18, 26) lies inside box 1 when box 1 starts at y = 25."""
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [40, 40, 5]},
            "start": [5, 21, 1],
            "goal": [35, 21, 1],
            "obstacles": [
                {"type": "box", "center": [20, 20, 3], "size": [4, 12, 8]},
                {"type": "box", "center": [20, b_center_y, 3], "size": [12, 6, 8]},
            ],
        }
    )


def _clear_of_every_obstacle(scene: Scene, path) -> bool:
    """Dense samples of the path against the shapes' own signed distances (no fcl)."""
    pts = np.asarray(path, float)
    ts = np.linspace(0.0, 1.0, 200)[:, None]
    for a, b in zip(pts[:-1], pts[1:]):
        samples = a + ts * (b - a)
        if any(float(o.signed_distance(samples).min()) < -1e-6 for o in scene.obstacles):
            return False
    return True


@pytest.mark.parametrize("name", ["fig10-cuboids", "fig11-hybrid"])
def test_the_paper_walk_passes_the_overlapping_paper_scenes(name):
    scene = Scene.load(DATA / f"{name}.json")
    result = plan(scene, method="paper")
    assert result.status.value == "ok", result.reason
    assert result.extra["merged"]  # the scenes' overlapping obstacles were walked round as hulls
    assert _clear_of_every_obstacle(scene, result.path)


def test_a_foot_point_inside_a_neighbour_no_longer_stops_the_walk():
    scene = _two_boxes(28.0)
    result = plan(scene, method="paper")
    assert result.status.value == "ok", result.reason
    assert result.extra["merged"] == [[0, 1]]
    assert _clear_of_every_obstacle(scene, result.path)


def test_separate_obstacles_are_walked_as_the_paper_describes():
    scene = _two_boxes(32.0)  # box 1 pulled apart: y from 29
    result = plan(scene, method="paper")
    assert result.status.value == "ok", result.reason
    assert "merged" not in result.extra
    # Algorithm 4.1: P = (18, 21); the nearest foot point is on the vertical edge at y = 26.
    assert result.subgoals[0][:2] == pytest.approx((18.0, 26.0), abs=1e-3)


def test_a_group_hull_holds_its_members():
    members = [
        Box((0.0, 0.0, 2.0), (10.0, 2.0, 6.0), 30.0),
        Cylinder((4.0, 2.0, -1.0), 2.0, 5.0),
        Sphere((-3.0, -1.0, 3.0), 2.5),
    ]
    hull = group_hull(members)
    rng = np.random.default_rng(3)
    pts = rng.uniform([-8, -8, -2], [8, 8, 8], size=(4000, 3))
    for o in members:
        inside = pts[o.signed_distance(pts) < 0]
        assert len(inside) and float(hull.signed_distance(inside).max()) <= 1e-9


def test_a_cluster_takes_in_what_its_hull_meets_and_no_more():
    # 0 and 1 overlap; the hull of the L they form reaches 2 (which meets neither); 3 stays apart.
    obstacles = (
        Box((0.0, 0.0, 2.0), (10.0, 2.0, 6.0)),
        Box((4.0, 5.0, 2.0), (2.0, 10.0, 6.0)),
        Box((0.5, 5.0, 2.0), (1.0, 1.0, 6.0)),
        Box((20.0, 20.0, 2.0), (2.0, 2.0, 6.0)),
    )
    far = [np.array([30.0, 30.0, 1.0])]
    members, hull = grow_cluster(obstacles, [0], far)
    assert members == [0, 1, 2]
    assert not polygons_meet(hull.footprint, obstacles[3].footprint)


def test_a_hull_that_would_hold_the_goal_is_not_formed():
    members = (Box((0.0, 0.0, 2.0), (10.0, 2.0, 6.0)), Box((4.0, 4.0, 2.0), (2.0, 10.0, 6.0)))
    goal = np.array([1.0, 3.0, 1.0])  # in the corner between the two, inside their hull
    assert grow_cluster(members, [0, 1], [goal]) is None


def test_first_face_from_a_point_on_the_boundary_is_the_face_it_lies_on():
    # S on the face x = 8 heading up and right: the face y = -2 is entered too, but behind S (t < 0).
    box = Box((10.0, 0.0, 2.0), (4.0, 4.0, 4.0))
    normals, offsets, _ = _faces(box.footprint, 0.0, 4.0)
    face, t = first_face(normals, offsets, np.array([8.0, 0.0, 1.0]), np.array([20.0, 5.0, 1.0]))
    assert t == 0.0 and np.allclose(normals[face], [-1, 0, 0])
