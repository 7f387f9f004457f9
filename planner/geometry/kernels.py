"""Vectorised geometry kernels shared by obstacles, sub-goal rules and tests.

Everything here works on numpy arrays of points, shape (n, 2) or (n, 3), and
knows nothing about fcl or scenes.
"""

from __future__ import annotations

import math

import numpy as np

Array = np.ndarray


def rotation_z(yaw_rad: float) -> Array:
    """3x3 rotation about z by `yaw_rad` (counter-clockwise seen from above)."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rotation_2d(yaw_rad: float) -> Array:
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    return np.array([[c, -s], [s, c]])


def polygon_signed_area(vertices: Array) -> float:
    x, y = vertices[:, 0], vertices[:, 1]
    # the shoelace sum with slices (np.roll's per-call cost dominated for small polygons)
    inner = float(np.dot(x[:-1], y[1:]) - np.dot(y[:-1], x[1:]))
    return 0.5 * (inner + float(x[-1] * y[0] - y[-1] * x[0]))


def ccw(vertices: Array) -> Array:
    """The polygon's vertices in counter-clockwise order."""
    return vertices if polygon_signed_area(vertices) > 0 else vertices[::-1].copy()


def is_convex_polygon(vertices, tol: float = 1e-12) -> bool:
    """True for a simple convex polygon (collinear vertices allowed, either winding).

    Plain float arithmetic (a scene's polygons have a handful of vertices,
    where numpy's per-call overhead dominated loading 10,000 of them).
    """
    v = [(float(x), float(y)) for x, y in np.asarray(vertices, float).reshape(-1, 2).tolist()]
    n = len(v)
    if n < 3:
        return False
    e = [(v[(i + 1) % n][0] - v[i][0], v[(i + 1) % n][1] - v[i][1]) for i in range(n)]
    if any(math.hypot(ex, ey) <= tol for ex, ey in e):
        return False
    cross = [e[i][0] * e[(i + 1) % n][1] - e[i][1] * e[(i + 1) % n][0] for i in range(n)]
    scale = tol * (max(max(abs(x), abs(y)) for x, y in v) + 1.0) ** 2
    if not (all(c >= -scale for c in cross) or all(c <= scale for c in cross)):
        return False
    area = 0.5 * sum(v[i][0] * v[(i + 1) % n][1] - v[i][1] * v[(i + 1) % n][0] for i in range(n))
    if abs(area) <= scale:
        return False
    # A convex polygon turns once: the edge angles' total change is 2*pi.
    ang = [math.atan2(ey, ex) for ex, ey in e]
    turn = 0.0
    for i in range(n):
        d = ang[(i + 1) % n] - ang[i]
        turn += math.atan2(math.sin(d), math.cos(d))
    return abs(abs(turn) - 2 * math.pi) < 1e-6


def segment_point_distance(points: Array, a: Array, b: Array) -> Array:
    """Distance from each point (n, d) to each segment a[m]-b[m]: shape (n, m)."""
    p = points[:, None, :]
    ab = (b - a)[None, :, :]
    ap = p - a[None, :, :]
    denom = np.einsum("ijk,ijk->ij", ab, ab)
    t = np.clip(np.einsum("ijk,ijk->ij", ap, ab) / np.where(denom > 0, denom, 1.0), 0.0, 1.0)
    closest = a[None, :, :] + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def polygon_signed_distance(points: Array, vertices_ccw: Array) -> Array:
    """Signed distance from 2D points (n, 2) to a convex CCW polygon (negative inside)."""
    v = vertices_ccw
    w = np.roll(v, -1, axis=0)
    e = w - v
    normals = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]
    half = np.einsum("ijk,jk->ij", points[:, None, :] - v[None, :, :], normals)
    inside_depth = half.max(axis=1)
    outside = segment_point_distance(points, v, w).min(axis=1)
    return np.where(inside_depth <= 0.0, inside_depth, outside)


def extrusion_signed_distance(d_xy: Array, d_z: Array) -> Array:
    """Exact signed distance to a 2D shape extruded along z, from its two parts."""
    out = np.hypot(np.maximum(d_xy, 0.0), np.maximum(d_z, 0.0))
    return np.where((d_xy <= 0) & (d_z <= 0), np.maximum(d_xy, d_z), out)


def slab_signed_distance(z: Array, zmin: float, zmax: float) -> Array:
    return np.maximum(zmin - z, z - zmax)


def ellipsoid_signed_distance(local: Array, axes: Array, iterations: int = 64) -> Array:
    """Signed distance from points in the ellipse/ellipsoid's own frame to its surface.

    Exact up to bisection precision (Eberly's method): the closest point is
    x_i = a_i^2 y_i / (t + a_i^2) with F(t) = sum (a_i y_i / (t + a_i^2))^2 - 1 = 0,
    t > 0 outside and -min(a^2) < t < 0 inside.
    """
    y = np.abs(local) + 1e-9 * float(np.max(axes))  # keeps F(t) well defined on the axes
    a = np.asarray(axes, float)[None, :]
    a2 = a * a
    norm = np.linalg.norm(y, axis=1)
    lo = np.full(len(y), -float(a2.min()))
    hi = np.maximum(float(a.max()) * norm, 0.0)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        f = np.sum((a * y / (mid[:, None] + a2)) ** 2, axis=1) - 1.0
        pos = f > 0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    t = 0.5 * (lo + hi)
    x = a2 * y / (t[:, None] + a2)
    dist = np.linalg.norm(y - x, axis=1)
    inside = np.sum((y / a) ** 2, axis=1) < 1.0
    return np.where(inside, -dist, dist)


def revolve_coordinates(points: Array, axis_xy: Array, base_z: float) -> Array:
    """(r, z - base_z) of 3D points around a vertical axis: the meridian half-plane."""
    r = np.linalg.norm(points[:, :2] - axis_xy[None, :], axis=1)
    return np.stack([r, points[:, 2] - base_z], axis=1)


def path_length(path: Array) -> float:
    p = np.asarray(path, float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


def edge_half_planes(vertices_ccw) -> tuple[tuple[float, float, float, float, float], ...]:
    """(nx, ny, h, vx, vy) per edge of a convex CCW polygon: outward unit normal, n . x <= h inside, start vertex.

    Plain floats, for the scalar segment-entry tests.
    """
    v = vertices_ccw
    out = []
    for i in range(len(v)):
        x0, y0 = float(v[i, 0]), float(v[i, 1])
        x1, y1 = float(v[(i + 1) % len(v), 0]), float(v[(i + 1) % len(v), 1])
        ex, ey = x1 - x0, y1 - y0
        n = math.hypot(ex, ey)
        nx, ny = ey / n, -ex / n
        out.append((nx, ny, nx * x0 + ny * y0, x0, y0))
    return tuple(out)
