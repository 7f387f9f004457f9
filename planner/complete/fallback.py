"""The complete fallback for a scene: 2D scenes, and 3D scenes whose obstacles all span floor to ceiling.

A 3D scene whose every obstacle is a box, prism or cylinder covering the
bounds' heights is its ground track: every path avoids the footprints, and
the shortest 3D path is the shortest 2D path round the footprints with the
height changing in proportion to the ground distance (Minkowski's
inequality, as in `planner.subgoal.walls`). Every other 3D scene (and every
3D scene when shapely is missing) goes to the resolution-complete grid of
`planner.complete.grid3d`.
"""

from __future__ import annotations

import math

import numpy as np

from planner.complete.free2d import Fallback, available, plan_free2d, shortest_free2d
from planner.complete.grid3d import plan_grid3d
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
    """`plan_free2d` on the scene (or its ground track), else `plan_grid3d`; None for a 2D scene without shapely."""
    if scene.dim == 2:
        if not available():
            return None
        obstacles = list(scene.obstacles)
    else:
        track = ground_track(scene) if available() else None
        if track is None:
            return plan_grid3d(scene, margin, deadline)
        obstacles = track
    c = scene.vehicle.clearance
    found = plan_free2d(
        obstacles, c, margin - c, scene.bounds.lo, scene.bounds.hi, scene.start, scene.goal, deadline
    )
    if found.path is None or scene.dim == 2:
        return found
    path = _lift(found.path, float(scene.start[2]), float(scene.goal[2]))
    return Fallback(path, found.reason, found.proved, found.timeout, found.sides)


COMPETE_SIDES = 16  # sides a turn of the competitor's circumscribed polygons (at most tan(pi/16)/(pi/16) = 1.3 % on a wrapped arc)
COMPETE_MAX_OBSTACLES = 400  # beyond this many obstacles in the ellipse the competitor is not run


def near_ellipse(boxes_lo: np.ndarray, boxes_hi: np.ndarray, a, b, length: float) -> np.ndarray:
    """Indices of the boxes (n, 2) that may meet the ellipse {p : |p a| + |p b| <= length}.

    A box is left out when dist(a, box) + dist(b, box) > length: every point
    p of it has |p a| + |p b| at least that. Every path from a to b no
    longer than `length` lies in the ellipse, so it meets only the
    obstacles of the boxes kept.
    """
    a2, b2 = np.asarray(a, float)[:2], np.asarray(b, float)[:2]
    da = np.hypot(*np.maximum(0.0, np.maximum(boxes_lo - a2, a2 - boxes_hi)).T)
    db = np.hypot(*np.maximum(0.0, np.maximum(boxes_lo - b2, b2 - boxes_hi)).T)
    return np.flatnonzero(da + db <= length)


def competitor(scene, boxes, margin: float, bound: float, deadline: float = math.inf) -> np.ndarray | None:
    """A path shorter than `bound`, from the visibility graph of the free space, or None.

    For a 2D scene, and for a 3D scene that is its ground track (every
    obstacle full-height, `ground_track`): there the 2D path must be shorter
    than sqrt(bound^2 - dz^2) and is lifted as in `complete_fallback`.
    `boxes` are the obstacles' axis-aligned boxes grown by the margin, (lo,
    hi) as (n, d) arrays. Only the obstacles whose box meets the ellipse of
    every path no longer than `bound` are polygonised (see `near_ellipse`):
    the shortest path avoiding them is the shortest path of the scene when
    it is shorter than `bound`. None when shapely is missing, the 3D scene
    is not its ground track, more than `COMPETE_MAX_OBSTACLES` obstacles lie
    in the ellipse, no shorter path exists in the polygonised free space, or
    the deadline comes first.
    """
    obstacles = list(scene.obstacles) if scene.dim == 2 else ground_track(scene)
    if obstacles is None or not available():
        return None
    dz = float(scene.goal[2] - scene.start[2]) if scene.dim == 3 else 0.0
    if bound * bound <= dz * dz:
        return None
    bound2d = math.sqrt(bound * bound - dz * dz)
    near = near_ellipse(boxes[0][:, :2], boxes[1][:, :2], scene.start, scene.goal, bound2d)
    if len(near) > COMPETE_MAX_OBSTACLES:
        return None
    c = scene.vehicle.clearance
    path = shortest_free2d(
        [obstacles[i] for i in near.tolist()],
        c,
        margin - c,
        scene.bounds.lo,
        scene.bounds.hi,
        scene.start,
        scene.goal,
        bound2d,
        deadline,
        COMPETE_SIDES,
    )
    if path is None or scene.dim == 2:
        return path
    return _lift(path, float(scene.start[2]), float(scene.goal[2]))
