"""Best-first search over sub-goal alternatives, the same in 2D and 3D.

The paper's "list of tree" made into a real search tree. A node is a point
the path has reached (start, sub-goals); an entry on the open list is a
chain of points to visit from a node, ranked by
``g(node) + chain length + |chain end - goal|`` (A* with the straight-line
heuristic). Edges are checked lazily when an entry is popped: the first
blocking obstacle of a segment (the collision world's `first_hit`) asks its
shape's rule (`planner.subgoal.rules`) for the alternatives around it, each
pushed as a new entry that then carries on to the point it was heading for.
Every reached point is closed, so overlapping obstacles, U-shaped clusters
and tangent start-goal lines cannot make the search loop; as the rules
return sub-goals from a finite set per obstacle, an enclosed goal exhausts
the open list and the search reports it.

A rule may name the *feature* a sub-goal stands for (a `Detour`: points and
one key each, e.g. "vertical edge 2 of obstacle 7"): the closed set then
knows the point by that key, so the feature is reached once, by the
cheapest way the search finds first, whatever height it is reached at. The
3D rules do so: their points slide continuously along edges and round
curved solids, and keying them by feature keeps the set finite and the
search small; the tightening afterwards moves each point to its optimum.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from planner.subgoal.registry import CandidatesFn, Detour

Array = np.ndarray

__all__ = ["Detour", "SearchResult", "point_key", "subgoal_search"]


@dataclass(frozen=True)
class SearchResult:
    path: Array | None  # (n, d) start -> goal, None when no path was found
    expansions: int
    reason: str = ""
    keys: tuple = ()  # per path point, the key the closed set knew it by (a rule's feature, or the point)
    budget: bool = (
        False  # the search stopped on its budget (expansions or seconds), not on an empty open list
    )


_DIGITS = (7, 7, 7)


def point_key(p) -> tuple:
    """The closed-set key of a point given as floats: its coordinates rounded to 7 decimals."""
    return tuple(map(round, p, _DIGITS))


def _key(p: Array) -> tuple:
    return point_key(p.tolist())


Step = tuple  # (point as a tuple of floats, closed-set key, or None for the point's own `point_key`)


def _steps(alt) -> list[Step]:
    """A rule's alternative as (point, closed-set key) pairs: a Detour, a point (d,) or a chain (k, d).

    Points are carried as tuples of floats: the search's bookkeeping (costs,
    keys, bounds) is plain-float arithmetic, where numpy's per-call overhead
    dominated; only collision queries and rules see arrays. A plain point's
    key is left to be computed when the search first needs it (most points
    of a pushed chain are never walked).
    """
    if isinstance(alt, Detour):
        return list(zip(map(tuple, np.asarray(alt.points, float).tolist()), alt.keys))
    alt = np.asarray(alt, float)
    rows = [alt.tolist()] if alt.ndim == 1 else alt.tolist()
    return [(tuple(r), None) for r in rows]


def subgoal_search(
    world,
    start,
    goal,
    candidates: CandidatesFn,
    margin: float,
    max_expansions: int = 20000,
    time_limit_s: float = 5.0,
    lower_bound: Callable[[Array], float] | None = None,
    bound_after: int = 0,
    weight: float = 1.0,
) -> SearchResult:
    """Shortest sequence of sub-goals from start to goal found best-first.

    `world` is a `CollisionWorld` (first_hit, in_bounds, obstacles; a
    `first_hit_chain` when it has one); `candidates(obstacle, s, f, margin)`
    returns alternatives as points (d,) or chains (k, d) visited in order (or
    `Detour`s). `max_expansions` and `time_limit_s` bound the work for rules
    whose sub-goals are not from a finite set.
    `lower_bound(p)`, when given, is a consistent lower bound on the path
    length from p to the goal better informed than the straight line (e.g.
    `planner.subgoal.walls`); it is costly, so an entry is ranked by the straight
    line when pushed and re-ranked by the bound at its first point when it
    comes to the top (lazy evaluation keeps the best-first order). The bound
    is first asked once `bound_after` expansions have not found the goal
    (any consistent bound at least the straight line may join mid-search:
    the entries expanded before were ranked by a lower, still valid one), so
    a search the straight line guides well never pays for building it.

    A popped entry's chain is walked up to its first closed key; the
    segments of that walk are checked together (`first_hit_chain`: one
    vectorised bounding-box test for the whole chain), and the walk stops at
    the first blocked one exactly as a segment-by-segment walk would. An
    entry whose first point is already closed when it would be pushed is
    not pushed: popping it could only find that point closed.

    `weight` > 1 ranks by g + weight x (straight line to the goal), weighted
    A*: the path found is at most `weight` times the best one over the same
    sub-goals, and a search across a long field of obstacles expands a
    fraction of the entries (the 2D planner's `SEARCH_WEIGHT`). With a
    `lower_bound` keep it 1: the re-ranking compares unweighted bounds.
    """
    deadline = time.perf_counter() + time_limit_s
    dist = math.dist
    goal_t = tuple(np.asarray(goal, float).tolist())
    start_t = tuple(np.asarray(start, float).tolist())
    goal_key = point_key(goal_t)
    points: list[tuple] = [start_t]
    keys: list = [point_key(start_t)]
    parent: list[int] = [-1]
    g: list[float] = [0.0]
    closed: dict[tuple, int] = {keys[0]: 0}
    heap: list = []
    counter = 0
    asked: set = set()
    expansions = 0
    chain_hit = getattr(world, "first_hit_chain", None)
    in_bounds = world.in_bounds
    bounds_memo: dict[tuple, bool] = {}

    def push(node: int, chain: list[Step]) -> None:
        nonlocal counter
        q0, k0 = chain[0]
        if (k0 if k0 is not None else point_key(q0)) in closed:
            return
        cost = g[node]
        prev = points[node]
        for q, _ in chain:
            cost += dist(prev, q)
            prev = q
        counter += 1
        heapq.heappush(heap, (cost + weight * dist(prev, goal_t), counter, node, chain, lower_bound is None))

    to_goal = [(goal_t, goal_key)]
    push(0, to_goal)
    while heap:
        rank, _, node, chain, ranked = heapq.heappop(heap)
        if not ranked and lower_bound is not None and expansions >= bound_after:
            first = chain[0][0]
            better = g[node] + dist(points[node], first) + lower_bound(np.array(first))
            if better > rank + 1e-9:
                counter += 1
                heapq.heappush(heap, (better, counter, node, chain, True))
                continue
        # The steps this walk can reach: up to the first closed (or repeated) key, within the budget.
        seen = set()
        walk = [points[node]]
        chain_keys = []  # the keys of the steps looked at here, for the walk below
        room = max_expansions - expansions
        for q, k in chain:
            if k is None:
                k = point_key(q)
            chain_keys.append(k)
            if k in closed or k in seen or len(walk) > room:
                break
            seen.add(k)
            walk.append(q)
        blocked_at, blocked_hit, checked = -1, None, 0  # without a batched check: segment by segment below
        if chain_hit is not None and len(walk) > 1:
            checked = len(walk) - 1
            found = chain_hit(walk)
            if found is not None:
                blocked_at, blocked_hit = found
        cur = node
        for pos, (q, k) in enumerate(chain):
            if pos < len(chain_keys):
                k = chain_keys[pos]
            elif k is None:
                k = point_key(q)
            if k in closed:
                if cur != node:
                    push(cur, to_goal)
                break
            expansions += 1
            if expansions > max_expansions or (expansions % 64 == 0 and time.perf_counter() > deadline):
                return SearchResult(
                    None, expansions, f"search budget exhausted after {expansions} expansions", budget=True
                )
            if pos == blocked_at:
                hit = blocked_hit
            elif pos < checked:  # before the blocked segment of the checked walk: free
                hit = None
            else:
                hit = world.first_hit(points[cur], q)
            if hit is None:
                points.append(q)
                keys.append(k)
                parent.append(cur)
                g.append(g[cur] + dist(points[cur], q))
                cur = len(points) - 1
                closed[k] = cur
                if k == goal_key:
                    order = _backtrack(parent, cur)
                    return SearchResult(
                        np.array([points[i] for i in order]), expansions, keys=tuple(keys[i] for i in order)
                    )
                if pos == len(chain) - 1:
                    push(cur, to_goal)
                continue
            if cur != node:  # the chain stops short: its last reached point may still see the goal
                push(cur, to_goal)
            ask = (cur, hit.index, k)
            if ask in asked:
                break
            asked.add(ask)
            rest = [] if k == goal_key else list(chain[pos:])
            obstacle = world.obstacles[hit.index]
            for alt in candidates(obstacle, np.array(points[cur]), np.array(q), margin):
                alt_chain = _steps(alt)
                inside = []
                for step in alt_chain:
                    ok = bounds_memo.get(step[0])
                    if ok is None:
                        ok = bounds_memo[step[0]] = in_bounds(step[0])
                    if not ok:
                        break
                    inside.append(step)
                if not inside:
                    continue
                if len(inside) < len(alt_chain):
                    push(cur, inside)
                else:
                    push(cur, inside + rest)
            break
    return SearchResult(
        None, expansions, "every sub-goal around the blocking obstacles was explored: the goal is enclosed"
    )


def _backtrack(parent: list[int], node: int) -> list[int]:
    """Node indices from the start to `node`."""
    out = []
    while node >= 0:
        out.append(node)
        node = parent[node]
    return out[::-1]
