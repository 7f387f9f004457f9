"""The complete fallback for a scene: 2D scenes, and 3D scenes whose obstacles all span floor to ceiling.

A 3D scene whose every obstacle is a box, prism or cylinder covering the
bounds' heights is its ground track: every path avoids the footprints, and
the shortest 3D path is the shortest 2D path round the footprints with the
height changing in proportion to the ground distance (Minkowski's
inequality, as in `planner.subgoal.walls`). Other 3D scenes have no complete
method yet: `complete_fallback` returns None for them.
"""

from __future__ import annotations

import math

import numpy as np

from planner.complete.free2d import Fallback, available, plan_free2d
from planner.shapes import Box, Circle, Cylinder, Polygon, Prism


def ground_track(scene) -> list | None:
    """The 2D obstacles of a 3D scene whose obstacles all span its heights; None when one does not."""
    zmin, zmax = float(scene.bounds.lo[2]), float(scene.bounds.hi[2])
    tol = 1e-9 * (1.0 + abs(zmin) + abs(zmax))
    out: list = []
    for o in scene.obstacles:
        if not isinstance(o, (Box, Prism, Cylinder)):
            return None
        zlo, zhi = o.z_range
        if zlo > zmin + tol or zhi < zmax - tol:
            return None
        if isinstance(o, Cylinder):
            out.append(Circle((float(o.base[0]), float(o.base[1])), float(o.radius)))
        else:
            out.append(Polygon(tuple((float(x), float(y)) for x, y in np.asarray(o.footprint, float))))
    return out


def _lift(path2d: np.ndarray, z0: float, z1: float) -> np.ndarray:
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path2d, axis=0).T))])
    t = s / s[-1] if s[-1] > 0 else np.zeros_like(s)
    return np.column_stack([path2d, z0 + t * (z1 - z0)])


def complete_fallback(scene, margin: float, deadline: float = math.inf) -> Fallback | None:
    """`plan_free2d` on the scene (or its ground track); None when no complete method applies."""
    if not available():
        return None
    if scene.dim == 2:
        obstacles = list(scene.obstacles)
    else:
        track = ground_track(scene)
        if track is None:
            return None
        obstacles = track
    c = scene.vehicle.clearance
    found = plan_free2d(
        obstacles, c, margin - c, scene.bounds.lo, scene.bounds.hi, scene.start, scene.goal, deadline
    )
    if found.path is None or scene.dim == 2:
        return found
    path = _lift(found.path, float(scene.start[2]), float(scene.goal[2]))
    return Fallback(path, found.reason, found.proved, found.timeout, found.sides)
