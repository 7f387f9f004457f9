"""fcl geometry for every obstacle shape: the solid and pose the collision world registers.

The shapes (`planner.shapes`) know nothing of fcl; this module maps each
shape class (walking the MRO, so a subclass uses its base's builder) to its
fcl solid. 2D obstacles live in fcl as solids symmetric about z = 0 whose cut
by that plane is the shape (prisms, cylinders, an ellipsoid): the distance
from a point or segment in z = 0 to such a solid is realised in z = 0, so 3D
capsule checks answer the 2D question exactly.
"""

from __future__ import annotations

from functools import lru_cache

import fcl
import numpy as np

from planner.geometry.kernels import rotation_z
from planner.shapes.base import Base
from planner.shapes.shapes2d import Circle, Ellipse, Polygonal2D, Rectangle
from planner.shapes.shapes3d import Box, Cone, Cylinder, Ellipsoid, Extruded3D, Sphere

Array = np.ndarray


@lru_cache(maxsize=64)
def _prism_faces(n: int) -> Array:
    """fcl's face list for an n-gon prism (bottom ring 0..n-1, top ring n..2n-1): the same for every n-gon."""
    faces: list[int] = [n, *range(n - 1, -1, -1)]  # bottom, outward normal -z
    faces += [n, *range(n, 2 * n)]  # top, +z
    for i in range(n):
        j = (i + 1) % n
        faces += [4, i, j, n + j, n + i]
    out = np.array(faces, dtype=np.int64)
    out.setflags(write=False)
    return out


def _convex_prism(footprint_ccw: Array, zmin: float, zmax: float) -> fcl.Convex:
    """fcl.Convex for a convex polygon extruded between two heights."""
    n = len(footprint_ccw)
    verts = np.empty((2 * n, 3))
    verts[:n, :2] = footprint_ccw
    verts[n:, :2] = footprint_ccw
    verts[:n, 2] = zmin
    verts[n:, 2] = zmax
    return fcl.Convex(verts, n + 2, _prism_faces(n))


def _polygon_prism(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    v = o.vertices
    half = float(np.ptp(v, axis=0).max()) + 1.0  # as tall as the footprint is wide, plus one
    return _convex_prism(v, -half, half), fcl.Transform()


def _rectangle(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    """A tall fcl.Box turned by the yaw: the same solid as the prism, built without a hull."""
    w, h = float(o.size[0]), float(o.size[1])
    half = max(w, h) + 1.0  # as the prism: taller than any 2D capsule needs
    return fcl.Box(w, h, 2.0 * half), fcl.Transform(rotation_z(np.radians(o.yaw)), np.array([*o.center, 0.0]))


def _circle(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    half = 2.0 * o.radius + 1.0
    return fcl.Cylinder(o.radius, 2 * half), fcl.Transform(np.array([*o.center, 0.0]))


def _ellipse(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    a, b = o.axes
    rot = rotation_z(np.radians(o.yaw))
    return fcl.Ellipsoid(a, b, max(a, b)), fcl.Transform(rot, np.array([*o.center, 0.0]))


def _extruded_prism(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    zlo, zhi = o.z_range
    return _convex_prism(o.footprint, zlo, zhi), fcl.Transform()


def _box(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    rot = rotation_z(np.radians(o.yaw))
    return fcl.Box(*o.size), fcl.Transform(rot, np.asarray(o.center, float))


def _sphere(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    return fcl.Sphere(o.radius), fcl.Transform(np.asarray(o.center, float))


def _ellipsoid(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    return fcl.Ellipsoid(*o.axes), fcl.Transform(o.rotation, np.asarray(o.center, float))


def _upright_pose(o) -> fcl.Transform:
    """fcl's cylinders and cones are centred on their axis (a cone's apex at +height/2)."""
    x, y, z = o.base
    return fcl.Transform(np.array([x, y, z + o.height / 2]))


def _cylinder(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    return fcl.Cylinder(o.radius, o.height), _upright_pose(o)


def _cone(o) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    return fcl.Cone(o.radius, o.height), _upright_pose(o)


_BUILDERS = {
    Polygonal2D: _polygon_prism,
    Rectangle: _rectangle,
    Circle: _circle,
    Ellipse: _ellipse,
    Extruded3D: _extruded_prism,
    Box: _box,
    Sphere: _sphere,
    Ellipsoid: _ellipsoid,
    Cylinder: _cylinder,
    Cone: _cone,
}


def fcl_geometry(obstacle: Base) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
    """The fcl solid and its pose for `obstacle` (the builder of its class or nearest base class)."""
    for cls in type(obstacle).__mro__:
        build = _BUILDERS.get(cls)
        if build is not None:
            return build(obstacle)
    raise TypeError(f"no fcl geometry for {type(obstacle).__name__}")
