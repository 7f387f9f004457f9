"""Random pockets against an oracle independent of the planner (tests/pocket_oracle.py).

Rings of circles, rectangles, convex polygons and ellipses with the gap in any direction, closed
rings, nested rings and U shapes opening every way, the start outside at any bearing. The planner
must say ``unreachable`` exactly when shapely finds start and goal in different components of the
free space, and its path may not be shorter than the oracle's (a lower bound: its polygons lie
inside the grown obstacles). The complete fallback (the search starved of expansions) must also
come within 1 % of the oracle's shortest length, and so must the default (the search with the
visibility graph as a competitor) on pockets where the plain search does not.

The same pockets lifted to 3D (tests/pocket_oracle3d.py: full-height cylinders, boxes and prisms,
start and goal at random heights) must be ``unreachable`` exactly when their footprints separate
start and goal, and every path must run from the start to the goal, pass the planner's collision
certificate and be no shorter than the oracle's 3D lower bound; the fallback alone comes within 1 %
of it, and so does the default (the ground track's visibility graph as a competitor) on lifted
pockets where the plain search does not. A fixed seed here (conftest.py derandomises hypothesis); the long randomised runs are
bench/pockets.py (``--dim 3`` for the lifted scenes).
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from shapely.geometry import Polygon as ShapelyPolygon

from planner import plan
from planner.complete.fallback import ground_track, near_ellipse
from planner.pipeline import COMPETE_DETOUR
from planner.result import Status
from planner.scene import Scene
from planner.shapes import Circle, Polygon
from tests.pocket_oracle import KINDS, SHAPES, _grown, connected, pocket_scene, shortest_length
from tests.pocket_oracle3d import circumscribed_polygon, footprint_scene, lower_bound3d, pocket_scene3d

LOWER_BOUND_SLACK = 1e-3  # the oracle's inscribed polygons (16 segments a quarter) lie this close to the arcs


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.sampled_from(SHAPES))
def test_pockets_are_unreachable_exactly_when_enclosed(seed, shape):
    data, by_construction = pocket_scene(seed, shape=shape)
    scene = Scene.from_dict(data)
    reachable = connected(data)
    assert reachable == by_construction, data["name"]
    optimum = shortest_length(data) if reachable else float("inf")
    for budget in ({}, {"max_expansions": 2}):  # the search, then the complete fallback alone
        result = plan(scene, **budget)
        if not reachable:
            assert result.status is Status.UNREACHABLE, (data["name"], budget, result.reason)
            assert "different connected components" in result.reason
            continue
        assert result.ok, (data["name"], budget, result.status, result.reason)
        assert result.length >= optimum * (1 - LOWER_BOUND_SLACK), data["name"]
        if budget:
            assert result.length <= optimum * 1.01, (data["name"], result.length / optimum)


# Pockets where the plain search (no competitor) came out more than 1 % above the oracle's optimum
# (bench/pockets.py, seeds 0..249): rings of polygons or ellipses, nested rings of circles, polygons, ellipses.
COMPETED_SEEDS = (16, 28, 77, 127, 148, 204, 249)


def test_the_competitor_brings_the_search_within_one_percent_in_pockets():
    plain_ratios = []
    for seed in COMPETED_SEEDS:
        data, _ = pocket_scene(seed)
        scene = Scene.from_dict(data)
        optimum = shortest_length(data)
        plain = plan(scene, compete=False)
        best = plan(scene)
        assert plain.ok and best.ok, data["name"]
        plain_ratios.append(plain.length / optimum)
        assert best.length <= plain.length + 1e-9, data["name"]
        assert optimum * (1 - LOWER_BOUND_SLACK) <= best.length <= 1.01 * optimum, (
            data["name"],
            best.length / optimum,
        )
        if best.length < plain.length:
            assert best.extra.get("complete_competitor"), data["name"]
    assert max(plain_ratios) > 1.01  # the set still holds the scenes the competitor is for


def test_no_competitor_for_a_small_detour():
    data = {
        "format": 1,
        "dim": 2,
        "bounds": {"min": [0, 0], "max": [20, 20]},
        "start": [1, 10],
        "goal": [19, 10],
        "obstacles": [{"type": "circle", "center": [10, 10], "radius": 1}],
    }
    result = plan(Scene.from_dict(data))
    assert result.ok and not result.extra.get("complete_competitor")
    assert result.length < COMPETE_DETOUR * 18


def test_near_ellipse_keeps_the_boxes_a_short_path_may_meet():
    lo = np.array([[4.0, -1.0], [4.0, 5.0], [20.0, -1.0], [-3.0, -1.0]])
    hi = lo + 2.0
    # start (0, 0), goal (10, 0), paths at most 12 long: the ellipse reaches y = +-3.3 and x = -1 .. 11
    assert near_ellipse(lo, hi, (0, 0), (10, 0), 12.0).tolist() == [0, 3]


def _check_lifted(data: dict, result, bound: float, complete: bool) -> None:
    """A lifted pocket's result against the oracle's lower bound (inf: the footprints separate start and goal)."""
    if bound == float("inf"):
        assert result.status is Status.UNREACHABLE, (data["name"], result.status, result.reason)
        assert "different connected components" in result.reason
        return
    assert result.ok, (data["name"], result.status, result.reason)  # ok: the path passed the collision check
    path = np.asarray(result.path, float)
    assert path.shape[1] == 3
    assert np.array_equal(path[0], data["start"]) and np.array_equal(path[-1], data["goal"]), data["name"]
    assert result.length >= bound * (1 - LOWER_BOUND_SLACK), (data["name"], result.length / bound)
    if complete:
        assert result.length <= bound * 1.01, (data["name"], result.length / bound)


# Lifted pockets where the plain search came out more than 1 % above the oracle's lower bound
# (bench/pockets.py --dim 3, seeds 0..199): rings of polygons, a nested ring of rectangles.
COMPETED_SEEDS_3D = (47, 69, 151)


def test_the_ground_track_competitor_brings_the_3d_search_within_one_percent_in_pockets():
    plain_ratios = []
    for seed in COMPETED_SEEDS_3D:
        data, foot, _ = pocket_scene3d(seed)
        scene = Scene.from_dict(data)
        bound = lower_bound3d(data, foot)
        plain = plan(scene, compete=False)
        best = plan(scene)
        plain_ratios.append(plain.length / bound)
        _check_lifted(data, best, bound, complete=True)
        assert best.length < plain.length and best.extra.get("complete_competitor"), data["name"]
    assert max(plain_ratios) > 1.01  # the set still holds the scenes the competitor is for


def test_no_ground_track_competitor_where_an_obstacle_leaves_room_above():
    data = {
        "format": 1,
        "dim": 3,
        "bounds": {"min": [0, 0, 0], "max": [20, 20, 10]},
        "start": [1, 10, 2],
        "goal": [19, 10, 2],
        "obstacles": [{"type": "box", "center": [10, 9.5, 2.5], "size": [2, 19, 5]}],
    }
    scene = Scene.from_dict(data)
    assert ground_track(scene) is None
    result = plan(scene)
    assert result.ok and not result.extra.get("complete_competitor")


# Every shape with every kind of element (a U shape is three rectangles whatever the kind) once, on top of the drawn examples.
COMBINATIONS = [(s, k) for s in SHAPES if s != "u" for k in KINDS] + [("u", KINDS[0])]


def _every_combination(test):
    for i, (shape, kind) in enumerate(COMBINATIONS):
        test = example(1000 + i, shape, kind)(test)
    return test


@settings(max_examples=24, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(0, 2**31 - 1), st.sampled_from(SHAPES), st.sampled_from(KINDS))
@_every_combination
def test_lifted_pockets_are_unreachable_exactly_when_enclosed(seed, shape, kind):
    data, foot, by_construction = pocket_scene3d(seed, shape=shape, kind=kind)
    bound = lower_bound3d(data, foot)
    assert (bound < float("inf")) == by_construction, data["name"]
    scene = Scene.from_dict(data)
    for budget in ({}, {"max_expansions": 2}):  # the search, then the complete fallback alone
        _check_lifted(data, plan(scene, **budget), bound, complete=bool(budget))


def test_lifted_closed_rings_of_every_kind_are_unreachable():
    for seed, kind in enumerate(KINDS):
        data, foot, by_construction = pocket_scene3d(seed, shape="closed", kind=kind)
        assert not by_construction and not connected(foot), data["name"]
        result = plan(Scene.from_dict(data))
        assert result.status is Status.UNREACHABLE, (data["name"], result.status, result.reason)
        assert "different connected components" in result.reason


def test_a_lifted_pocket_is_its_footprint_scene_in_ground_track():
    for seed, kind in enumerate(KINDS):
        data, foot, _ = pocket_scene3d(seed, shape="ring", kind=kind)
        track = ground_track(Scene.from_dict(data))
        assert track is not None and len(track) == len(foot["obstacles"]), data["name"]
        for wall, o in zip(track, foot["obstacles"]):
            if o["type"] == "circle":
                assert isinstance(wall, Circle) and wall.radius == o["radius"]
            else:  # the same polygon as the oracle's (rectangle or polygon)
                assert isinstance(wall, Polygon)
                assert _grown(o, 0.0).symmetric_difference(ShapelyPolygon(wall.points)).area < 1e-9


def test_the_circumscribed_polygon_holds_the_ellipse():
    ellipse = {"type": "ellipse", "center": [3.0, -2.0], "axes": [2.0, 0.7], "yaw": 37.0}
    poly = Polygon(tuple(map(tuple, circumscribed_polygon(ellipse))))
    t = np.linspace(0, 2 * np.pi, 2000)
    yaw = np.radians(ellipse["yaw"])
    x, y = 2.0 * np.cos(t), 0.7 * np.sin(t)
    rim = np.column_stack([3 + x * np.cos(yaw) - y * np.sin(yaw), -2 + x * np.sin(yaw) + y * np.cos(yaw)])
    d = poly.signed_distance(rim)
    assert d.max() < 0 and d.max() > -1e-3  # inside, and touching it where each edge is tangent
    scene = footprint_scene(pocket_scene(4, shape="ring", kind="ellipse")[0])
    assert {o["type"] for o in scene["obstacles"]} == {"polygon"}
