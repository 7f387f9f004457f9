"""The registry of per-shape sub-goal rules, keyed by obstacle class.

A rule answers two questions about one blocking obstacle, in any dimension:

``candidates(obstacle, s, f, margin) -> list[ndarray]``
    The alternative sub-goals for passing `obstacle` on the way s -> f: both
    sides in 2D (in 3D also over the top and the other faces' edges). Every
    point lies outside the obstacle grown by `margin` (= clearance + a small
    epsilon), so a straight segment between two such points that the
    collision world accepts keeps the clearance. The search
    (`planner.subgoal.search`) explores all of them best-first; a rule should return
    points from a finite set per obstacle (its vertices, or fixed points
    hugging a curve) so that an enclosed goal exhausts the search instead of
    running it forever. Order does not matter; the list may be empty. An
    element may also be a chain, shape (k, d): points visited in order, the
    last one the sub-goal (the 2D rules return the way around a hull so).

``paper_subgoal(obstacle, s, f, hit_point, margin) -> ndarray | None``
    The paper's single greedy choice (Algorithm 3.1, Theorems 3.1/3.2,
    Sec. 3.2 tangents, Algorithm 4.1). `hit_point` is where s -> f first
    enters the obstacle grown by the clearance. Returns one point, shape
    (d,), or a short chain of points to visit in order, shape (k, d)
    (Algorithm 3.1's "sub-goals O2 and O3"), or None when the rule has no
    answer (the greedy walk then reports failure). A rule registered with
    ``paper_in_bounds=True`` also receives ``in_bounds(point) -> bool``: the
    3D rules pass over the world's ceiling and floor only where they can
    (a top edge above the ceiling is no sub-goal).

Rules register with `register(cls, candidates=..., paper=...)`; lookup walks
the class's MRO, so a rule for a base class serves its subclasses.
`planner.subgoal.rules2d` registers the 2D shapes, `planner.subgoal.rules3d`
the 3D ones, each on import; `planner.subgoal.rules` imports both at module
level and answers the lookups, so the registry is complete once it is imported.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class Detour:
    """Points visited in order, each known to the closed set by its key (any hashable).

    What a rule may return instead of a bare point or chain, naming the
    feature each point stands for (`planner.subgoal.search`).
    """

    points: Array  # (k, d)
    keys: tuple


Alternative = Array | Detour  # a point (d,), a chain (k, d), or a Detour
# The obstacle is Any: a rule is registered for its own shape class, a relation between the key and
# the function's first parameter that the type system cannot state for the registry as a whole.
CandidatesFn = Callable[[Any, Array, Array, float], Sequence[Alternative]]
PaperFn = Callable[..., Array | None]  # (obstacle, s, f, hit_point, margin[, in_bounds=]) -> point(s) or None


@dataclass(frozen=True)
class Rule:
    """One shape's sub-goal rule: search alternatives and the paper's greedy pick."""

    candidates: CandidatesFn
    paper: PaperFn | None = None
    paper_in_bounds: bool = False  # the paper rule takes in_bounds=


_RULES: dict[type, Rule] = {}


def register(
    cls: type, *, candidates: CandidatesFn, paper: PaperFn | None = None, paper_in_bounds: bool = False
) -> None:
    """Register (or replace) the rule for obstacles of class `cls`."""
    _RULES[cls] = Rule(candidates=candidates, paper=paper, paper_in_bounds=paper_in_bounds)


def rules() -> dict[type, Rule]:
    """The live registry (class -> rule)."""
    return _RULES
