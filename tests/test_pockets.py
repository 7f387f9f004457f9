"""Random pockets against an oracle independent of the planner (tests/pocket_oracle.py).

Rings of circles, rectangles, convex polygons and ellipses with the gap in any direction, closed
rings, nested rings and U shapes opening every way, the start outside at any bearing. The planner
must say ``unreachable`` exactly when shapely finds start and goal in different components of the
free space, and its path may not be shorter than the oracle's (a lower bound: its polygons lie
inside the grown obstacles). The complete fallback (the search starved of expansions) must also
come within 1 % of the oracle's shortest length. A fixed seed here (conftest.py derandomises
hypothesis); the long randomised run is bench/pockets.py.
"""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner import plan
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
