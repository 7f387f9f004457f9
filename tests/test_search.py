"""The generic best-first search with a toy rule (no shape-specific code involved)."""

from __future__ import annotations

import numpy as np

from planner.collision import CollisionWorld
from planner.obstacles import Circle
from planner.search import subgoal_search


def _square_rule(obstacle, s, f, margin):
    """Corners of the obstacle's bounding square grown by margin: points, not chains."""
    c = np.asarray(obstacle.center)
    r = obstacle.radius + margin
    return [c + r * 1.5 * np.array(d) for d in ((1, 1), (1, -1), (-1, 1), (-1, -1))]


def test_search_with_point_candidates_finds_a_free_path():
    world = CollisionWorld([Circle((5.0, 0.0), 1.0)], clearance=0.0, dim=2)
    out = subgoal_search(world, (0.0, 0.0), (10.0, 0.0), _square_rule, 1e-6)
    assert out.path is not None
    assert world.path_free(out.path)
    assert out.expansions > 0


def test_search_without_candidates_reports_enclosure():
    world = CollisionWorld([Circle((5.0, 0.0), 1.0)], clearance=0.0, dim=2)
    out = subgoal_search(world, (0.0, 0.0), (10.0, 0.0), lambda *a: [], 1e-6)
    assert out.path is None and "enclosed" in out.reason


def test_search_budget():
    world = CollisionWorld([Circle((5.0, 0.0), 1.0)], clearance=0.0, dim=2)
    rng = np.random.default_rng(0)

    def endless(obstacle, s, f, margin):  # fresh random points every call: never a finite set
        return [np.array([5.0, 0.0]) + rng.normal(0, 0.3, 2)]

    out = subgoal_search(world, (0.0, 0.0), (10.0, 0.0), endless, 1e-6, max_expansions=50)
    assert out.path is None and "budget" in out.reason
