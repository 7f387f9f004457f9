"""How close a flown track came to the fence: the figure a flight is judged by.

Distances are horizontal, in metres, signed: positive outside an exclusion
zone, negative inside it. An inclusion zone counts the track points outside
it and its closest approach to its own boundary from inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from companion.geo.fence_world import FenceWorld


@dataclass(frozen=True)
class ZoneApproach:
    """The track's closest approach to one zone."""

    index: int  # in FenceWorld.zones
    kind: str  # "polygon" or "circle"
    inclusion: bool
    closest_m: float  # signed: < 0 is inside an exclusion zone or outside an inclusion zone
    where_enu: tuple[float, float]  # the track point of the closest approach


@dataclass(frozen=True)
class TrackClearance:
    zones: tuple[ZoneApproach, ...]
    outside_inclusion: int  # track points outside an inclusion zone

    @property
    def least_exclusion_m(self) -> float:
        """The closest approach to any exclusion zone (inf without one)."""
        return min((z.closest_m for z in self.zones if not z.inclusion), default=float("inf"))

    def describe(self) -> str:
        parts = [
            f"zone {z.index} ({z.kind}{', inclusion' if z.inclusion else ''}): {z.closest_m:.1f} m"
            for z in self.zones
        ]
        return "; ".join(parts) + f"; {self.outside_inclusion} points outside the inclusion fence"


def polygon_signed_distances(vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance of every point to the polygon's boundary, negative inside (vectorised over points and edges)."""
    v = np.asarray(vertices, dtype=float)
    p = np.asarray(points, dtype=float)[:, None, :2]
    a, b = v, np.roll(v, -1, axis=0)
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    dist = np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=1)
    x, y = p[:, 0, 0:1], p[:, 0, 1:2]
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_at = a[:, 0] + (y - a[:, 1]) * ab[:, 0] / ab[:, 1]
    inside = (crosses & (x < x_at)).sum(axis=1) % 2 == 1
    return np.where(inside, -dist, dist)


def zone_distances(world: FenceWorld, points_enu: np.ndarray) -> np.ndarray:
    """Zones x points: each point's signed distance to each zone's boundary, < 0 on the wrong side
    (inside an exclusion zone, outside an inclusion zone)."""
    pts = np.asarray(points_enu, dtype=float).reshape(-1, np.shape(points_enu)[-1])[:, :2]
    out = np.empty((len(world.zones), len(pts)))
    for i, zone in enumerate(world.zones):
        if zone.kind == "circle":
            (cx, cy), radius = zone.circle
            d = np.hypot(pts[:, 0] - cx, pts[:, 1] - cy) - radius
        else:
            d = polygon_signed_distances(np.asarray(zone.vertices_m), pts)
        out[i] = -d if zone.inclusion else d  # an inclusion zone: the distance to its boundary from inside
    return out


def track_clearance(world: FenceWorld, track_enu: np.ndarray) -> TrackClearance:
    """Closest approach of `track_enu` (N x 2 or N x 3, east/north metres) to every zone of `world`."""
    pts = np.asarray(track_enu, dtype=float)[:, :2]
    zones: list[ZoneApproach] = []
    outside = 0
    if not len(pts):
        return TrackClearance((), 0)
    for i, (zone, d) in enumerate(zip(world.zones, zone_distances(world, pts))):
        if zone.inclusion:
            outside += int((d < 0).sum())
        k = int(np.argmin(d))
        zones.append(
            ZoneApproach(i, zone.kind, zone.inclusion, float(d[k]), (float(pts[k, 0]), float(pts[k, 1])))
        )
    return TrackClearance(tuple(zones), outside)


def sampled(points: np.ndarray, spacing_m: float = 2.0) -> np.ndarray:
    """The polyline `points` as points at most `spacing_m` apart (ends included)."""
    out = [points[:1]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.vstack(out)


def _point_to_segments(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points p to segments a-b, broadcast over the leading axes (last axis: x, y)."""
    ab = b - a
    t = np.clip(((p - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return (a[..., 0] - o[..., 0]) * (b[..., 1] - o[..., 1]) - (a[..., 1] - o[..., 1]) * (
        b[..., 0] - o[..., 0]
    )


def segments_break(world: FenceWorld, starts: np.ndarray, ends: np.ndarray, clearance_m: float) -> np.ndarray:
    """Zones x segments: whether the straight flight starts[k] -> ends[k] enters a zone or comes within
    `clearance_m` of it (leaves an inclusion zone or comes within it of its edge); vectorised over both."""
    p = np.asarray(starts, dtype=float)[:, :2]
    q = np.asarray(ends, dtype=float)[:, :2]
    out = np.zeros((len(world.zones), len(p)), dtype=bool)
    if not len(p):
        return out
    for i, zone in enumerate(world.zones):
        if zone.kind == "circle":
            (cx, cy), radius = zone.circle
            if zone.inclusion:  # a disc holds a segment when it holds both ends
                far = np.maximum(np.hypot(*(p - (cx, cy)).T), np.hypot(*(q - (cx, cy)).T))
                out[i] = far > radius - clearance_m
            else:
                out[i] = _point_to_segments(np.array([cx, cy]), p, q) < radius + clearance_m
            continue
        v = np.asarray(zone.vertices_m, dtype=float)
        a, b = v[:, None, :], np.roll(v, -1, axis=0)[:, None, :]  # edges x 1 x 2
        pp, qq = p[None], q[None]  # 1 x segments x 2
        crossing = (_cross(a, b, pp) * _cross(a, b, qq) < 0) & (_cross(pp, qq, a) * _cross(pp, qq, b) < 0)
        near = np.minimum.reduce(
            [
                _point_to_segments(pp, a, b),
                _point_to_segments(qq, a, b),
                _point_to_segments(a, pp, qq),
                _point_to_segments(b, pp, qq),
            ]
        )
        edge_near = (near < clearance_m).any(axis=0) | crossing.any(axis=0)
        inside_p = polygon_signed_distances(v, p) < 0
        inside_q = polygon_signed_distances(v, q) < 0
        if zone.inclusion:
            out[i] = edge_near | ~inside_p | ~inside_q
        else:
            out[i] = edge_near | inside_p | inside_q
    return out
