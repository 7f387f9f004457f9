"""3D pictures: a top view and a side view (as the paper's Fig. 10/11) and a perspective view.

Only `planner.viz.plot` imports this module; algorithm code never does.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planner.result import PlanResult  # noqa: E402
from planner.scene import Scene  # noqa: E402
from planner.shapes import Box, Cone, Ellipsoid, Prism, Sphere  # noqa: E402

_FACE: dict[str, Any] = dict(facecolor="0.75", edgecolor="0.35", alpha=0.6, linewidth=0.6)


def _ring(n: int = 48) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n)
    return np.column_stack([np.cos(t), np.sin(t)])


def top_outline(o) -> np.ndarray:
    if isinstance(o, (Box, Prism)):
        return np.vstack([o.footprint, o.footprint[:1]])
    if isinstance(o, Sphere):
        return np.asarray(o.center[:2]) + o.radius * _ring()
    if isinstance(o, Ellipsoid):
        local = np.column_stack([_ring() * o.axes[:2], np.zeros(48)])
        return o.to_world(local)[:, :2]
    return np.asarray(o.base[:2]) + o.radius * _ring()


def side_outline(o, axis: int) -> np.ndarray:
    """Outline in the (axis, z) plane."""
    lo, hi = o.aabb()
    if isinstance(o, Sphere):
        c = np.asarray(o.center)
        return np.array([c[axis], c[2]]) + o.radius * _ring()
    if isinstance(o, Ellipsoid):
        c = np.asarray(o.center)
        half = 0.5 * (hi[axis] - lo[axis])
        return np.array([c[axis], c[2]]) + _ring() * [half, o.axes[2]]
    if isinstance(o, Cone):
        b = o.base
        return np.array(
            [
                [b[axis] - o.radius, b[2]],
                [b[axis] + o.radius, b[2]],
                [b[axis], b[2] + o.height],
                [b[axis] - o.radius, b[2]],
            ]
        )
    return np.array(
        [[lo[axis], lo[2]], [hi[axis], lo[2]], [hi[axis], hi[2]], [lo[axis], hi[2]], [lo[axis], lo[2]]]
    )


def _draw_3d(ax, o) -> None:
    if isinstance(o, (Box, Prism)):
        f = o.footprint
        zlo, zhi = o.z_range
        for z in (zlo, zhi):
            ring = np.vstack([f, f[:1]])
            ax.plot(ring[:, 0], ring[:, 1], z, color="0.4", linewidth=0.6)
        for x, y in f:
            ax.plot([x, x], [y, y], [zlo, zhi], color="0.4", linewidth=0.6)
        return
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
    if isinstance(o, (Sphere, Ellipsoid)):
        axes = (o.radius,) * 3 if isinstance(o, Sphere) else o.axes
        local = np.stack(
            [axes[0] * np.cos(u) * np.sin(v), axes[1] * np.sin(u) * np.sin(v), axes[2] * np.cos(v)], -1
        )
        flat = local.reshape(-1, 3)
        world = o.to_world(flat) if isinstance(o, Ellipsoid) else flat + np.asarray(o.center)
        pts = np.asarray(world).reshape(local.shape)
        ax.plot_wireframe(pts[..., 0], pts[..., 1], pts[..., 2], color="0.5", linewidth=0.3)
        return
    h = np.linspace(0, 1, 8)
    t, hh = np.meshgrid(np.linspace(0, 2 * np.pi, 24), h)
    r = o.radius * (1 - hh) if isinstance(o, Cone) else o.radius * np.ones_like(hh)
    ax.plot_wireframe(
        o.base[0] + r * np.cos(t),
        o.base[1] + r * np.sin(t),
        o.base[2] + hh * o.height,
        color="0.5",
        linewidth=0.3,
    )


def plot_scene_3d(scene: Scene, result: PlanResult | None, out: str | Path, title: str | None = None) -> Path:
    """Write a PNG with top, side and perspective views of the scene and the plan."""
    fig = plt.figure(figsize=(15, 5), dpi=110)
    top = fig.add_subplot(1, 3, 1)
    side = fig.add_subplot(1, 3, 2)
    persp = fig.add_subplot(1, 3, 3, projection="3d")
    lo, hi = scene.bounds.lo, scene.bounds.hi
    for o in scene.obstacles:
        ring = top_outline(o)
        top.fill(ring[:, 0], ring[:, 1], **_FACE)
        s = side_outline(o, 0)
        side.fill(s[:, 0], s[:, 1], **_FACE)
        _draw_3d(persp, o)
    path = np.asarray(result.path) if result is not None and result.path else np.zeros((0, 3))
    corners = np.asarray(result.corners) if result is not None and result.corners else np.zeros((0, 3))
    styles: list[tuple[np.ndarray, dict[str, Any]]] = [
        (corners, dict(color="tab:orange", linestyle="--", linewidth=0.8)),
        (path, dict(color="tab:blue", linewidth=1.4)),
    ]
    for pts, style in styles:
        if len(pts):
            top.plot(pts[:, 0], pts[:, 1], **style)
            side.plot(pts[:, 0], pts[:, 2], **style)
            persp.plot(pts[:, 0], pts[:, 1], pts[:, 2], **style)
    for ax, (a, b) in ((top, (0, 1)), (side, (0, 2))):
        ax.plot(scene.start[a], scene.start[b], "go")
        ax.plot(scene.goal[a], scene.goal[b], "r*", markersize=10)
        ax.set_xlim(lo[a], hi[a])
        ax.set_ylim(lo[b], hi[b])
    top.set_aspect("equal")
    top.set_title("top view (x, y)", fontsize=9)
    side.set_title("side view (x, z)", fontsize=9)
    side.axhline(hi[2], color="0.3", linewidth=0.6, linestyle=":")
    persp.set_xlim(lo[0], hi[0])
    persp.set_ylim(lo[1], hi[1])
    persp.set_zlim(lo[2], hi[2])
    status = "" if result is None else f" [{result.status.value}, length {result.length:.2f}]"
    fig.suptitle((title or scene.name or "scene") + status, fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
