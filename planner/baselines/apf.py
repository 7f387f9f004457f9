"""Artificial potential field, the paper's Sec. 5.1.1 baseline (Eqs. 9-12).

The vehicle descends the sum of an attractive potential towards the goal and
a repulsive one around each obstacle, in fixed-length steps along the force.

- Attractive (Eqs. 9-10): quadratic ``K_a d^2 / 2`` within ``d_g*`` of the
  goal, conic ``K_a (d_g* d - d_g*^2 / 2)`` beyond, so the pull has the
  constant magnitude ``K_a d_g*`` far away and fades to zero at the goal.
  (Eq. 9 as printed swaps the two cases, which would make the far pull grow
  without bound and the potential discontinuous at ``d_g*``; this is the
  standard form of ref. [27] and of Choset et al.)
- Repulsive (Eqs. 11-12): ``K_r / 2 (1/d - 1/d_obs*)^2`` for each obstacle
  within ``d_obs*``, with d the exact distance to the obstacle grown by the
  vehicle's clearance and its gradient by central differences of the
  signed distance. The force is minus the gradient (away from the obstacle).

A step never exceeds 90 percent of the distance to the nearest grown
obstacle, so the walk cannot jump into one. The method is local: when the
distance to the goal stops improving for `patience` steps (a trap, a wall
across the line, a saddle between two obstacles) it reports
`Status.LOCAL_MINIMUM` with the point it got stuck at, which is the honest
outcome of APF and not an error.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np

from planner.result import PlanResult, PlanStats, Status
from planner.scene import Scene

NAME = "apf"
_H = 1e-6  # central-difference step for the distance gradient


class _Field:
    """Distances and gradients to the scene's obstacles grown by the clearance."""

    def __init__(self, scene: Scene, reach: float):
        self.obstacles = scene.obstacles
        self.clearance = scene.vehicle.clearance
        self.reach = reach
        dim = scene.dim
        if self.obstacles:
            boxes = [o.aabb() for o in self.obstacles]
            self.lo = np.array([b[0][:dim] for b in boxes])
            self.hi = np.array([b[1][:dim] for b in boxes])
        else:
            self.lo = self.hi = np.zeros((0, dim))
        self.probe = np.vstack([np.zeros(dim), _H * np.eye(dim), -_H * np.eye(dim)])
        self.evaluations = 0

    def near(self, x: np.ndarray) -> list[tuple[float, np.ndarray]]:
        """(distance, unit gradient) for every obstacle whose grown box lies within `reach` of x."""
        gap = np.linalg.norm(np.maximum(np.maximum(self.lo - x, x - self.hi), 0.0), axis=1)
        out = []
        dim = len(x)
        for i in np.flatnonzero(gap <= self.reach + self.clearance):
            sd = self.obstacles[i].signed_distance(x + self.probe)
            self.evaluations += 1
            grad = (sd[1 : 1 + dim] - sd[1 + dim :]) / (2 * _H)
            n = np.linalg.norm(grad)
            out.append((float(sd[0]) - self.clearance, grad / n if n > 0 else grad))
        return out


def plan_apf(
    scene: Scene,
    k_att: float = 1.0,
    k_rep: float = 0.1,
    d_goal: float = 5.0,
    d_obs: float = 1.0,
    step: float = 0.05,
    max_steps: int = 20000,
    patience: int = 300,
) -> PlanResult:
    """Gradient steps of length `step` down the potential of Eqs. 9-12 from start to goal.

    `k_att`, `k_rep` are K_a and K_r; `d_goal` is d_g* (quadratic range around
    the goal) and `d_obs` is d_obs* (range of each obstacle's repulsion).
    The defaults suit maps in grid units (obstacles a few units across): a
    stronger or wider repulsion traps the walk in the gaps of the Fig. 8
    scene, and longer steps chatter along obstacle boundaries, which only
    lengthens the path.
    """
    t0 = perf_counter()
    goal = scene.goal_point
    x = scene.start_point.copy()
    lo, hi = scene.bounds.lo, scene.bounds.hi
    field = _Field(scene, d_obs)
    path = [x.copy()]
    best = float(np.linalg.norm(goal - x))
    since_best = 0
    status, reason = Status.LOCAL_MINIMUM, f"goal not reached in {max_steps} steps"
    for k in range(max_steps):
        to_goal = goal - x
        dist = float(np.linalg.norm(to_goal))
        if dist <= step:
            path.append(goal.copy())
            status, reason = Status.OK, ""
            break
        # Eq. 10: conic pull of magnitude K_a d_g* far away, quadratic within d_g*.
        force = k_att * to_goal * (d_goal / dist if dist > d_goal else 1.0)
        terms = field.near(x)
        nearest = min((d for d, _ in terms), default=np.inf)
        if nearest <= 0.0:
            status = Status.INVALID
            reason = f"step {k} reached an obstacle grown by the clearance at {np.round(x, 3).tolist()}"
            break
        for d, grad in terms:
            if d <= d_obs:  # Eq. 12, pointing away from the obstacle
                force = force + k_rep * (1.0 / d - 1.0 / d_obs) / d**2 * grad
        norm = float(np.linalg.norm(force))
        if norm < 1e-12:
            reason = f"zero force at {np.round(x, 3).tolist()} after {k} steps"
            break
        x = np.clip(x + force / norm * min(step, 0.9 * nearest), lo, hi)
        path.append(x.copy())
        if dist < best - 0.5 * step:
            best, since_best = dist, 0
        else:
            since_best += 1
            if since_best >= patience:
                reason = f"stuck near {np.round(x, 3).tolist()} ({dist:.3g} from the goal): no progress in {patience} steps"
                break
    elapsed = perf_counter() - t0
    stats = PlanStats(
        expansions=len(path) - 1,
        extra={
            "distance_evaluations": field.evaluations,
            "k_att": k_att,
            "k_rep": k_rep,
            "d_goal": d_goal,
            "d_obs": d_obs,
            "step": step,
        },
    )
    if status is Status.OK:
        return PlanResult.from_path(path, NAME, elapsed, stats=stats)
    return PlanResult.failure(
        status,
        reason,
        NAME,
        elapsed,
        stats=stats,
        extra={"stuck_at": path[-1].tolist(), "partial_path": [p.tolist() for p in path]},
    )
