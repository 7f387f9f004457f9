"""The 3D obstacles: extruded footprints (box, prism), sphere, ellipsoid and the upright solids (cylinder, cone).

>>> Sphere(center=(0.0, 0.0, 0.0), radius=1.0).distance((0.0, 0.0, 3.0))
2.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.geometry.clip import clip_segment
from planner.geometry.entry import (
    ball_entry,
    entry_parameter,
    interval_from_breaks,
    quadratic_roots,
    refine_entry,
)
from planner.geometry.kernels import (
    ccw,
    edge_half_planes,
    ellipsoid_signed_distance,
    extrusion_signed_distance,
    polygon_signed_distance,
    revolve_coordinates,
    rotation_z,
    slab_signed_distance,
)
from planner.shapes.base import Array, Base
from planner.shapes.shapes2d import Obstacle2D, Rectangle

# ---------------------------------------------------------------- 3D shapes


class Extruded3D(Base):
    """A convex footprint between two heights (box, prism)."""

    dim = 3

    @property
    def footprint(self) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def signed_distance(self, points: Array) -> Array:
        p = np.asarray(points, float)
        d_xy = polygon_signed_distance(p[:, :2], self.footprint)
        return extrusion_signed_distance(
            d_xy, slab_signed_distance(p[:, 2], self.z_range[0], self.z_range[1])
        )

    def aabb(self) -> tuple[Array, Array]:
        f = self.footprint
        zlo, zhi = self.z_range
        return np.array([*f.min(axis=0), zlo]), np.array([*f.max(axis=0), zhi])

    @cached_property
    def _half_planes3(self) -> tuple[tuple[float, float, float], ...]:
        """(nx, ny, h) per footprint edge: outward unit normal, n . x <= h inside."""
        return tuple(plane[:3] for plane in edge_half_planes(self.footprint))

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """First t in [0, 1] where a -> b comes within `margin` of the solid.

        Slab clipping against the footprint's half-planes and the heights, all
        pushed out by `margin` (a mitred solid containing the grown one), gives
        the bracket: exact where it enters through a face; on a rounded edge
        or corner the entry follows in closed form (`_rounded_entry`).
        """
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        ax, ay, az = float(a[0]), float(a[1]), float(a[2])
        dx, dy, dz = float(b[0]) - ax, float(b[1]) - ay, float(b[2]) - az
        zlo, zhi = self.z_range
        planes = [(nx, ny, 0.0, h) for nx, ny, h in self._half_planes3]
        planes += [(0.0, 0.0, 1.0, zhi), (0.0, 0.0, -1.0, -zlo)]
        span = clip_segment(
            (h + margin - (nx * ax + ny * ay + nz * az), nx * dx + ny * dy + nz * dz)
            for nx, ny, nz, h in planes
        )
        if span is None:
            return None
        t0 = span[0]
        if (
            margin <= 0.0
            or self._distance_at(ax + t0 * dx, ay + t0 * dy, az + t0 * dz) <= margin * (1 + 1e-9) + 1e-12
        ):
            return t0  # entered through a face (or a already within the margin): the bracket is exact
        return self._rounded_entry((ax, ay, az), (dx, dy, dz), margin, t0)

    def _distance_at(self, x: float, y: float, z: float) -> float:
        """`signed_distance` of one point in plain floats (the entry test's hot path)."""
        planes = self._half_planes3
        inside = max(nx * x + ny * y - h for nx, ny, h in planes)
        if inside <= 0.0:
            d_xy = inside
        else:
            verts = self.footprint
            d_xy = math.inf
            n = len(verts)
            for i in range(n):
                x0, y0 = float(verts[i, 0]), float(verts[i, 1])
                x1, y1 = float(verts[(i + 1) % n, 0]), float(verts[(i + 1) % n, 1])
                ex, ey = x1 - x0, y1 - y0
                u = min(1.0, max(0.0, ((x - x0) * ex + (y - y0) * ey) / (ex * ex + ey * ey)))
                d_xy = min(d_xy, math.hypot(x - x0 - u * ex, y - y0 - u * ey))
        zlo, zhi = self.z_range
        d_z = max(zlo - z, z - zhi)
        return math.hypot(d_xy, d_z) if d_xy > 0.0 and d_z > 0.0 else max(d_xy, d_z)

    def _rounded_entry(self, a: tuple, d: tuple, m: float, t0: float) -> float | None:
        """The first entry into the solid grown by m, in closed form, where the mitred bracket entered at t0.

        The grown solid is the union of the solid, a slab of depth m on each
        face, a cylinder of radius m on each edge and a ball on each corner:
        its first entry is the least of theirs (a slab counts on its outer
        face only, the cylinders cover its sides). Each is a plane crossing or
        a quadratic root, checked against the piece's extent.
        """
        ax, ay, az = a
        dx, dy, dz = d
        zlo, zhi = self.z_range
        verts = [(float(x), float(y)) for x, y in self.footprint]
        n = len(verts)
        planes = self._half_planes3
        best = math.inf
        tol = 1e-9 * (1.0 + m)

        def consider(t: float) -> None:
            nonlocal best
            if t0 - 1e-9 <= t < best and t <= 1.0:
                best = max(t, 0.0)

        def in_footprint(x: float, y: float) -> bool:
            return all(nx * x + ny * y <= h + tol for nx, ny, h in planes)

        # Face slabs: the offset planes, inside the face's own extent.
        for i, (nx, ny, h) in enumerate(planes):
            den = nx * dx + ny * dy
            if den < 0:
                t = (h + m - (nx * ax + ny * ay)) / den
                x, y, z = ax + t * dx, ay + t * dy, az + t * dz
                (x0, y0), (x1, y1) = verts[i], verts[(i + 1) % n]
                ex, ey = x1 - x0, y1 - y0
                u = ((x - x0) * ex + (y - y0) * ey) / (ex * ex + ey * ey)
                if -tol <= u <= 1 + tol and zlo - tol <= z <= zhi + tol:
                    consider(t)
        for zface, sign in ((zhi + m, -1.0), (zlo - m, 1.0)):
            if dz * sign > 0:
                t = (zface - az) / dz
                if in_footprint(ax + t * dx, ay + t * dy):
                    consider(t)
        # Vertical edge cylinders, within the heights.
        qa = dx * dx + dy * dy
        for vx, vy in verts:
            if qa > 1e-300:
                wx, wy = ax - vx, ay - vy
                qb = wx * dx + wy * dy
                disc = qb * qb - qa * (wx * wx + wy * wy - m * m)
                if disc >= 0:
                    t = (-qb - math.sqrt(disc)) / qa
                    if zlo - tol <= az + t * dz <= zhi + tol:
                        consider(t)
            # Corner balls, top and bottom.
            for vz in (zlo, zhi):
                wx, wy, wz = ax - vx, ay - vy, az - vz
                qa3 = qa + dz * dz
                qb3 = wx * dx + wy * dy + wz * dz
                disc = qb3 * qb3 - qa3 * (wx * wx + wy * wy + wz * wz - m * m)
                if qa3 > 1e-300 and disc >= 0:
                    consider((-qb3 - math.sqrt(disc)) / qa3)
        # Horizontal edge cylinders (top and bottom rims), within the edge.
        for i in range(n):
            (x0, y0), (x1, y1) = verts[i], verts[(i + 1) % n]
            ex, ey = x1 - x0, y1 - y0
            length = math.hypot(ex, ey)
            ux, uy = ex / length, ey / length
            du = dx * ux + dy * uy
            qa2 = dx * dx + dy * dy + dz * dz - du * du
            if qa2 <= 1e-300:
                continue
            for vz in (zlo, zhi):
                wx, wy, wz = ax - x0, ay - y0, az - vz
                wu = wx * ux + wy * uy
                qb2 = wx * dx + wy * dy + wz * dz - wu * du
                disc = qb2 * qb2 - qa2 * (wx * wx + wy * wy + wz * wz - wu * wu - m * m)
                if disc >= 0:
                    t = (-qb2 - math.sqrt(disc)) / qa2
                    if -tol <= wu + t * du <= length + tol:
                        consider(t)
        return best if best < math.inf else None

    @property
    def z_range(self) -> tuple[float, float]:  # pragma: no cover - interface
        raise NotImplementedError


@dataclass(frozen=True)
class Box(Extruded3D):
    center: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float = 0.0

    kind = "box"

    @cached_property
    def footprint(self) -> Array:
        return Rectangle(self.center[:2], self.size[:2], self.yaw).vertices

    @property
    def z_range(self) -> tuple[float, float]:
        return self.center[2] - self.size[2] / 2, self.center[2] + self.size[2] / 2

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}


@dataclass(frozen=True)
class Prism(Extruded3D):
    points: tuple[tuple[float, float], ...]
    z: tuple[float, float]

    kind = "prism"

    @cached_property
    def footprint(self) -> Array:
        return ccw(np.asarray(self.points, float))

    @property
    def z_range(self) -> tuple[float, float]:
        return float(self.z[0]), float(self.z[1])

    def to_dict(self) -> dict:
        return {"type": self.kind, "vertices": [list(p) for p in self.points], "z": list(self.z)}


@dataclass(frozen=True)
class Sphere(Base):
    center: tuple[float, float, float]
    radius: float

    dim = 3
    kind = "sphere"

    def signed_distance(self, points: Array) -> Array:
        return (
            np.linalg.norm(np.asarray(points, float) - np.asarray(self.center, float), axis=1) - self.radius
        )

    def aabb(self) -> tuple[Array, Array]:
        c = np.asarray(self.center, float)
        return c - self.radius, c + self.radius

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b comes within `margin` of the sphere."""
        return ball_entry(a, b, self.center, self.radius + margin)

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class Ellipsoid(Base):
    center: tuple[float, float, float]
    axes: tuple[float, float, float]
    yaw: float = 0.0

    dim = 3
    kind = "ellipsoid"

    @cached_property
    def rotation(self) -> Array:
        return rotation_z(np.radians(self.yaw))

    def to_local(self, points: Array) -> Array:
        return (np.asarray(points, float) - np.asarray(self.center, float)) @ self.rotation

    def to_world(self, local: Array) -> Array:
        return np.asarray(local, float) @ self.rotation.T + np.asarray(self.center, float)

    def signed_distance(self, points: Array) -> Array:
        return ellipsoid_signed_distance(self.to_local(points), np.asarray(self.axes, float))

    def aabb(self) -> tuple[Array, Array]:
        a, b, c = self.axes
        t = np.radians(self.yaw)
        ex = np.hypot(a * np.cos(t), b * np.sin(t))
        ey = np.hypot(a * np.sin(t), b * np.cos(t))
        ctr = np.asarray(self.center, float)
        return ctr - [ex, ey, c], ctr + [ex, ey, c]

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """First t in [0, 1] where a -> b comes within `margin` of the ellipsoid.

        Bracketed by the ellipsoid with its axes times 1 + margin / min(axes)
        (a quadratic; it contains the grown solid and is the solid for margin
        0), refined by sampling inside the bracket.
        """
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        scale = 1.0 + margin / min(self.axes)
        axes = np.asarray(self.axes, float) * scale
        la, lb = self.to_local(np.stack([a, b])) / axes
        d = lb - la
        qa, qb, qc = float(d @ d), 2.0 * float(la @ d), float(la @ la) - 1.0
        breaks = [0.0, 1.0] + quadratic_roots(qa, qb, qc)
        span = interval_from_breaks(lambda t: float(np.sum((la + t * d) ** 2)) <= 1.0 + 1e-9, breaks)
        if span is None:
            return None
        if margin <= 0.0:
            return span[0]
        return entry_parameter(self, a, b, margin, span[0], span[1])

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "axes": list(self.axes), "yaw": self.yaw}


@dataclass(frozen=True)
class Upright(Base):
    """A solid of revolution about a vertical axis, standing on `base` (cylinder, cone)."""

    base: tuple[float, float, float]
    radius: float
    height: float

    dim = 3

    @property
    def z_range(self) -> tuple[float, float]:
        return self.base[2], self.base[2] + self.height

    def aabb(self) -> tuple[Array, Array]:
        x, y, z = self.base
        r = self.radius
        return np.array([x - r, y - r, z]), np.array([x + r, y + r, z + self.height])

    def to_dict(self) -> dict:
        return {"type": self.kind, "base": list(self.base), "radius": self.radius, "height": self.height}


@dataclass(frozen=True)
class Cylinder(Upright):
    kind = "cylinder"

    def signed_distance(self, points: Array) -> Array:
        p = np.asarray(points, float)
        d_xy = np.linalg.norm(p[:, :2] - np.asarray(self.base[:2], float), axis=1) - self.radius
        return extrusion_signed_distance(d_xy, slab_signed_distance(p[:, 2], *self.z_range))

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """First t in [0, 1] where a -> b comes within `margin` of the cylinder.

        The infinite cylinder of radius + margin cut by the heights +- margin
        (contains the grown solid; exact on the side and the discs), refined
        inside that bracket on the rounded rims.
        """
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        cx, cy, zb = (float(v) for v in self.base)
        fx, fy, fz = float(a[0]) - cx, float(a[1]) - cy, float(a[2]) - zb
        dx, dy, dz = float(b[0]) - float(a[0]), float(b[1]) - float(a[1]), float(b[2]) - float(a[2])
        rr = self.radius + margin
        zlo, zhi = -margin, self.height + margin
        tol = 1e-9 * (1.0 + rr + self.height)
        breaks = [0.0, 1.0]
        breaks += quadratic_roots(dx * dx + dy * dy, 2.0 * (fx * dx + fy * dy), fx * fx + fy * fy - rr * rr)
        if abs(dz) > 1e-300:
            breaks += [(zlo - fz) / dz, (zhi - fz) / dz]

        def inside(t: float) -> bool:
            x, y, z = fx + t * dx, fy + t * dy, fz + t * dz
            return x * x + y * y <= (rr + tol) ** 2 and zlo - tol <= z <= zhi + tol

        span = interval_from_breaks(inside, breaks)
        if span is None:
            return None
        return refine_entry(self, a, b, margin, span[0], span[1])


@dataclass(frozen=True)
class Cone(Upright):
    kind = "cone"

    @cached_property
    def meridian(self) -> Array:
        """The cone's cut by a half-plane through its axis, in (r, z - base_z), CCW."""
        return np.array([[0.0, 0.0], [self.radius, 0.0], [0.0, self.height]])

    def radius_at(self, z: float) -> float:
        """Radius of the horizontal cut at height z (0 outside the cone's heights)."""
        frac = (z - self.base[2]) / self.height
        return float(self.radius * (1.0 - frac)) if 0.0 <= frac <= 1.0 else 0.0

    def signed_distance(self, points: Array) -> Array:
        # Exact outside; inside, the depth also counts the axis edge, so it is
        # too shallow but keeps the right sign.
        rz = revolve_coordinates(np.asarray(points, float), np.asarray(self.base[:2], float), self.base[2])
        return polygon_signed_distance(rz, self.meridian)

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """First t in [0, 1] where a -> b comes within `margin` of the cone.

        The meridian triangle's base and slanted side pushed out by `margin`
        bound a larger cone cut by a plane (it contains the grown solid, and
        is the cone itself for margin 0); the line meets it where a quadratic
        changes sign. Refined inside that bracket on the rounded rim and apex.
        """
        a = np.asarray(a, float)
        b = np.asarray(b, float)
        cx, cy, zb = (float(v) for v in self.base)
        R, H = float(self.radius), float(self.height)
        L = math.hypot(R, H)
        k = R / H
        z_apex = H + margin * L / R  # apex of the offset side, above the base
        fx, fy, fz = float(a[0]) - cx, float(a[1]) - cy, float(a[2]) - zb
        dx, dy, dz = float(b[0]) - float(a[0]), float(b[1]) - float(a[1]), float(b[2]) - float(a[2])
        w0 = z_apex - fz  # w(t) = w0 - dz t, height below the offset apex
        tol = 1e-9 * (1.0 + R + H)
        breaks = [0.0, 1.0]
        breaks += quadratic_roots(
            dx * dx + dy * dy - k * k * dz * dz,
            2.0 * (fx * dx + fy * dy + k * k * w0 * dz),
            fx * fx + fy * fy - k * k * w0 * w0,
        )
        if abs(dz) > 1e-300:
            breaks += [w0 / dz, (-margin - fz) / dz]

        def inside(t: float) -> bool:
            x, y, z = fx + t * dx, fy + t * dy, fz + t * dz
            w = w0 - dz * t
            return w >= -tol and z >= -margin - tol and math.sqrt(x * x + y * y) <= k * max(w, 0.0) + tol

        span = interval_from_breaks(inside, breaks)
        if span is None:
            return None
        return refine_entry(self, a, b, margin, span[0], span[1])


Obstacle3D = Box | Prism | Sphere | Ellipsoid | Cylinder | Cone
Obstacle = Obstacle2D | Obstacle3D
SHAPES_3D = {cls.kind: cls for cls in (Box, Prism, Sphere, Ellipsoid, Cylinder, Cone)}
