"""The generic best-first search with a toy rule (no shape-specific code involved)."""

from __future__ import annotations

import numpy as np

from planner.collision import CollisionWorld
from planner.shapes import Circle
from planner.subgoal.search import subgoal_search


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


class _SegmentBySegment:
    """A world without the batched chain check: the search walks a chain one first_hit at a time."""

    def __init__(self, world):
        self._world = world
        self.obstacles = world.obstacles
        self.in_bounds = world.in_bounds
        self.first_hit = world.first_hit


def test_batched_chain_walk_matches_the_segment_by_segment_walk():
    from planner.shapes import Rectangle
    from planner.subgoal import rules as subgoal_rules

    rng = np.random.default_rng(3)
    for _trial in range(12):
        obstacles = [Circle(tuple(rng.uniform(2, 18, 2)), float(rng.uniform(0.5, 2.0))) for _ in range(12)]
        obstacles += [
            Rectangle(tuple(rng.uniform(2, 18, 2)), tuple(rng.uniform(0.5, 3, 2)), float(rng.uniform(0, 90)))
            for _ in range(6)
        ]
        world = CollisionWorld(obstacles, clearance=0.2, dim=2)
        start, goal = np.array([0.0, rng.uniform(0, 20)]), np.array([20.0, rng.uniform(0, 20)])
        if not (world.point_free(start) and world.point_free(goal)):
            continue
        batched = subgoal_search(world, start, goal, subgoal_rules.candidates, 0.2 + 1e-5)
        plain = subgoal_search(
            _SegmentBySegment(CollisionWorld(obstacles, clearance=0.2, dim=2)),
            start,
            goal,
            subgoal_rules.candidates,
            0.2 + 1e-5,
        )
        assert batched.expansions == plain.expansions
        assert batched.keys == plain.keys and batched.reason == plain.reason
        assert (batched.path is None) == (plain.path is None)
        if batched.path is not None:
            np.testing.assert_array_equal(batched.path, plain.path)


def test_budget_counts_every_walked_step_with_the_batched_check():
    from planner.subgoal import rules as subgoal_rules

    world = CollisionWorld([Circle((5.0 + 3 * i, 0.0), 1.0) for i in range(4)], clearance=0.0, dim=2)
    full = subgoal_search(world, (0.0, 0.0), (20.0, 0.0), subgoal_rules.candidates, 1e-5)
    assert full.path is not None
    for budget in range(1, full.expansions):
        out = subgoal_search(
            world, (0.0, 0.0), (20.0, 0.0), subgoal_rules.candidates, 1e-5, max_expansions=budget
        )
        assert out.path is None and out.expansions == budget + 1 and "budget" in out.reason
