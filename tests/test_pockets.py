"""Random pockets against an oracle independent of the planner (tests/pocket_oracle.py).

Rings of circles, rectangles, convex polygons and ellipses with the gap in any direction, closed
rings, nested rings and U shapes opening every way, the start outside at any bearing. The planner
must say ``unreachable`` exactly when shapely finds start and goal in different components of the
free space, and its path may not be shorter than the oracle's (a lower bound: its polygons lie
inside the grown obstacles). The complete fallback (the search starved of expansions) must also
come within 1 % of the oracle's shortest length, and so must the default (the search with the
visibility graph as a competitor) on pockets where the plain search does not. A fixed seed here (conftest.py derandomises
hypothesis); the long randomised run is bench/pockets.py.
"""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import plan
from planner.complete.fallback import near_ellipse
from planner.pipeline import COMPETE_DETOUR
from planner.result import Status
from planner.scene import Scene
from tests.pocket_oracle import SHAPES, connected, pocket_scene, shortest_length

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
