"""numpy-only geometry: the vectorised kernels, the one segment-clipping helper and the segment-entry solvers."""

from planner.geometry.kernels import (
    Array,
    ccw,
    ellipsoid_signed_distance,
    extrusion_signed_distance,
    is_convex_polygon,
    path_length,
    polygon_signed_area,
    polygon_signed_distance,
    revolve_coordinates,
    rotation_2d,
    rotation_z,
    segment_point_distance,
    slab_signed_distance,
)

__all__ = [
    "Array",
    "ccw",
    "ellipsoid_signed_distance",
    "extrusion_signed_distance",
    "is_convex_polygon",
    "path_length",
    "polygon_signed_area",
    "polygon_signed_distance",
    "revolve_coordinates",
    "rotation_2d",
    "rotation_z",
    "segment_point_distance",
    "slab_signed_distance",
]
