"""Sub-goal rule lookup for any obstacle: the registry (`planner.subgoal.registry`) with every built-in rule.

Importing this module imports `rules2d` and `rules3d`, which register the 2D
and 3D shapes' rules; a rule for a base class serves its subclasses.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.subgoal import rules2d, rules3d  # noqa: F401  (register the built-in rules)
from planner.subgoal.registry import Alternative, Rule, register, rules

Array = np.ndarray

__all__ = ["Rule", "candidates", "paper_subgoal", "register", "registered", "rule_for"]


def rule_for(obstacle) -> Rule | None:
    """The rule registered for the obstacle's class (or a base class), else None."""
    for cls in type(obstacle).__mro__:
        rule = rules().get(cls)
        if rule is not None:
            return rule
    return None


def candidates(obstacle, s, f, margin: float) -> Sequence[Alternative]:
    """Alternative sub-goals around `obstacle` for s -> f (empty without a rule)."""
    rule = rule_for(obstacle)
    if rule is None:
        return []
    return rule.candidates(obstacle, np.asarray(s, float), np.asarray(f, float), float(margin))


def paper_subgoal(obstacle, s, f, hit_point, margin: float, in_bounds=None) -> Array | None:
    """The paper's greedy sub-goal(s) for `obstacle` on s -> f, or None."""
    rule = rule_for(obstacle)
    if rule is None or rule.paper is None:
        return None
    args = (obstacle, np.asarray(s, float), np.asarray(f, float), np.asarray(hit_point, float), float(margin))
    if rule.paper_in_bounds and in_bounds is not None:
        return rule.paper(*args, in_bounds=in_bounds)
    return rule.paper(*args)


def registered() -> dict[type, Rule]:
    """A copy of the registry, for reports and tests."""
    return dict(rules())
