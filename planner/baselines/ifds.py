"""Interfered fluid dynamical system (IFDS), paper Sec. 4.2 (Eq. 8; Wang et al. 2015, its ref. [26]).

The initial flow points straight at the target with cruise speed V0 (Eq. 8):
u(P) = -V0 (P - T) / |P - T|. Each obstacle k bends it through the
modulation matrix

    M_k = I - n n^T / (Gamma_k^(1/rho) n^T n) + t n^T / (Gamma_k^(1/sigma) |t| |n|)

with Gamma_k the obstacle function (1 on the surface of the obstacle grown by
the clearance, growing outward), n = grad Gamma_k, t a tangent direction
(here along the flow's own tangential part, so the stream slides round the
side it already leans to), rho and sigma the repulsive and tangential
reaction coefficients. Several obstacles combine with Wang's weights
w_k = prod_{i != k} (Gamma_i - 1) / ((Gamma_i - 1) + (Gamma_k - 1)). The
streamline P' = M u is integrated with a fixed step.

Wang's Gamma is a superquadric per shape; here Gamma_k = ((d_k + a_k) / a_k)^2
with d_k the exact signed distance to the grown obstacle and a_k its
equivalent radius, which has the same level set (the surface) and the same
growth for a sphere, and serves every shape of the scene format alike.

As the paper does for its hybrid scene, the streamline runs from sub-goal to
sub-goal: the legs of the `subgoal` path (so walls whose ends must be found
are not left to a local flow), each integrated as one IFDS problem. The
output is a dense polyline certified by the scene's collision world.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from planner.collision import CollisionWorld
from planner.pipeline import plan_subgoal  # the sub-goal path supplies the legs
from planner.result import PlanResult, PlanStats, Status
from planner.scene import Scene, Vehicle

Array = np.ndarray


@dataclass(frozen=True)
class IfdsParams:
    rho: float = 1.0  # repulsive reaction coefficient
    sigma: float = 1.0  # tangential reaction coefficient
    step: float = 0.25  # integration step (path length per step)
    influence: float = 3.0  # obstacles farther than influence * a_k are ignored
    max_steps_factor: float = 4.0  # give up after this many times the straight distance


def _gamma_and_normal(obstacle, p: Array, clearance: float, a: float, h: float = 1e-4) -> tuple[float, Array]:
    """Obstacle function Gamma and its gradient at p (central differences on the signed distance)."""
    probes = np.vstack([p, p + np.eye(3) * h, p - np.eye(3) * h])
    d = obstacle.signed_distance(probes) - clearance
    grad_d = (d[1:4] - d[4:7]) / (2 * h)
    g = ((d[0] + a) / a) ** 2
    n = 2 * (d[0] + a) / (a * a) * grad_d
    return float(max(g, 1.0 + 1e-12)), n


def modulated_velocity(
    p: Array, target: Array, obstacles, radii: Array, clearance: float, params: IfdsParams, v0: float = 1.0
) -> Array:
    """The disturbed flow M(P) u(P) at one point."""
    diff = p - target
    dist = float(np.linalg.norm(diff))
    u = -v0 * diff / max(dist, 1e-12)  # Eq. 8
    gammas, mats = [], []
    for obstacle, a in zip(obstacles, radii):
        g, n = _gamma_and_normal(obstacle, p, clearance, a)
        if (np.sqrt(g) - 1.0) > params.influence:
            continue
        nn = float(n @ n)
        if nn < 1e-18:
            continue
        n_hat = n / np.sqrt(nn)
        tang = u - (u @ n_hat) * n_hat
        if np.linalg.norm(tang) < 1e-9:
            tang = np.cross(n_hat, [0.0, 0.0, 1.0])
            if np.linalg.norm(tang) < 1e-9:
                tang = np.cross(n_hat, [1.0, 0.0, 0.0])
        t = -tang / np.linalg.norm(tang)  # (t n^T) u pushes along -t when approaching: slide along tang
        m = (
            np.eye(3)
            - np.outer(n, n) / (g ** (1 / params.rho) * nn)
            + np.outer(t, n) / (g ** (1 / params.sigma) * np.sqrt(nn))
        )
        gammas.append(g)
        mats.append(m)
    if not mats:
        return u
    if len(mats) == 1:
        return mats[0] @ u
    gm1 = np.array(gammas) - 1.0
    total = np.zeros((3, 3))
    for k in range(len(mats)):
        w = 1.0
        for i in range(len(mats)):
            if i != k:
                w *= gm1[i] / (gm1[i] + gm1[k])
        total += w * mats[k]
    return total @ u


def streamline(
    start: Array, target: Array, obstacles, clearance: float, bounds, params: IfdsParams = IfdsParams()
) -> Array | None:
    """Integrate the IFDS streamline from start to target; None when it stalls (a local minimum)."""
    radii = np.array([0.5 * float(np.max(hi - lo)) for lo, hi in (o.aabb() for o in obstacles)])
    p = np.asarray(start, float).copy()
    target = np.asarray(target, float)
    pts = [p.copy()]
    budget = int(params.max_steps_factor * np.linalg.norm(target - p) / params.step) + 20
    for _ in range(budget):
        if np.linalg.norm(target - p) <= params.step:
            pts.append(target.copy())
            return np.array(pts)
        v = modulated_velocity(p, target, obstacles, radii, clearance, params)
        speed = float(np.linalg.norm(v))
        if speed < 1e-9:
            return None
        p = p + params.step * v / speed
        if bounds is not None:
            p = np.clip(p, bounds.lo, bounds.hi)
        pts.append(p.copy())
    return None


def plan_ifds(scene: Scene, params: IfdsParams | None = None, via_subgoals: bool = True) -> PlanResult:
    """IFDS streamlines from sub-goal to sub-goal, certified by the collision world."""
    params = params or IfdsParams()
    t0 = time.perf_counter()
    if scene.dim != 3:
        return PlanResult.failure(Status.UNREACHABLE, "IFDS is a 3D method", "ifds", 0.0)
    world = CollisionWorld.from_scene(scene)
    legs = [scene.start_point, scene.goal_point]
    if via_subgoals:
        base = plan_subgoal(scene) if scene.vehicle.r1 == 0 and scene.vehicle.r2 == 0 else None
        if base is None:
            flat = replace(scene, vehicle=Vehicle(scene.vehicle.clearance))
            base = plan_subgoal(flat)
        if not base.ok:
            return PlanResult.failure(
                base.status, f"no sub-goals: {base.reason}", "ifds", time.perf_counter() - t0
            )
        legs = [np.asarray(p, float) for p in base.path]
    out = [legs[0]]
    for a, b in zip(legs, legs[1:]):
        line = streamline(a, b, scene.obstacles, scene.vehicle.clearance, scene.bounds, params)
        if line is None:
            return PlanResult.failure(
                Status.LOCAL_MINIMUM,
                "the streamline stalled before its sub-goal",
                "ifds",
                time.perf_counter() - t0,
            )
        out.extend(line[1:])
    path = np.array(out)
    elapsed = time.perf_counter() - t0
    stats = PlanStats(collision_checks=world.checks)
    if not world.path_free(path):
        return PlanResult.from_path(
            path,
            "ifds",
            elapsed,
            status=Status.INVALID,
            reason="the streamline fails the collision check",
            stats=stats,
        )
    return PlanResult.from_path(path, "ifds", elapsed, stats=stats)
