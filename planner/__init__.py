"""geoplan planner: geometric sub-goal path planning around convex obstacles in 2D and 3D."""

from .plan import METHODS, plan, register_method
from .result import PlanResult, Status
from .scene import Scene, SceneError

__all__ = ["plan", "register_method", "METHODS", "Scene", "SceneError", "PlanResult", "Status"]
