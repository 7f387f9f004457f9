"""Convex obstacles in 2D and 3D, one frozen dataclass per shape of the scene format (numpy only, no fcl).

- `base`: the interface every shape offers (`Base`);
- `shapes2d`: Rectangle, Polygon, Circle, Ellipse;
- `shapes3d`: Box, Prism, Sphere, Ellipsoid, Cylinder and Cone (upright solids).

>>> Circle(center=(0.0, 0.0), radius=1.0).distance((3.0, 4.0))
4.0
"""

from planner.shapes.base import Base
from planner.shapes.shapes2d import SHAPES_2D, Circle, Ellipse, Obstacle2D, Polygon, Polygonal2D, Rectangle
from planner.shapes.shapes3d import (
    SHAPES_3D,
    Box,
    Cone,
    Cylinder,
    Ellipsoid,
    Extruded3D,
    Obstacle,
    Obstacle3D,
    Prism,
    Sphere,
    Upright,
)

__all__ = [
    "SHAPES_2D",
    "SHAPES_3D",
    "Base",
    "Box",
    "Circle",
    "Cone",
    "Cylinder",
    "Ellipse",
    "Ellipsoid",
    "Extruded3D",
    "Obstacle",
    "Obstacle2D",
    "Obstacle3D",
    "Polygon",
    "Polygonal2D",
    "Prism",
    "Rectangle",
    "Sphere",
    "Upright",
]
