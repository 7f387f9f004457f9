"""The paper's Sec. 5 baselines on the same `Scene` in, same `PlanResult` out.

- `apf`: artificial potential field (Eqs. 9-12), gradient steps; may stop
  in a local minimum (`Status.LOCAL_MINIMUM`).
- `astar`: A* on a grid (Eqs. 13-14), 8/26-connected.
- `ga`: a genetic algorithm over grid waypoint sequences (ref. [28]).
- `visgraph`: the exact 2D visibility-graph optimum from extremitypathfinder
  (optional; `Status.UNREACHABLE` with a reason where it is not installed).

Every entry point certifies its path with the scene's `CollisionWorld`
(`certify`): a path that touches an obstacle grown by the clearance, leaves
the bounds or does not join start to goal becomes `Status.INVALID` with a
reason; the rejected path stays visible in ``extra["rejected_path"]`` for
plots but never as ``path``. Certification is not counted in ``time_s``
(the method's planning time alone), and each method takes a `world` so a
benchmark can share one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

# The submodules first: the wrapper functions below then take their names on the package.
from planner.baselines.apf import plan_apf
from planner.baselines.astar import plan_astar
from planner.baselines.ga import plan_ga
from planner.baselines.visgraph import plan_visgraph
from planner.collision import CollisionWorld
from planner.result import PlanResult, Status
from planner.scene import Scene


def certify(result: PlanResult, scene: Scene, world: CollisionWorld | None = None) -> PlanResult:
    """`result` unchanged when its path is collision-free from start to goal, else `Status.INVALID`."""
    if result.status is not Status.OK:
        return result
    world = world or CollisionWorld.from_scene(scene)
    path = np.asarray(result.path, float)
    reason = ""
    if (
        len(path) < 1
        or not np.allclose(path[0], scene.start_point)
        or not np.allclose(path[-1], scene.goal_point)
    ):
        reason = "path does not run from start to goal"
    else:
        before = world.checks
        for k, (a, b) in enumerate(zip(path, path[1:])):
            if not world.segment_free(a, b):
                reason = (
                    f"segment {k} ({np.round(a, 3).tolist()} -> {np.round(b, 3).tolist()}) "
                    f"leaves the bounds or comes closer than clearance {scene.vehicle.clearance:g} to an obstacle"
                )
                break
        checks = world.checks - before
        stats = replace(result.stats, extra={**result.stats.extra, "certify_checks": checks})
        result = replace(result, stats=stats)
    if not reason:
        return result
    return PlanResult.failure(
        Status.INVALID,
        reason,
        result.planner,
        result.time_s,
        stats=result.stats,
        extra={**result.extra, "rejected_path": [list(p) for p in result.path]},
    )


def astar(scene: Scene, world: CollisionWorld | None = None, **options) -> PlanResult:
    """A* on a grid (`planner.baselines.astar.plan_astar`), certified."""
    return certify(plan_astar(scene, **options), scene, world)


def apf(scene: Scene, world: CollisionWorld | None = None, **options) -> PlanResult:
    """Artificial potential field (`planner.baselines.apf.plan_apf`), certified."""
    return certify(plan_apf(scene, **options), scene, world)


def ga(scene: Scene, world: CollisionWorld | None = None, **options) -> PlanResult:
    """Genetic algorithm (`planner.baselines.ga.plan_ga`), certified."""
    return certify(plan_ga(scene, **options), scene, world)


def visgraph(scene: Scene, world: CollisionWorld | None = None, **options) -> PlanResult:
    """Exact 2D visibility graph (`planner.baselines.visgraph.plan_visgraph`), certified."""
    return certify(plan_visgraph(scene, **options), scene, world)


METHODS: dict[str, Callable[..., PlanResult]] = {"apf": apf, "astar": astar, "ga": ga, "visgraph": visgraph}


__all__ = ["METHODS", "apf", "astar", "certify", "ga", "visgraph"]
