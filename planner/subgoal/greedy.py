"""The paper's greedy walk (Sec. 2.1): the blocking obstacle nearest to S, its rule's sub-goal, repeat.

The walk is the paper's as long as every sub-goal lies in free space. When
the rule of one obstacle gives a sub-goal inside another (the paper's
obstacles are separate, a scene's may overlap), the walk starts again with
those obstacles, and every obstacle their hull meets, as one convex obstacle
(`planner.subgoal.clusters`); the rest of the walk is the paper's again.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.collision import CollisionWorld
from planner.shapes import Obstacle
from planner.subgoal import rules as subgoal_rules
from planner.subgoal.clusters import grow_cluster

Array = np.ndarray
MAX_DEPTH = 20  # sub-goals nested within sub-goals before the walk gives up


@dataclass
class Walk:
    """The walk's path so far, its step count and, when it stopped short, why."""

    path: list[Array]
    steps: int = 0
    reason: str | None = None
    timeout: bool = False  # stopped by the step budget
    merged: list[list[int]] = field(default_factory=list)  # groups of scene indices walked round as one


@dataclass
class _Inside:
    """A sub-goal of obstacle `index` at `point` lies inside another obstacle."""

    index: int
    point: Array


class _Greedy:
    """One walk through one world; `label(i)` names obstacle i in failure reasons."""

    def __init__(self, world: CollisionWorld, margin: float, max_steps: int, label: Callable[[int], str]):
        self.world, self.margin, self.max_steps, self.label = world, margin, max_steps, label
        self.steps = 0
        self.out_of_steps = False

    def run(self, start: Array, goal: Array) -> tuple[list[Array], str | _Inside | None]:
        self.path = [start]
        self.visited = {tuple(np.round(start, 7))}
        return self.path, self._walk(goal, 0)

    def _walk(self, target: Array, depth: int) -> str | _Inside | None:
        """Walk from path[-1] to target; a reason (or the sub-goal inside a neighbour) on failure."""
        world = self.world
        while True:
            self.steps += 1
            if self.steps > self.max_steps:
                self.out_of_steps = True
                return "out of steps"
            cur = self.path[-1]
            hit = world.first_hit(cur, target)
            if hit is None:
                if not world.in_bounds(target):
                    return "a sub-goal lies outside the bounds"
                self.path.append(target)
                return None
            obstacle = world.obstacles[hit.index]
            sub = subgoal_rules.paper_subgoal(
                obstacle, cur, target, hit.point, self.margin, in_bounds=world.in_bounds
            )
            if sub is None:
                return f"no paper sub-goal for {self.label(hit.index)} ({type(obstacle).__name__})"
            for q in np.atleast_2d(sub):
                stop = self._step(np.asarray(q, float), hit.index, depth)
                if stop:
                    return stop

    def _step(self, q: Array, index: int, depth: int) -> str | _Inside | None:
        key = tuple(np.round(q, 7))
        if key in self.visited:
            return f"the greedy walk returns to a sub-goal at {self.label(index)}: it loops"
        if self.world.in_bounds(q) and not self.world.point_free(q):
            return _Inside(index, q)
        self.visited.add(key)
        if depth > MAX_DEPTH:
            return "sub-goals nest too deep"
        return self._walk(q, depth + 1)


def paper_walk(
    world: CollisionWorld,
    start: Array,
    goal: Array,
    margin: float,
    max_steps: int,
    make_world: Callable[[Sequence[Obstacle]], CollisionWorld],
) -> Walk:
    """The greedy walk from start to goal, overlapping obstacles merged where a sub-goal falls inside one."""
    obstacles = list(world.obstacles)
    origin = [[i] for i in range(len(obstacles))]
    steps = 0

    def label(i: int) -> str:
        members = origin[i]
        return f"obstacle {members[0]}" if len(members) == 1 else f"the hull of obstacles {members}"

    while True:
        greedy = _Greedy(world, margin, max_steps - steps, label)
        path, stop = greedy.run(start, goal)
        steps += greedy.steps
        merged = [o for o in origin if len(o) > 1]
        if greedy.out_of_steps:
            return Walk(path, steps, f"no path after {max_steps} greedy steps", True, merged)
        if not isinstance(stop, _Inside):
            return Walk(path, steps, stop, False, merged)
        merged_in = _merge(obstacles, origin, stop, (start, goal), margin, world.clearance)
        if isinstance(merged_in, str):
            return Walk(
                path,
                steps,
                f"a sub-goal of {label(stop.index)} lies inside an obstacle ({merged_in})",
                False,
                merged,
            )
        obstacles, origin = merged_in
        world = make_world(obstacles)


def _merge(
    obstacles: list[Obstacle],
    origin: list[list[int]],
    stop: _Inside,
    keep_out: tuple[Array, Array],
    margin: float,
    clearance: float,
) -> tuple[list[Obstacle], list[list[int]]] | str:
    """The obstacles with the cluster round the stray sub-goal as one hull, and their scene indices; or why not."""
    seed = [stop.index, *(j for j, o in enumerate(obstacles) if o.contains(stop.point, clearance))]
    grown = grow_cluster(obstacles, seed, keep_out, margin)
    if grown is None:
        return "the hull of the obstacles there would hold the start or the goal"
    members, hull = grown
    if len(members) < 2:
        return "no other obstacle there to merge it with"
    rest = [i for i in range(len(obstacles)) if i not in members]
    joined = sorted(k for i in members for k in origin[i])
    return [obstacles[i] for i in rest] + [hull], [origin[i] for i in rest] + [joined]
