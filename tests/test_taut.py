"""Pulling a 3D path taut along its features (planner.refine.taut): closed forms checked by hand, clearance analytically."""

import math

import numpy as np
import pytest

from planner.collision import CollisionWorld
from planner.refine.taut import pull_taut
from planner.scene import Bounds
from planner.shapes import Box, Cylinder, Sphere

BOUNDS = Bounds((0.0, 0.0, 0.0), (40.0, 40.0, 20.0))
MARGIN = 1e-5


def _world(obstacles, clearance=0.0):
    return CollisionWorld(obstacles, clearance, 3, BOUNDS)


def _length(p):
    return float(np.linalg.norm(np.diff(np.asarray(p), axis=0), axis=1).sum())


def _clearance(obstacles, path, n=400):
    pts = np.vstack([a + np.linspace(0, 1, n)[:, None] * (b - a) for a, b in zip(path, path[1:])])
    return min(float(o.signed_distance(pts).min()) for o in obstacles)


def test_a_loose_wrap_round_a_tall_cylinder_becomes_tangent_arc_tangent():
    cyl = Cylinder((20.0, 20.0, -1.0), 3.0, 30.0)
    s, f = np.array([5.0, 20.0, 2.0]), np.array([35.0, 20.0, 6.0])
    # A wide, lopsided way round the side (counter-clockwise seen from above: the cylinder on the left).
    loose = [s, np.array([15.0, 15.0, 3.0]), np.array([20.0, 14.0, 4.0]), np.array([26.0, 15.0, 5.0]), f]
    keys = [None, (id(cyl), "side", 1), (id(cyl), "side", 2), (id(cyl), "side", 3), None]
    world = _world([cyl])
    out = pull_taut(world, np.array(loose), keys, MARGIN)
    assert out is not None
    d, r = 15.0, 3.0 + MARGIN
    ground = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    exact = math.hypot(ground, 4.0)  # the height follows the ground distance: the unrolled cylinder
    assert exact <= _length(out) <= exact * 1.001
    assert np.all(out[1:-1, 1] < 20.0)  # still on the side the search went
    assert _clearance([cyl], out) >= 0.0


def test_an_edge_vertex_slides_to_theorem_41s_optimum():
    box = Box((20.0, 20.0, 5.0), (4.0, 4.0, 30.0))
    s, f = np.array([10.0, 19.0, 2.0]), np.array([30.0, 19.0, 9.0])
    corner = 1  # footprint vertex (22, 18) grown
    world = _world([box])
    from planner.subgoal.helpers3d import extruded_frame

    poly = extruded_frame(box, MARGIN)[0]
    sw, se = poly[0], poly[corner]  # the two corners of the south face, sub-goals at wrong heights
    path = np.array([s, [*sw, 0.5], [*se, 8.5], f])
    out = pull_taut(
        world, path, [None, (id(box), "vertical", 0), (id(box), "vertical", corner), None], MARGIN
    )
    assert out is not None
    ground = [np.linalg.norm(sw - s[:2]), np.linalg.norm(se - sw), np.linalg.norm(f[:2] - se)]
    exact = math.hypot(sum(ground), f[2] - s[2])  # straight in the unfolded faces
    assert _length(out) == pytest.approx(exact, rel=1e-6)
    assert _length(out) < _length(path)


def test_rounded_edges_under_a_clearance_are_shorter_than_the_mitre_and_keep_it():
    box = Box((20.0, 20.0, 5.0), (4.0, 4.0, 30.0))
    clearance = 1.0
    margin = clearance + MARGIN
    from planner.subgoal.helpers3d import extruded_frame

    poly = extruded_frame(box, margin)[0]  # mitred corners, at clearance * sqrt(2) from the box's
    s, f = np.array([10.0, 19.0, 2.0]), np.array([30.0, 19.0, 2.0])
    path = np.array([s, [*poly[0], 2.0], [*poly[1], 2.0], f])
    keys = [None, (id(box), "vertical", 0), (id(box), "vertical", 1), None]
    out = pull_taut(_world([box], clearance), path, keys, margin)
    assert out is not None
    # Exact: tangent to the corner circle (centre (18, 18), radius 1), its arc, y = 17 to x = 22, and back.
    d = math.hypot(8.0, 1.0)
    arc = math.radians(270.0) - (math.pi - math.atan2(1.0, 8.0) + math.acos(1.0 / d))
    exact = 2 * math.sqrt(d * d - 1.0) + 4.0 + 2 * arc
    assert exact <= _length(out) <= exact + 2e-3
    assert _length(out) < _length(path) - 0.05  # the mitred corners cost ~0.06 here
    assert _clearance([box], out) >= clearance - 1e-6


def test_an_obstacle_the_pulled_path_runs_into_is_passed_round():
    # The search went wide round the cylinder, passing south of a post; the tangent from s to the
    # cylinder runs through the post, so the post's way round is inserted before pulling again.
    cyl = Cylinder((20.0, 20.0, -1.0), 3.0, 30.0)
    post = Box((12.0, 18.6, 5.0), (1.0, 0.6, 30.0))
    s, f = np.array([5.0, 20.0, 2.0]), np.array([35.0, 20.0, 2.0])
    loose = np.array([s, [15.0, 15.5, 2.0], [20.0, 15.0, 2.0], [25.0, 15.5, 2.0], f])
    keys = [None, (id(cyl), "side", 1), (id(cyl), "side", 2), (id(cyl), "side", 3), None]
    world = _world([cyl, post])
    assert world.path_free(loose)
    from planner.refine import taut

    plain = taut._elements(world, loose, keys, MARGIN)
    taut._sweep(plain, 40, 1e-9)
    assert taut._first_blocked(taut._Checker(world, 0.0), plain) is not None  # pulling alone cuts the post
    out = pull_taut(world, loose, keys, MARGIN)
    assert out is not None and world.path_free(out)
    assert _clearance([cyl, post], out) >= 0.0
    d, r = 15.0, 3.0
    tangent_only = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    assert tangent_only < _length(out) < _length(loose)


def test_a_pulled_path_is_never_longer_than_the_one_given():
    # Round the ball's top, beside a box: the shortest way round the ball alone (its side) runs into
    # the box; whatever the repair finds, a longer path than the search's is refused.
    ball = Sphere((20.0, 20.0, 10.0), 3.0)
    box = Box((20.0, 17.0, 10.0), (3.0, 1.0, 3.0))
    s, f = np.array([5.0, 19.0, 10.0]), np.array([35.0, 19.0, 10.0])
    path = np.array([s, [17.0, 19.5, 13.5], [23.0, 19.5, 13.5], f])
    keys = [None, (id(ball), "cell", 4, 10), (id(ball), "cell", 4, 11), None]
    world = _world([ball, box])
    assert world.path_free(path)
    out = pull_taut(world, path, keys, MARGIN)
    assert out is None or (world.path_free(out) and _length(out) <= _length(path))
