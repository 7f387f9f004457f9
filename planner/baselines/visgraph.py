"""The exact 2D shortest path over polygons, from extremitypathfinder (MIT), as a reference.

extremitypathfinder computes the true shortest path in a polygonal domain
(a reduced visibility graph over the extremities, then A*). It needs
polygons, so each obstacle grown by the vehicle's clearance is replaced by a
*circumscribed* polygon (a superset, so every path it returns keeps the
clearance, and is at most slightly longer than the true optimum):

- polygons and rectangles: buffered by the clearance with round joins whose
  chords are pushed out to be tangent to the true arcs
  (radius ``c / cos(pi / (4 q))``, q segments per quarter circle);
- circles: a regular `sides`-gon whose edges touch the grown circle;
- ellipses: the polygon of `sides` tangent lines of the ellipse (its
  vertices are ellipse points scaled by ``1 / cos(pi / sides)``), then
  buffered like a polygon when the clearance is positive.

Every obstacle is grown by a further `margin` so the path does not run
exactly through an obstacle's vertex, where a collision check of zero
clearance is decided by rounding. The library's preparation grows roughly
with the square of the vertex count (pure Python without numba), so the
defaults are modest: 16 sides lengthen a path that wraps a circle by at most
1.3 percent of the wrapped arc (tan(pi/16) / (pi/16)); on the Fig. 8 scene
the whole path comes out 0.17 percent above the true optimum. q = 4
segments per quarter circle bound the same overhead for grown corners at
0.3 percent.

The library wants disjoint holes inside one boundary, so the grown polygons
are merged and cut from the bounds with shapely; the free component that
holds the start is the domain. The polygon building is part of the timed
planning, as for every other method. Without extremitypathfinder or shapely
the method returns `Status.UNREACHABLE` saying so (`available()` tells
beforehand); benchmarks skip it.
"""

from __future__ import annotations

import math
from time import perf_counter

import numpy as np

from planner.result import PlanResult, PlanStats, Status
from planner.scene import Scene
from planner.shapes import Circle, Ellipse

NAME = "visgraph"


def available() -> bool:
    """extremitypathfinder and shapely are importable."""
    try:
        import extremitypathfinder  # noqa: F401
        import shapely  # noqa: F401
    except ImportError:
        return False
    return True


def _ellipse_polygon(center, a: float, b: float, yaw_deg: float, sides: int) -> np.ndarray:
    """Vertices of the `sides` tangent lines of an ellipse (circumscribed), CCW."""
    theta = (np.arange(sides) + 0.5) * 2 * np.pi / sides
    scale = 1.0 / math.cos(math.pi / sides)
    local = np.column_stack([a * np.cos(theta), b * np.sin(theta)]) * scale
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center, float)


def grown_polygon(obstacle, grow: float, sides: int = 16, quad_segs: int = 4):
    """A shapely polygon containing the obstacle grown by `grow` (see the module docstring)."""
    from shapely.geometry import Polygon as ShapelyPolygon

    if isinstance(obstacle, Circle):
        return ShapelyPolygon(
            _ellipse_polygon(obstacle.center, obstacle.radius + grow, obstacle.radius + grow, 0.0, sides)
        )
    if isinstance(obstacle, Ellipse):
        base = ShapelyPolygon(_ellipse_polygon(obstacle.center, *obstacle.axes, obstacle.yaw, sides))
    else:
        base = ShapelyPolygon(obstacle.vertices)
    if grow <= 0:
        return base
    if grow < 1e-3:  # only the margin: mitred corners keep the vertex count
        return base.buffer(grow, join_style="mitre", mitre_limit=1e3)
    return base.buffer(grow / math.cos(math.pi / (4 * quad_segs)), quad_segs=quad_segs)


def free_space(scene: Scene, margin: float, sides: int, quad_segs: int):
    """The bounds minus every grown obstacle: boundary (CCW) and holes (CW) of the start's component."""
    from shapely.geometry import Point, box
    from shapely.geometry.polygon import orient
    from shapely.ops import unary_union

    grow = scene.vehicle.clearance + margin
    blocked = unary_union([grown_polygon(o, grow, sides, quad_segs) for o in scene.obstacles])
    free = box(*scene.bounds.min, *scene.bounds.max).difference(blocked)
    parts = list(getattr(free, "geoms", [free]))
    start = Point(scene.start)
    part = min(parts, key=lambda p: p.distance(start)) if parts else None
    if part is None or part.is_empty:
        return None
    part = orient(part, sign=1.0)
    boundary = np.asarray(part.exterior.coords)[:-1]
    holes = [np.asarray(ring.coords)[:-1] for ring in part.interiors]
    return boundary, holes


def plan_visgraph(scene: Scene, sides: int = 16, quad_segs: int = 4, margin: float = 1e-5) -> PlanResult:
    """Shortest path among the circumscribed polygons of the grown obstacles (2D only)."""
    t0 = perf_counter()
    if scene.dim != 2:
        return PlanResult.failure(Status.UNREACHABLE, "visgraph is 2D only", NAME, 0.0)
    if not available():
        return PlanResult.failure(
            Status.UNREACHABLE, "extremitypathfinder or shapely is not installed", NAME, 0.0
        )
    from extremitypathfinder import PolygonEnvironment

    domain = free_space(scene, margin, sides, quad_segs)
    if domain is None:
        return PlanResult.failure(
            Status.UNREACHABLE, "no free space around the start", NAME, perf_counter() - t0
        )
    boundary, holes = domain
    env = PolygonEnvironment()
    env.store(boundary, holes, validate=False)  # also prepares the visibility graph
    path, length = env.find_shortest_path(tuple(scene.start), tuple(scene.goal), verify=False)
    elapsed = perf_counter() - t0
    stats = PlanStats(
        extra={
            "polygon_vertices": int(len(boundary) + sum(len(h) for h in holes)),
            "holes": len(holes),
            "sides": sides,
            "margin": margin,
        }
    )
    if not path or length is None:
        return PlanResult.failure(
            Status.UNREACHABLE, "no path among the grown polygons", NAME, elapsed, stats=stats
        )
    return PlanResult.from_path([tuple(map(float, p)) for p in path], NAME, elapsed, stats=stats)
