"""The collision world (`world.CollisionWorld`) and the fcl solids of the shapes (`fcl_shapes`).

fcl is imported only in this package: the rest of the planner sees points,
segments, obstacle indices and `Hit`s.
"""

from planner.collision.world import CollisionWorld, Hit

__all__ = ["CollisionWorld", "Hit"]
