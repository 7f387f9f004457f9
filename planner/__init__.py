"""geoplan planner: geometric sub-goal path planning around convex obstacles in 2D and 3D.

The public names load on first use (PEP 562), so `import planner` is quick: the `planner` console
script (`planner.launch`) installs its signal handlers before numpy and the planners load.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from planner.errors import PlannerError
    from planner.planning import METHODS, plan, register_method
    from planner.result import PlanResult, Status
    from planner.scene import Scene, SceneError

_HOME = {
    "METHODS": "planner.planning",
    "PlanResult": "planner.result",
    "PlannerError": "planner.errors",
    "Scene": "planner.scene",
    "SceneError": "planner.scene",
    "Status": "planner.result",
    "plan": "planner.planning",
    "register_method": "planner.planning",
}
__all__ = [
    "METHODS",
    "PlanResult",
    "PlannerError",
    "Scene",
    "SceneError",
    "Status",
    "plan",
    "register_method",
]


def __getattr__(name: str) -> Any:
    """A public name, imported from its module the first time it is asked for."""
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value
