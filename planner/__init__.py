"""geoplan planner: geometric sub-goal path planning around convex obstacles in 2D and 3D."""

from planner.errors import PlannerError
from planner.planning import METHODS, plan, register_method
from planner.result import PlanResult, Status
from planner.scene import Scene, SceneError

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
