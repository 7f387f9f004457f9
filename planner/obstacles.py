"""Convex obstacles in 2D and 3D, one frozen dataclass per shape of the scene format.

Every obstacle offers the same small interface:

- ``signed_distance(points)``: exact, vectorised, negative inside; the planner's
  own geometry and the tests' independent check (fcl is not involved);
- ``contains(p, margin)``: inside the obstacle grown by ``margin``;
- ``aabb()``: axis-aligned bounds;
- ``fcl_geometry()``: the shape and pose for the collision world;
- ``to_dict()``: the scene-format object it was read from.

2D obstacles live in fcl as solids symmetric about z = 0 whose cut by that
plane is the shape (prisms, cylinders, an ellipsoid): the distance from a point
or segment in z = 0 to such a solid is realised in z = 0, so 3D capsule checks
answer the 2D question exactly.

>>> Circle(center=(0.0, 0.0), radius=1.0).signed_distance(np.array([[3.0, 4.0]]))
array([4.])
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache
import math
from typing import ClassVar, Union

import fcl
import numpy as np

from .geometry import (
    ccw,
    ellipsoid_signed_distance,
    extrusion_signed_distance,
    polygon_signed_distance,
    revolve_coordinates,
    rotation_2d,
    rotation_z,
    slab_signed_distance,
)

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


def _ball_entry(a: Array, b: Array, center, radius: float) -> float | None:
    """Smallest t in [0, 1] with |a + t (b - a) - center| <= radius, or None."""
    fx = [float(a[k]) - float(center[k]) for k in range(len(center))]
    dx = [float(b[k]) - float(a[k]) for k in range(len(center))]
    cc = sum(v * v for v in fx) - radius * radius
    if cc <= 0.0:
        return 0.0
    aa = sum(v * v for v in dx)
    bb = sum(f * d for f, d in zip(fx, dx))
    if aa <= 0.0 or bb >= 0.0:
        return None
    disc = bb * bb - aa * cc
    if disc < 0.0:
        return None
    t = (-bb - math.sqrt(disc)) / aa
    return t if t <= 1.0 else None


def _refine_entry(obstacle, a: Array, b: Array, margin: float, t0: float, t1: float) -> float | None:
    """The entry into the obstacle grown by `margin`, given [t0, t1] from a shape that contains it.

    When the bracketing shape's entry point is already within `margin` of the
    obstacle (a face entry, the common case) it is the exact answer; in a
    corner's rounded part the entry is found by sampling inside the bracket
    (`collision.entry_parameter`, which errs early, never late).
    """
    p = a + t0 * (b - a)
    if margin <= 0.0 or obstacle.distance(p) <= margin * (1.0 + 1e-9) + 1e-12:
        return t0
    from .collision import entry_parameter  # the sampled refinement lives with the world

    return entry_parameter(obstacle, a, b, margin, t0, t1)


def _interval_from_breaks(inside, breaks) -> tuple[float, float] | None:
    """[first, last] of the breakpoints in [0, 1] where the convex set test `inside(t)` holds."""
    ts = sorted(t for t in breaks if 0.0 <= t <= 1.0)
    hits = [t for t in ts if inside(t)]
    if not hits:
        return None
    return hits[0], hits[-1]


def _quadratic_roots(qa: float, qb: float, qc: float) -> list[float]:
    """Real roots of qa t^2 + qb t + qc (qb is the full linear coefficient)."""
    if abs(qa) < 1e-18:
        return [] if abs(qb) < 1e-18 else [-qc / qb]
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return []
    r = math.sqrt(disc)
    return [(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)]


def _clip_interval(terms) -> tuple[float, float] | None:
    """Cyrus-Beck clipping: the t in [0, 1] with num - den * t >= 0 for every (num, den), or None.

    Each half-space n . p <= h + margin gives num = h + margin - n . a and
    den = n . (b - a) for the segment a + t (b - a).
    """
    t0, t1 = 0.0, 1.0
    for num, den in terms:
        if abs(den) < 1e-300:
            if num < 0.0:
                return None
            continue
        t = num / den
        if den < 0.0:
            if t > t0:
                t0 = t
        elif t < t1:
            t1 = t
        if t0 > t1:
            return None
    return t0, t1


class _Base:
    dim: ClassVar[int]
    kind: ClassVar[str]

    def signed_distance(self, points: Array) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def contains(self, point, margin: float = 0.0) -> bool:
        """True when `point` is strictly inside the obstacle grown by `margin`."""
        p = np.asarray(point, float).reshape(1, -1)
        return bool(self.signed_distance(p)[0] < margin)

    def distance(self, point) -> float:
        return float(self.signed_distance(np.asarray(point, float).reshape(1, -1))[0])


# ---------------------------------------------------------------- 2D shapes


class _Polygonal2D(_Base):
    dim = 2

    @property
    def vertices(self) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def signed_distance(self, points: Array) -> Array:
        return polygon_signed_distance(np.asarray(points, float)[:, :2], self.vertices)

    def aabb(self) -> tuple[Array, Array]:
        v = self.vertices
        return v.min(axis=0), v.max(axis=0)

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        lo, hi = self.aabb()
        half = float(max(hi - lo)) + 1.0
        return _convex_prism(self.vertices, -half, half), fcl.Transform()

    @cached_property
    def _half_planes(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """(nx, ny, h, vx, vy) per edge: outward unit normal, n . x <= h inside, start vertex."""
        v = self.vertices
        out = []
        for i in range(len(v)):
            x0, y0 = float(v[i, 0]), float(v[i, 1])
            x1, y1 = float(v[(i + 1) % len(v), 0]), float(v[(i + 1) % len(v), 1])
            ex, ey = x1 - x0, y1 - y0
            n = math.hypot(ex, ey)
            nx, ny = ey / n, -ex / n
            out.append((nx, ny, nx * x0 + ny * y0, x0, y0))
        return tuple(out)

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b enters the polygon grown by `margin`.

        Clip against the mitred offset (the edges pushed out by `margin`);
        where that entry lies in a corner's mitre, the true entry is on the
        corner's disc of radius `margin` (the Minkowski sum with a disc is
        the offset edges plus vertex circles).
        """
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        span = _clip_interval((h + margin - (nx * ax + ny * ay), nx * dx + ny * dy)
                              for nx, ny, h, _, _ in self._half_planes)
        if span is None:
            return None
        t0 = span[0]
        if margin <= 0.0:
            return t0
        px, py = ax + t0 * dx, ay + t0 * dy
        if self.distance((px, py)) <= margin * (1.0 + 1e-9) + 1e-12:
            return t0
        best = None
        a2 = np.array([ax, ay])
        b2 = np.array([ax + dx, ay + dy])
        for _, _, _, vx, vy in self._half_planes:
            t = _ball_entry(a2, b2, (vx, vy), margin)
            if t is not None and t >= t0 - 1e-12 and (best is None or t < best):
                best = t
        return best


@dataclass(frozen=True)
class Rectangle(_Polygonal2D):
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0  # degrees

    kind = "rectangle"

    @cached_property
    def vertices(self) -> Array:
        w, h = self.size[0] / 2, self.size[1] / 2
        corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        return corners @ rotation_2d(np.radians(self.yaw)).T + np.asarray(self.center, float)

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        """A tall fcl.Box turned by the yaw: the same solid as the prism, built without a hull."""
        w, h = float(self.size[0]), float(self.size[1])
        half = max(w, h) + 1.0  # as the prism: taller than any 2D capsule needs
        return fcl.Box(w, h, 2.0 * half), fcl.Transform(rotation_z(np.radians(self.yaw)),
                                                         np.array([*self.center, 0.0]))

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}


@dataclass(frozen=True)
class Polygon(_Polygonal2D):
    points: tuple[tuple[float, float], ...]

    kind = "polygon"

    @cached_property
    def vertices(self) -> Array:
        return ccw(np.asarray(self.points, float))

    def to_dict(self) -> dict:
        return {"type": self.kind, "vertices": [list(p) for p in self.points]}


@dataclass(frozen=True)
class Circle(_Base):
    center: tuple[float, float]
    radius: float

    dim = 2
    kind = "circle"

    def signed_distance(self, points: Array) -> Array:
        p = np.asarray(points, float)[:, :2]
        return np.linalg.norm(p - np.asarray(self.center, float), axis=1) - self.radius

    def aabb(self) -> tuple[Array, Array]:
        c = np.asarray(self.center, float)
        return c - self.radius, c + self.radius

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        half = 2.0 * self.radius + 1.0
        return fcl.Cylinder(self.radius, 2 * half), fcl.Transform(np.array([*self.center, 0.0]))

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b comes within `margin` of the circle.

        `_ball_entry` written out for two coordinates: the search asks this
        for most segments on circle scenes.
        """
        cx, cy = self.center
        fx, fy = float(a[0]) - cx, float(a[1]) - cy
        r = self.radius + margin
        cc = fx * fx + fy * fy - r * r
        if cc <= 0.0:
            return 0.0
        dx, dy = float(b[0]) - float(a[0]), float(b[1]) - float(a[1])
        bb = fx * dx + fy * dy
        aa = dx * dx + dy * dy
        if aa <= 0.0 or bb >= 0.0:
            return None
        disc = bb * bb - aa * cc
        if disc < 0.0:
            return None
        t = (-bb - math.sqrt(disc)) / aa
        return t if t <= 1.0 else None

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class Ellipse(_Base):
    center: tuple[float, float]
    axes: tuple[float, float]  # semi-axes a (along yaw), b
    yaw: float = 0.0  # degrees

    dim = 2
    kind = "ellipse"

    @cached_property
    def rotation(self) -> Array:
        return rotation_2d(np.radians(self.yaw))

    def to_local(self, points: Array) -> Array:
        return (np.asarray(points, float)[:, :2] - np.asarray(self.center, float)) @ self.rotation

    def to_world(self, local: Array) -> Array:
        return np.asarray(local, float) @ self.rotation.T + np.asarray(self.center, float)

    def signed_distance(self, points: Array) -> Array:
        return ellipsoid_signed_distance(self.to_local(points), np.asarray(self.axes, float))

    def aabb(self) -> tuple[Array, Array]:
        a, b = self.axes
        t = np.radians(self.yaw)
        ex = np.hypot(a * np.cos(t), b * np.sin(t))
        ey = np.hypot(a * np.sin(t), b * np.cos(t))
        c = np.asarray(self.center, float)
        return c - [ex, ey], c + [ex, ey]

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        a, b = self.axes
        rot = rotation_z(np.radians(self.yaw))
        return fcl.Ellipsoid(a, b, max(a, b)), fcl.Transform(rot, np.array([*self.center, 0.0]))

    def _scaled_span(self, a: Array, b: Array, scale: float) -> tuple[float, float] | None:
        """Parameter interval of a -> b inside the ellipse with both axes times `scale`."""
        la, lb = self.to_local(np.stack([a[:2], b[:2]]))
        ea, eb = self.axes[0] * scale, self.axes[1] * scale
        fx, fy = la[0] / ea, la[1] / eb
        dx, dy = (lb[0] - la[0]) / ea, (lb[1] - la[1]) / eb
        aa = dx * dx + dy * dy
        bb = fx * dx + fy * dy
        cc = fx * fx + fy * fy - 1.0
        if aa <= 0.0:
            return (0.0, 1.0) if cc <= 0.0 else None
        disc = bb * bb - aa * cc
        if disc < 0.0:
            return None
        r = math.sqrt(disc)
        t0, t1 = (-bb - r) / aa, (-bb + r) / aa
        t0, t1 = max(t0, 0.0), min(t1, 1.0)
        return (t0, t1) if t0 <= t1 else None

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """First t in [0, 1] where a -> b comes within `margin` of the ellipse.

        Exact for margin 0 (a quadratic in the ellipse's frame). With a margin
        the grown ellipse is no ellipse: `grown_entry` finds its boundary's
        crossings with the line.
        """
        if margin <= 0.0:
            span = self._scaled_span(a, b, 1.0)
            return None if span is None else span[0]
        return self.grown_entry(a, b, margin)

    def grown_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b comes within `margin` (> 0) of the ellipse.

        The grown boundary is parametrised by its outward normal u (the point
        with normal u is the ellipse's A^2 u / |A u| plus margin * u). The
        signed height of that point above the line a b falls monotonically
        while u turns from the line's left normal, through the direction
        facing a, to its right normal; its root on that half turn is where
        the line enters (the other half turn gives the exit). Each root is
        bracketed, so a bracketing secant (Illinois) finds it to rounding
        in about ten steps of plain float arithmetic, where sampling the
        signed distance cost milliseconds.
        """
        ea, eb = float(self.axes[0]), float(self.axes[1])
        ct, st = float(self.rotation[0, 0]), float(self.rotation[1, 0])
        cx, cy = float(self.center[0]), float(self.center[1])
        ax, ay = float(a[0]) - cx, float(a[1]) - cy
        bx, by = float(b[0]) - cx, float(b[1]) - cy
        lax, lay = ax * ct + ay * st, -ax * st + ay * ct  # a and b in the ellipse frame
        dx, dy = (bx * ct + by * st) - lax, (-bx * st + by * ct) - lay
        length = math.hypot(dx, dy)
        if length < 1e-15:
            return 0.0 if self.distance(np.asarray(a, float)[:2]) <= margin else None
        ex, ey = dx / length, dy / length  # along the segment
        px, py = -ey, ex  # its left normal
        tol = 1e-13 * (max(ea, eb) + margin + math.hypot(lax, lay))

        def point(psi: float) -> tuple[float, float, float]:
            """Height above the line, and the point, of the boundary with normal cos(psi) p - sin(psi) e."""
            c, s = math.cos(psi), math.sin(psi)
            ux, uy = c * px - s * ex, c * py - s * ey
            w = math.hypot(ea * ux, eb * uy)
            x, y = (ea * ea / w + margin) * ux, (eb * eb / w + margin) * uy
            return (x - lax) * px + (y - lay) * py, x, y

        h_left, h_right = point(0.0)[0], point(math.pi)[0]
        if h_left < 0.0 or h_right > 0.0:
            return None  # the line passes beside the grown ellipse

        def crossing(lo: float, f_lo: float, hi: float, f_hi: float) -> float:
            """t along a -> b where the boundary meets the line, between normals lo (above) and hi (below)."""
            x = y = 0.0
            last = 0
            for _ in range(100):
                mid = 0.5 * (lo + hi) if f_lo == f_hi else (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
                h, x, y = point(mid)
                if abs(h) <= tol or abs(hi - lo) < 1e-15:
                    break
                if h > 0.0:
                    lo, f_lo = mid, h
                    if last > 0:
                        f_hi *= 0.5  # Illinois: the other end has stayed twice, pull it in
                    last = 1
                else:
                    hi, f_hi = mid, h
                    if last < 0:
                        f_lo *= 0.5
                    last = -1
            return ((x - lax) * ex + (y - lay) * ey) / length

        t_in = crossing(0.0, h_left, math.pi, h_right)  # normals facing a: the entry
        if t_in > 1.0:
            return None
        if t_in >= 0.0:
            return t_in
        t_out = crossing(2.0 * math.pi, h_left, math.pi, h_right)  # normals facing b: the exit
        return 0.0 if t_out >= 0.0 else None  # a inside, or the ellipse lies behind a

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "axes": list(self.axes), "yaw": self.yaw}


# ---------------------------------------------------------------- 3D shapes


class _Extruded3D(_Base):
    """A convex footprint between two heights (box, prism)."""

    dim = 3

    @property
    def footprint(self) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def signed_distance(self, points: Array) -> Array:
        p = np.asarray(points, float)
        d_xy = polygon_signed_distance(p[:, :2], self.footprint)
        return extrusion_signed_distance(d_xy, slab_signed_distance(p[:, 2], self.z_range[0], self.z_range[1]))

    def aabb(self) -> tuple[Array, Array]:
        f = self.footprint
        zlo, zhi = self.z_range
        return np.array([*f.min(axis=0), zlo]), np.array([*f.max(axis=0), zhi])

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        zlo, zhi = self.z_range
        return _convex_prism(self.footprint, zlo, zhi), fcl.Transform()

    @cached_property
    def _half_planes3(self) -> tuple[tuple[float, float, float], ...]:
        """(nx, ny, h) per footprint edge: outward unit normal, n . x <= h inside."""
        v = self.footprint
        out = []
        for i in range(len(v)):
            x0, y0 = float(v[i, 0]), float(v[i, 1])
            x1, y1 = float(v[(i + 1) % len(v), 0]), float(v[(i + 1) % len(v), 1])
            ex, ey = x1 - x0, y1 - y0
            n = math.hypot(ex, ey)
            nx, ny = ey / n, -ex / n
            out.append((nx, ny, nx * x0 + ny * y0))
        return tuple(out)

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
        span = _clip_interval((h + margin - (nx * ax + ny * ay + nz * az), nx * dx + ny * dy + nz * dz)
                              for nx, ny, nz, h in planes)
        if span is None:
            return None
        t0 = span[0]
        if margin <= 0.0 or self._distance_at(ax + t0 * dx, ay + t0 * dy, az + t0 * dz) <= margin * (1 + 1e-9) + 1e-12:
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
class Box(_Extruded3D):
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

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        rot = rotation_z(np.radians(self.yaw))
        return fcl.Box(*self.size), fcl.Transform(rot, np.asarray(self.center, float))

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}


@dataclass(frozen=True)
class Prism(_Extruded3D):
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
class Sphere(_Base):
    center: tuple[float, float, float]
    radius: float

    dim = 3
    kind = "sphere"

    def signed_distance(self, points: Array) -> Array:
        return np.linalg.norm(np.asarray(points, float) - np.asarray(self.center, float), axis=1) - self.radius

    def aabb(self) -> tuple[Array, Array]:
        c = np.asarray(self.center, float)
        return c - self.radius, c + self.radius

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        return fcl.Sphere(self.radius), fcl.Transform(np.asarray(self.center, float))

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b comes within `margin` of the sphere."""
        return _ball_entry(a, b, self.center, self.radius + margin)

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "radius": self.radius}


@dataclass(frozen=True)
class Ellipsoid(_Base):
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

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        return fcl.Ellipsoid(*self.axes), fcl.Transform(self.rotation, np.asarray(self.center, float))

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
        breaks = [0.0, 1.0] + _quadratic_roots(qa, qb, qc)
        span = _interval_from_breaks(lambda t: float(np.sum((la + t * d) ** 2)) <= 1.0 + 1e-9, breaks)
        if span is None:
            return None
        if margin <= 0.0:
            return span[0]
        from .collision import entry_parameter

        return entry_parameter(self, a, b, margin, span[0], span[1])

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "axes": list(self.axes), "yaw": self.yaw}


@dataclass(frozen=True)
class Cylinder(_Base):
    base: tuple[float, float, float]
    radius: float
    height: float

    dim = 3
    kind = "cylinder"

    @property
    def z_range(self) -> tuple[float, float]:
        return self.base[2], self.base[2] + self.height

    def signed_distance(self, points: Array) -> Array:
        p = np.asarray(points, float)
        d_xy = np.linalg.norm(p[:, :2] - np.asarray(self.base[:2], float), axis=1) - self.radius
        return extrusion_signed_distance(d_xy, slab_signed_distance(p[:, 2], *self.z_range))

    def aabb(self) -> tuple[Array, Array]:
        x, y, z = self.base
        r = self.radius
        return np.array([x - r, y - r, z]), np.array([x + r, y + r, z + self.height])

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        x, y, z = self.base
        return fcl.Cylinder(self.radius, self.height), fcl.Transform(np.array([x, y, z + self.height / 2]))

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
        breaks += _quadratic_roots(dx * dx + dy * dy, 2.0 * (fx * dx + fy * dy), fx * fx + fy * fy - rr * rr)
        if abs(dz) > 1e-300:
            breaks += [(zlo - fz) / dz, (zhi - fz) / dz]

        def inside(t: float) -> bool:
            x, y, z = fx + t * dx, fy + t * dy, fz + t * dz
            return x * x + y * y <= (rr + tol) ** 2 and zlo - tol <= z <= zhi + tol

        span = _interval_from_breaks(inside, breaks)
        if span is None:
            return None
        return _refine_entry(self, a, b, margin, span[0], span[1])

    def to_dict(self) -> dict:
        return {"type": self.kind, "base": list(self.base), "radius": self.radius, "height": self.height}


@dataclass(frozen=True)
class Cone(_Base):
    base: tuple[float, float, float]
    radius: float
    height: float

    dim = 3
    kind = "cone"

    @cached_property
    def meridian(self) -> Array:
        """The cone's cut by a half-plane through its axis, in (r, z - base_z), CCW."""
        return np.array([[0.0, 0.0], [self.radius, 0.0], [0.0, self.height]])

    @property
    def z_range(self) -> tuple[float, float]:
        return self.base[2], self.base[2] + self.height

    def radius_at(self, z: float) -> float:
        """Radius of the horizontal cut at height z (0 outside the cone's heights)."""
        frac = (z - self.base[2]) / self.height
        return float(self.radius * (1.0 - frac)) if 0.0 <= frac <= 1.0 else 0.0

    def signed_distance(self, points: Array) -> Array:
        # Exact outside; inside, the depth also counts the axis edge, so it is
        # too shallow but keeps the right sign.
        rz = revolve_coordinates(np.asarray(points, float), np.asarray(self.base[:2], float), self.base[2])
        return polygon_signed_distance(rz, self.meridian)

    def aabb(self) -> tuple[Array, Array]:
        x, y, z = self.base
        r = self.radius
        return np.array([x - r, y - r, z]), np.array([x + r, y + r, z + self.height])

    def fcl_geometry(self) -> tuple[fcl.CollisionGeometry, fcl.Transform]:
        # fcl's cone is centred on its axis with the apex at +height/2.
        x, y, z = self.base
        return fcl.Cone(self.radius, self.height), fcl.Transform(np.array([x, y, z + self.height / 2]))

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
        breaks += _quadratic_roots(dx * dx + dy * dy - k * k * dz * dz,
                                   2.0 * (fx * dx + fy * dy + k * k * w0 * dz),
                                   fx * fx + fy * fy - k * k * w0 * w0)
        if abs(dz) > 1e-300:
            breaks += [w0 / dz, (-margin - fz) / dz]

        def inside(t: float) -> bool:
            x, y, z = fx + t * dx, fy + t * dy, fz + t * dz
            w = w0 - dz * t
            return w >= -tol and z >= -margin - tol and math.sqrt(x * x + y * y) <= k * max(w, 0.0) + tol

        span = _interval_from_breaks(inside, breaks)
        if span is None:
            return None
        return _refine_entry(self, a, b, margin, span[0], span[1])

    def to_dict(self) -> dict:
        return {"type": self.kind, "base": list(self.base), "radius": self.radius, "height": self.height}


Obstacle2D = Union[Rectangle, Polygon, Circle, Ellipse]
Obstacle3D = Union[Box, Prism, Sphere, Ellipsoid, Cylinder, Cone]
Obstacle = Union[Obstacle2D, Obstacle3D]

SHAPES_2D = {cls.kind: cls for cls in (Rectangle, Polygon, Circle, Ellipse)}
SHAPES_3D = {cls.kind: cls for cls in (Box, Prism, Sphere, Ellipsoid, Cylinder, Cone)}
