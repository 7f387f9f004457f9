"""3D sub-goal rules: Algorithm 4.1 by hand (Fig. 7), sphere and cylinder detours, fly-over vs around."""

import math

import numpy as np
import pytest

from planner.planning import plan
from planner.scene import Scene
from planner.shapes import Box
from planner.subgoal.helpers3d import best_on_segment
from planner.subgoal.rules3d import candidates_extruded, first_face, paper_extruded


def _scene(obstacles, start, goal, top=10.0, clearance=0.0):
    return Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [40, 40, top]},
            "start": start,
            "goal": goal,
            "vehicle": {"clearance": clearance},
            "obstacles": obstacles,
        }
    )


def test_algorithm_41_first_face_and_nearest_foot_point():
    # Fig. 7: S->F enters the face x = 8 at P = (8, 0, 1); the foot points on the face's edges (bar the
    # bottom) are (8, +-2, 1) on the verticals at distance 2 and (8, 0, 4) on the top edge at distance 3.
    box = Box((10.0, 0.0, 2.0), (4.0, 4.0, 4.0))
    chain = paper_extruded(box, np.array([0.0, 0, 1]), np.array([20.0, 0, 1]), None, 0.0)
    assert np.allclose(chain[0], [8, 2, 1]) or np.allclose(chain[0], [8, -2, 1])
    # Nearer to the top: the top edge's foot point wins.
    chain = paper_extruded(box, np.array([0.0, 0, 3]), np.array([20.0, 0, 3]), None, 0.0)
    assert np.allclose(chain[0], [8, 0, 4])


def test_eq7_face_parameter():
    box = Box((10.0, 0.0, 2.0), (4.0, 4.0, 4.0))
    from planner.subgoal.rules3d import _faces

    normals, offsets, _ = _faces(box.footprint, 0.0, 4.0)
    face, t = first_face(normals, offsets, np.array([0.0, 0, 1]), np.array([20.0, 0, 1]))
    assert t == pytest.approx(8 / 20)
    assert np.allclose(normals[face], [-1, 0, 0])


def test_theorem_41_optimum_on_edge():
    a, b = np.array([0.0, 1, 0]), np.array([0.0, 1, 10])
    s, f = np.array([-3.0, 0, 0]), np.array([3.0, 0, 6])
    p = best_on_segment(a, b, s, f)
    zs = np.linspace(0, 10, 2001)
    lengths = [np.linalg.norm(s - [0, 1, z]) + np.linalg.norm([0, 1, z] - f) for z in zs]
    assert p[2] == pytest.approx(zs[int(np.argmin(lengths))], abs=0.01)


def test_candidates_include_both_sides_and_the_top():
    box = Box((10.0, 0.0, 2.0), (4.0, 4.0, 4.0))
    c = candidates_extruded(box, np.array([0.0, 0, 1]), np.array([20.0, 0, 1]), 0.1)
    firsts = [d.points[0] for d in c]
    ys = sorted(round(p[1], 3) for p in firsts)
    assert ys[0] < -2.0 and ys[-1] > 2.0
    over = [d for d in c if d.points[0][2] > 4.0]
    assert over and len(over[0].points) == 2  # over the top: up at the entry edge, down after the exit edge
    assert all(p[2] > 4.0 for p in over[0].points)
    # Every point is keyed by the edge it stands for, so the search reaches each edge once.
    assert all(len(d.keys) == len(d.points) and all(k[0] == id(box) for k in d.keys) for d in c)


def test_sphere_detour_matches_the_great_circle():
    scene = _scene([{"type": "sphere", "center": [20, 20, 5], "radius": 3}], [5, 20, 5], [35, 20, 5], top=20)
    r = plan(scene)
    assert r.ok
    d, rho = 15.0, 3.0
    exact = 2 * math.sqrt(d * d - rho * rho) + rho * (math.pi - 2 * math.acos(rho / d))
    assert exact <= r.length <= exact * 1.01


def test_cylinder_detour_goes_round_when_it_is_tall():
    scene = _scene(
        [{"type": "cylinder", "base": [20, 20, -1], "radius": 3, "height": 30}], [5, 20, 2], [35, 20, 2]
    )
    r = plan(scene)
    assert r.ok
    d, rho = 15.0, 3.0
    exact = 2 * math.sqrt(d * d - rho * rho) + rho * (math.pi - 2 * math.acos(rho / d))
    assert exact <= r.length <= exact * 1.01
    assert max(p[2] for p in r.path) < 3


def test_low_box_is_flown_over_when_shorter():
    box = {"type": "box", "center": [20, 20, 1], "size": [4, 30, 2]}
    r = plan(_scene([box], [5, 20, 1], [35, 20, 1], top=10))
    assert r.ok and max(p[2] for p in r.path) >= 2.0
    assert r.length < 32


def test_ceiling_forbids_fly_over():
    box = {"type": "box", "center": [20, 20, 2], "size": [4, 30, 4]}
    r = plan(_scene([box], [5, 20, 1], [35, 20, 1], top=4.0))
    assert r.ok and max(p[2] for p in r.path) <= 4.0
    assert max(abs(p[1] - 20) for p in r.path) >= 15.0  # round an end of the wall


def test_containing_axes_hold_the_grown_ellipsoid():
    from planner.subgoal.rules3d import containing_axes

    rng = np.random.default_rng(5)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    for _ in range(200):
        a, m = rng.uniform(0.3, 9.0, 3), float(rng.uniform(0.0, 3.0))
        grown = np.sqrt(((a * u) ** 2).sum(axis=1)) + m  # support function of the ellipsoid grown by m
        assert np.all(np.sqrt(((containing_axes(a, m) * u) ** 2).sum(axis=1)) >= grown - 1e-9)
    # Adding the margin to each axis is not enough for an elongated ellipsoid.
    a, m = np.array([5.5, 3.3, 3.3]), 0.5
    assert np.any(np.sqrt((((a + m) * u) ** 2).sum(axis=1)) < np.sqrt(((a * u) ** 2).sum(axis=1)) + m - 1e-3)


def test_ellipsoid_detours_keep_the_margin_between_their_points():
    from planner.shapes import Ellipsoid
    from planner.subgoal.rules3d import candidates_ellipsoid

    e = Ellipsoid((28.9, 37.7, 7.3), (5.54, 3.51, 3.30), 72.0)
    s, f = np.array([3.3, 35.4, 4.2]), np.array([54.6, 32.0, 10.1])
    margin = 0.5
    detours = candidates_ellipsoid(e, s, f, margin)
    assert len(detours) >= 4
    for d in detours:
        chain = np.vstack([s, d.points])
        dense = np.concatenate(
            [a + np.linspace(0, 1, 50)[:, None] * (b - a) for a, b in zip(chain, chain[1:])]
        )
        assert e.signed_distance(dense).min() >= margin


def test_paper_rule_skips_foot_points_outside_the_world():
    # A box taller than the world: the nearest foot point from P is on the top edge, above the ceiling.
    box = Box((10.0, 0.0, 5.0), (2.0, 30.0, 12.0))
    s, f = np.array([0.0, 0.0, 9.0]), np.array([20.0, 0.0, 9.0])
    hit = np.array([9.0, 0.0, 9.0])
    free = paper_extruded(box, s, f, hit, 1e-6)
    assert free[0][2] > 10.0  # Algorithm 4.1 as written: over the top
    inside = paper_extruded(box, s, f, hit, 1e-6, in_bounds=lambda q: 0.0 <= q[2] <= 10.0)
    assert inside is not None and all(0.0 <= q[2] <= 10.0 for q in inside)
    assert abs(inside[0][1]) > 14.9  # round a vertical edge instead


@pytest.mark.parametrize(
    "obstacle",
    [
        {"type": "box", "center": [20, 20, 6], "size": [2, 2, 2]},
        {"type": "prism", "vertices": [[19, 19], [21, 19], [20, 21]], "z": [5, 7]},
        {"type": "cylinder", "base": [20, 20, 5], "radius": 1, "height": 2},
        {"type": "cone", "base": [20, 20, 5], "radius": 1, "height": 2},
        {"type": "sphere", "center": [20, 20, 6], "radius": 1},
        {"type": "ellipsoid", "center": [20, 20, 6], "axes": [1, 2, 1], "yaw": 10},
    ],
    ids=lambda o: o["type"],
)
def test_a_vertical_climb_through_a_solid_goes_round_it(obstacle):
    from tests.test_corners import analytic_clearance

    scene = _scene([obstacle], [20, 20, 1], [20, 20, 9.5], top=10, clearance=0.2)
    r = plan(scene)
    assert r.ok, r.reason
    assert analytic_clearance(scene.obstacles, np.asarray(r.path)) >= 0.2 - 1e-6
    assert r.length < 8.5 + 2 * 3.0  # out past the solid's side and back, not a long way round


def test_a_vertical_path_with_turning_radii_is_planned_or_refused_cleanly():
    scene = Scene.from_dict(
        {
            "format": 1,
            "dim": 3,
            "bounds": {"min": [0, 0, 0], "max": [40, 40, 20]},
            "start": [1, 1, 1],
            "goal": [1, 1, 2],
            "vehicle": {"r1": 3.0},
            "obstacles": [{"type": "sphere", "center": [5, 22, 0], "radius": 5}],
        }
    )
    r = plan(scene)
    assert r.ok and np.allclose(r.path, [[1, 1, 1], [1, 1, 2]])


def test_a_start_inside_the_containing_ellipsoid_steps_out_first():
    # A flat ellipsoid and a wide clearance: the containing ellipsoid reaches past points that keep the
    # clearance, so the way round begins by moving straight away from the centre.
    from planner.shapes import Ellipsoid
    from planner.subgoal.rules3d import candidates_ellipsoid, containing_axes

    e = Ellipsoid((10.0, 10.0, 10.0), (6.0, 5.0, 1.3), 40.0)
    s, f = np.array([10.0, 10.0, 12.9]), np.array([40.0, 20.0, 5.0])
    margin = 1.5
    assert e.signed_distance(s[None])[0] > margin
    assert np.linalg.norm(e.to_local(s[None])[0] / containing_axes(e.axes, margin)) < 1.0
    (out,) = candidates_ellipsoid(e, s, f, margin)
    seg = s + np.linspace(0, 1, 200)[:, None] * (out.points[0] - s)
    assert e.signed_distance(seg).min() >= margin
    r = plan(_scene([e.to_dict()], s.tolist(), f.tolist(), top=20, clearance=margin))
    assert r.ok, r.reason
