"""The sub-goal methods: ``subgoal`` (best-first search over the paper's sub-goal alternatives, then
shortcut, pull taut or tighten) and ``paper`` (the paper's greedy walk, Sec. 2.1 with the rules of Sec. 3),
and the post-processing they share (corner fixes for the turning radii, certification).

They are registered by name in `planner.planning`.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import numpy.ma  # noqa: F401  np.median (the collision world's cell size) imports it on first use: not in time_ms

from planner.collision import CollisionWorld
from planner.complete.fallback import competitor, complete_fallback
from planner.corners.flyable import clean_path
from planner.refine.smooth import dedupe, shortcut, shortcut_indices
from planner.refine.taut import pull_taut
from planner.refine.tighten import tighten_path
from planner.result import PlanResult, PlanStats, Status
from planner.scene import Scene
from planner.subgoal import rules as subgoal_rules
from planner.subgoal.greedy import paper_walk
from planner.subgoal.search import subgoal_search
from planner.subgoal.walls import WallBound, wall_bound
from planner.warmup import warm_up


def margin_for(scene: Scene) -> float:
    """Clearance plus a small epsilon, where sub-goals sit (keeps fcl's tolerance out of the way)."""
    span = float(np.linalg.norm(scene.bounds.hi - scene.bounds.lo))
    return scene.vehicle.clearance + max(1e-7, 2e-6 * span)


def _start_goal_failure(scene: Scene, world: CollisionWorld, name: str, t0: float) -> PlanResult | None:
    for label, p in (("start", scene.start), ("goal", scene.goal)):
        if not world.point_free(p):
            return PlanResult.failure(
                Status.UNREACHABLE,
                f"the {label} is within the clearance of an obstacle",
                name,
                time.perf_counter() - t0,
            )
    return None


def _same_point(scene: Scene, world: CollisionWorld, name: str, t0: float) -> PlanResult | None:
    """start == goal: ``ok`` with the one-point path of length zero."""
    if not np.array_equal(scene.start_point, scene.goal_point):
        return None
    stats = PlanStats(collision_checks=world.checks)
    return PlanResult.from_path([scene.start_point], name, time.perf_counter() - t0, stats=stats)


def _not_found(scene: Scene, world: CollisionWorld, found, t0: float, time_limit_s: float) -> PlanResult:
    """The search found no path: the complete fallback's path, its proof of enclosure, or ``timeout``."""
    fallback = complete_fallback(scene, margin_for(scene), time.perf_counter() + time_limit_s)
    stats = PlanStats(world.checks, found.expansions)
    if fallback is not None and fallback.path is not None:
        path = shortcut(world, fallback.path)
        done = _finish(scene, world, path, "subgoal", t0, found.expansions)
        return replace(done, extra={**done.extra, "complete_fallback": True})
    if fallback is not None:
        status = Status.TIMEOUT if fallback.timeout else Status.UNREACHABLE
        return PlanResult.failure(status, fallback.reason, "subgoal", time.perf_counter() - t0, stats=stats)
    if found.budget:
        return PlanResult.failure(
            Status.TIMEOUT, found.reason, "subgoal", time.perf_counter() - t0, stats=stats
        )
    return PlanResult.failure(  # a 2D scene without shapely (every 3D scene has the grid of planner.complete.grid3d)
        Status.UNREACHABLE,
        f"{found.reason} (the sub-goal search is not complete and shapely is not installed: not a proof)",
        "subgoal",
        time.perf_counter() - t0,
        stats=stats,
    )


def _finish(
    scene: Scene, world: CollisionWorld, path: np.ndarray, name: str, t0: float, expansions: int, subgoals=()
) -> PlanResult:
    """Post-processing shared by the sub-goal methods, and the final certification."""
    path = clean_path(dedupe(path), world)
    # Corner fixes for the vehicle's turning radii, one place for every method.
    corners_kw: dict = {}
    if scene.vehicle.r1 > 0 or (scene.dim == 3 and scene.vehicle.r2 > 0):
        from planner.corners import TurnFailure, make_flyable

        flyable = make_flyable(
            path, world, scene.vehicle.r1, scene.vehicle.r2, replan=lambda widen: _replan_wider(scene, widen)
        )
        if isinstance(flyable, TurnFailure):
            return PlanResult.failure(
                Status.INFEASIBLE_TURN,
                flyable.reason,
                name,
                time.perf_counter() - t0,
                stats=PlanStats(world.checks, expansions),
                corners=tuple(map(tuple, path)),
            )
        corners_kw = {"corners": tuple(tuple(float(x) for x in p) for p in path), "extra": flyable.extra()}
        path = flyable.waypoints
    elapsed = time.perf_counter() - t0
    stats = PlanStats(collision_checks=world.checks, expansions=expansions)
    sub = tuple(tuple(float(x) for x in p) for p in subgoals)
    if not world.path_free(path):
        return PlanResult.from_path(
            path,
            name,
            elapsed,
            status=Status.INVALID,
            reason="the path fails the collision check",
            stats=stats,
            subgoals=sub,
            **corners_kw,
        )
    return PlanResult.from_path(path, name, elapsed, stats=stats, subgoals=sub, **corners_kw)


def _replan_wider(scene: Scene, widen: float) -> np.ndarray | None:
    """The sub-goal path with every obstacle grown by `widen` more: a wider detour for corner fixes."""
    wide = CollisionWorld(scene.obstacles, scene.vehicle.clearance + widen, scene.dim, scene.bounds)
    if not (wide.point_free(scene.start) and wide.point_free(scene.goal)):
        return None
    found = subgoal_search(
        wide,
        scene.start_point,
        scene.goal_point,
        subgoal_rules.candidates,
        margin_for(scene) + widen,
        lower_bound=_lower_bound(scene, scene.vehicle.clearance + widen),
        bound_after=WALL_BOUND_AFTER,
    )
    return None if found.path is None else shortcut(wide, found.path)


# The 2D search is weighted A* (`subgoal_search(weight=...)`): at most 1 % above the best path over
# its sub-goals, and a 10,000-obstacle field expands a tenth of the entries (docs/results.md).
SEARCH_WEIGHT = 1.01
WALL_BOUND_AFTER = 10  # expansions the straight line gets before the wall bound is built


class _LazyWallBound:
    """The search's distance-to-goal bound round the full-height walls (`planner.subgoal.walls`), built on first use."""

    def __init__(self, scene: Scene, clearance: float):
        self.scene, self.clearance = scene, clearance
        self.bound: WallBound | None = None
        self.built = False

    def __call__(self, p) -> float:
        if not self.built:
            self.built = True
            self.bound = wall_bound(
                self.scene.obstacles, self.clearance, self.scene.bounds, self.scene.goal_point
            )
        if self.bound is None:
            return math.dist(tuple(p), tuple(self.scene.goal_point))
        return self.bound(p)


def _lower_bound(scene: Scene, clearance: float):
    """The search's lower bound in 3D (none in 2D): see `_LazyWallBound` and `subgoal_search(bound_after=...)`."""
    return _LazyWallBound(scene, clearance) if scene.dim == 3 else None


def plan_subgoal(
    scene: Scene,
    max_expansions: int = 20000,
    time_limit_s: float = 5.0,
    smooth: bool = True,
    compete: bool = True,
) -> PlanResult:
    """Best-first search over sub-goal alternatives, then shortcutting.

    A path more than `COMPETE_DETOUR` times the straight line meets the
    visibility graph's path as a competitor (`_compete`; 2D scenes and 3D
    scenes of full-height obstacles; `compete=False` leaves it out).
    """
    t0 = time.perf_counter()
    world = CollisionWorld.from_scene(scene)
    failed = _start_goal_failure(scene, world, "subgoal", t0) or _same_point(scene, world, "subgoal", t0)
    if failed:
        return failed
    found = subgoal_search(
        world,
        scene.start_point,
        scene.goal_point,
        subgoal_rules.candidates,
        margin_for(scene),
        max_expansions=max_expansions,
        time_limit_s=time_limit_s,
        lower_bound=_lower_bound(scene, scene.vehicle.clearance),
        bound_after=WALL_BOUND_AFTER,
        weight=SEARCH_WEIGHT if scene.dim == 2 else 1.0,
    )
    if found.path is None:
        return _not_found(scene, world, found, t0, time_limit_s)
    raw = found.path
    path = _shorten(world, raw, list(found.keys), margin_for(scene)) if smooth else raw
    won = False
    if compete:
        path, won = _compete(scene, world, path, t0 + time_limit_s)
    done = _finish(scene, world, path, "subgoal", t0, found.expansions, subgoals=raw[1:-1])
    return replace(done, extra={**done.extra, "complete_competitor": True}) if won else done


COMPETE_DETOUR = 1.1  # the competitor runs for paths longer than this times the straight line
COMPETE_GAIN = 1.005  # and its path must be shorter than the search's by this factor


def _length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def _compete(
    scene: Scene, world: CollisionWorld, path: np.ndarray, deadline: float
) -> tuple[np.ndarray, bool]:
    """The shorter of the search's path and the visibility graph's (`planner.complete.fallback.competitor`).

    The straight line is the cheap lower bound. The search comes within
    0.1 % of the optimum where its path is a small detour from it (open
    scenes; docs/results.md) and misses it by up to 2.7 times where it
    wraps round a pocket, so a path at most `COMPETE_DETOUR` times the
    straight line is kept as it is. Otherwise the competitor looks for a
    path shorter than the search's by `COMPETE_GAIN` (ranks above that are
    pruned, and only the obstacles of the ellipse such paths lie in are
    polygonised); its path is shortcut and kept only when it is shorter and
    the collision world finds it free. (True when it was kept.)
    """
    length = _length(path)
    if length <= COMPETE_DETOUR * math.dist(tuple(scene.start_point), tuple(scene.goal_point)):
        return path, False
    margin = margin_for(scene)
    alt = competitor(scene, world.grown_boxes(margin), margin, length / COMPETE_GAIN, deadline)
    if alt is None:
        return path, False
    alt = shortcut(world, alt)
    if _length(alt) < length and world.path_free(alt):
        return alt, True
    return path, False


def _shorten(world: CollisionWorld, raw: np.ndarray, keys: list, margin: float) -> np.ndarray:
    """Shortcut, then (3D) pull taut along the sub-goals' features, or tighten by checked slides when that fails."""
    kept = shortcut_indices(world, raw, keys=keys if world.dim == 3 else None)
    path = raw[kept]
    if world.dim != 3:
        return path
    taut = pull_taut(world, path, [keys[i] for i in kept], margin)
    return taut if taut is not None else tighten_path(world, path, margin)


def plan_paper(scene: Scene, max_steps: int = 2000) -> PlanResult:
    """The paper's greedy walk: nearest blocking obstacle, its rule's sub-goal, repeat (Sec. 2.1).

    Obstacles that overlap where the walk meets them are walked round as
    their hull (`planner.subgoal.greedy`); the path is certified against the
    scene's own obstacles.
    """
    t0 = time.perf_counter()
    world = CollisionWorld.from_scene(scene)
    failed = _start_goal_failure(scene, world, "paper", t0) or _same_point(scene, world, "paper", t0)
    if failed:
        return failed

    def make_world(obstacles) -> CollisionWorld:
        return CollisionWorld(obstacles, scene.vehicle.clearance, scene.dim, scene.bounds)

    walk = paper_walk(world, scene.start_point, scene.goal_point, margin_for(scene), max_steps, make_world)
    if walk.reason is not None:
        return PlanResult.failure(
            Status.TIMEOUT if walk.timeout else Status.UNREACHABLE,
            walk.reason,
            "paper",
            time.perf_counter() - t0,
            stats=PlanStats(world.checks, walk.steps),
            subgoals=tuple(tuple(map(float, p)) for p in walk.path[1:]),
        )
    arr = np.array(walk.path)
    done = _finish(scene, world, arr, "paper", t0, walk.steps, subgoals=arr[1:-1])
    return replace(done, extra={**done.extra, "merged": walk.merged}) if walk.merged else done


# Last, with every function defined: the process's first-run costs are paid here, at import (planner.warmup).
warm_up(plan_subgoal, wall_bound)
