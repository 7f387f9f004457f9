"""The planner's error root: every error the planner raises for bad input derives from `PlannerError`."""


class PlannerError(ValueError):
    """Bad input to the planner (a scene, a method name, an option); the message names the item and rule."""


__all__ = ["PlannerError"]
