"""`plan(scene, method=...)`: one entry point and the registry of methods.

A method is a function ``(scene, **options) -> PlanResult``. The built-in
ones are ``subgoal`` and ``paper`` (`planner.pipeline`); the baselines of the
paper's Sec. 5 and IFDS live in `planner.baselines`. Every built-in name is in
`METHODS` from the start, as a `LazyMethod` that imports its module on the
first call, so importing `planner` loads no planner module (and no fcl) until
a method runs. `register_method` adds or replaces one.

>>> from planner.scene import Scene
>>> scene = Scene.from_dict({"format": 1, "dim": 2, "bounds": {"min": [0, 0], "max": [10, 10]},
...     "start": [1, 5], "goal": [9, 5], "obstacles": [{"type": "circle", "center": [5, 5], "radius": 1}]})
>>> result = plan(scene)
>>> result.status.value, round(result.length, 2)
('ok', 8.25)
>>> sorted(METHODS)
['apf', 'astar', 'ga', 'ifds', 'paper', 'subgoal', 'visgraph']
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable

from planner.errors import PlannerError
from planner.result import PlanResult

Method = Callable[..., PlanResult]


class LazyMethod:
    """A method named by ``module:function``, imported on its first call."""

    def __init__(self, target: str):
        self.target = target
        self._fn: Method | None = None

    def load(self) -> Method:
        if self._fn is None:
            module, _, name = self.target.partition(":")
            self._fn = getattr(importlib.import_module(module), name)
        return self._fn

    def __call__(self, *args, **kwargs) -> PlanResult:
        return self.load()(*args, **kwargs)

    @property
    def __signature__(self) -> inspect.Signature:
        return inspect.signature(self.load())

    def __repr__(self) -> str:
        return f"LazyMethod({self.target!r})"


BUILTIN_METHODS = {
    "subgoal": "planner.pipeline:plan_subgoal",
    "paper": "planner.pipeline:plan_paper",
    "apf": "planner.baselines:apf",
    "astar": "planner.baselines:astar",
    "ga": "planner.baselines:ga",
    "visgraph": "planner.baselines:visgraph",
    "ifds": "planner.baselines.ifds:plan_ifds",
}
METHODS: dict[str, Method] = {name: LazyMethod(target) for name, target in BUILTIN_METHODS.items()}


class UnknownMethodError(PlannerError, ValueError):
    """`plan` was asked for a method that is not registered."""


def register_method(name: str, fn: Method) -> None:
    """Make `fn(scene, **options) -> PlanResult` available as plan(scene, method=name)."""
    METHODS[name] = fn


def methods() -> dict[str, Method]:
    """Every registered method (a copy of `METHODS`)."""
    return dict(METHODS)


def plan(scene, method: str = "subgoal", **options) -> PlanResult:
    """Plan a path through `scene` with the named method."""
    fn = METHODS.get(method)
    if fn is None:
        raise UnknownMethodError(f"unknown method {method!r}; known: {', '.join(sorted(METHODS))}")
    return fn(scene, **options)
