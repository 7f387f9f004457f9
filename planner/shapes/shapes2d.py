"""The 2D obstacles: rectangle and polygon (convex polygons), circle and ellipse.

>>> Circle(center=(0.0, 0.0), radius=1.0).signed_distance(np.array([[3.0, 4.0]]))
array([4.])
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.geometry.clip import clip_segment
from planner.geometry.entry import ball_entry
from planner.geometry.kernels import (
    ccw,
    edge_half_planes,
    ellipsoid_signed_distance,
    polygon_signed_distance,
    rotation_2d,
)
from planner.shapes.base import Array, Base

# ---------------------------------------------------------------- 2D shapes


class Polygonal2D(Base):
    dim = 2

    @property
    def vertices(self) -> Array:  # pragma: no cover - interface
        raise NotImplementedError

    def signed_distance(self, points: Array) -> Array:
        return polygon_signed_distance(np.asarray(points, float)[:, :2], self.vertices)

    def aabb(self) -> tuple[Array, Array]:
        v = self.vertices
        return v.min(axis=0), v.max(axis=0)

    @cached_property
    def _half_planes(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """(nx, ny, h, vx, vy) per edge: outward unit normal, n . x <= h inside, start vertex."""
        return edge_half_planes(self.vertices)

    def segment_entry(self, a: Array, b: Array, margin: float) -> float | None:
        """Exact first t in [0, 1] where a -> b enters the polygon grown by `margin`.

        Clip against the mitred offset (the edges pushed out by `margin`);
        where that entry lies in a corner's mitre, the true entry is on the
        corner's disc of radius `margin` (the Minkowski sum with a disc is
        the offset edges plus vertex circles).
        """
        ax, ay = float(a[0]), float(a[1])
        dx, dy = float(b[0]) - ax, float(b[1]) - ay
        span = clip_segment(
            (h + margin - (nx * ax + ny * ay), nx * dx + ny * dy) for nx, ny, h, _, _ in self._half_planes
        )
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
            t = ball_entry(a2, b2, (vx, vy), margin)
            if t is not None and t >= t0 - 1e-12 and (best is None or t < best):
                best = t
        return best


@dataclass(frozen=True)
class Rectangle(Polygonal2D):
    center: tuple[float, float]
    size: tuple[float, float]
    yaw: float = 0.0  # degrees

    kind = "rectangle"

    @cached_property
    def vertices(self) -> Array:
        w, h = self.size[0] / 2, self.size[1] / 2
        corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        return corners @ rotation_2d(np.radians(self.yaw)).T + np.asarray(self.center, float)

    def to_dict(self) -> dict:
        return {"type": self.kind, "center": list(self.center), "size": list(self.size), "yaw": self.yaw}


@dataclass(frozen=True)
class Polygon(Polygonal2D):
    points: tuple[tuple[float, float], ...]

    kind = "polygon"

    @cached_property
    def vertices(self) -> Array:
        return ccw(np.asarray(self.points, float))

    def to_dict(self) -> dict:
        return {"type": self.kind, "vertices": [list(p) for p in self.points]}


@dataclass(frozen=True)
class Circle(Base):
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
class Ellipse(Base):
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


Obstacle2D = Rectangle | Polygon | Circle | Ellipse

SHAPES_2D = {cls.kind: cls for cls in (Rectangle, Polygon, Circle, Ellipse)}
