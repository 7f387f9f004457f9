"""Pictures of a scene and a plan, like the paper's Fig. 8/9 (matplotlib, Agg backend).

Only the CLI imports this module; algorithm code never does. One function per
dimension (`plot_2d`; 3D views are added beside it), `plot_scene` dispatches.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Ellipse as EllipsePatch  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from planner.result import PlanResult  # noqa: E402
from planner.scene import Scene  # noqa: E402
from planner.shapes import Circle, Ellipse  # noqa: E402


def _outline_2d(obstacle, grow: float = 0.0, n: int = 96) -> np.ndarray:
    """Boundary points of the obstacle grown by `grow` (offset along outward normals)."""
    if isinstance(obstacle, Circle):
        ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
        return np.asarray(obstacle.center) + (obstacle.radius + grow) * np.column_stack(
            [np.cos(ang), np.sin(ang)]
        )
    if isinstance(obstacle, Ellipse):
        a, b = obstacle.axes
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        local = np.column_stack([a * np.cos(t), b * np.sin(t)])
        normal = np.column_stack([b * np.cos(t), a * np.sin(t)])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        return obstacle.to_world(local + grow * normal)
    v = obstacle.vertices
    if grow <= 0:
        return v
    pts = []
    for i in range(len(v)):
        p, q, r = v[i - 1], v[i], v[(i + 1) % len(v)]
        a0 = np.arctan2(-(q - p)[0], (q - p)[1])
        a1 = np.arctan2(-(r - q)[0], (r - q)[1])
        if a1 < a0:
            a1 += 2 * np.pi
        for ang in np.linspace(a0, a1, 8):
            pts.append(q + grow * np.array([np.cos(ang), np.sin(ang)]))
    return np.array(pts)


def plot_2d(scene: Scene, result: PlanResult | None, ax) -> None:
    """Obstacles, obstacles grown by the clearance, sub-goals and the path on `ax`."""
    c = scene.vehicle.clearance
    for obstacle in scene.obstacles:
        if c > 0:
            ax.add_patch(
                PolygonPatch(_outline_2d(obstacle, c), closed=True, fill=False, ec="0.55", ls="--", lw=0.7)
            )
        if isinstance(obstacle, Ellipse):
            ax.add_patch(
                EllipsePatch(
                    obstacle.center,
                    2 * obstacle.axes[0],
                    2 * obstacle.axes[1],
                    angle=obstacle.yaw,
                    fc="0.75",
                    ec="0.3",
                    lw=0.8,
                )
            )
        else:
            ax.add_patch(PolygonPatch(_outline_2d(obstacle), closed=True, fc="0.75", ec="0.3", lw=0.8))
    lo, hi = scene.bounds.lo, scene.bounds.hi
    ax.plot([lo[0], hi[0], hi[0], lo[0], lo[0]], [lo[1], lo[1], hi[1], hi[1], lo[1]], color="k", lw=0.8)
    if result is not None and result.path:
        p = np.asarray(result.path)
        ax.plot(p[:, 0], p[:, 1], color="tab:red", lw=1.6, label=f"{result.planner}: {result.length:.2f}")
        if result.subgoals:
            s = np.asarray(result.subgoals)
            ax.plot(s[:, 0], s[:, 1], "o", ms=2.5, color="tab:blue", label="sub-goals")
        ax.legend(loc="upper left", fontsize=8)
    ax.plot(*scene.start[:2], "s", color="tab:green", ms=6)
    ax.plot(*scene.goal[:2], "*", color="tab:orange", ms=10)
    ax.set_aspect("equal")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])


def plot_scene(scene: Scene, result: PlanResult | None, out: str | Path, title: str | None = None) -> Path:
    """Write a PNG of the scene and the plan; returns the path written."""
    if scene.dim == 3:
        from planner.viz.plot3d import plot_scene_3d

        return plot_scene_3d(scene, result, out, title)
    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    plot_2d(scene, result, ax)
    status = "" if result is None else f" [{result.status.value}]"
    ax.set_title((title or scene.name or "scene") + status, fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
