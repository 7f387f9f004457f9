"""One small plan in 2D and one in 3D when the planner is loaded, so that a process's first real plan runs warm.

The first time a process runs the planner's code, it pays once for what
later plans do not: numpy resolving its ufunc loops and dispatch for each
operation and dtype, fcl setting up its shapes and broadphase, the
interpreter specialising every function on its first calls. On the paper's
scenes that is 1 to 1.5 ms, up to half of a 2.5 ms plan, and it would land in
the first plan's `time_ms`. `warm_up` pays it while `planner.pipeline` is
imported, with module loading and outside any plan's clock, on two tiny
scenes of its own; then it forgets what it memoised (`planner.memo.clear`),
so no geometry is carried into a real plan: a scene's own hulls, frames and
wall graph are still built, and timed, by its first plan.
"""

from __future__ import annotations

from collections.abc import Callable

from planner import memo
from planner.scene import Scene

_SCENES = (
    {
        "format": 1,
        "dim": 2,
        "bounds": {"min": [0, 0], "max": [20, 10]},
        "start": [1, 5],
        "goal": [19, 5],
        "vehicle": {"clearance": 0.1},
        "obstacles": [
            {"type": "rectangle", "center": [6, 5], "size": [2, 4], "yaw": 10},
            {"type": "circle", "center": [11, 5.5], "radius": 1.5},
            {"type": "polygon", "vertices": [[14, 3], [16, 3], [15, 7]]},
        ],
    },
    {
        "format": 1,
        "dim": 3,
        "bounds": {"min": [0, 0, 0], "max": [20, 10, 4]},
        "start": [1, 5, 1],
        "goal": [19, 5, 2],
        "vehicle": {"clearance": 0.1},
        "obstacles": [
            {"type": "box", "center": [6, 5, 2], "size": [2, 6, 6], "yaw": 10},
            {"type": "cylinder", "base": [11, 5.5, -1], "radius": 1.5, "height": 6},
            {"type": "sphere", "center": [15, 4, 1], "radius": 1},
        ],
    },
)


def warm_up(plan: Callable[[Scene], object], wall_bound: Callable) -> None:
    """Plan each tiny scene once (and build its wall bound, which a short search may not reach), then forget."""
    for data in _SCENES:
        scene = Scene.from_dict(data)
        plan(scene)
        if scene.dim == 3:
            wall_bound(scene.obstacles, scene.vehicle.clearance, scene.bounds, scene.goal_point)
    memo.clear()
