"""Figures for docs/results.md: the paper's Fig. 8-11 comparisons and the scaling plot.

Our path solid, the baseline's dotted, obstacles drawn by `planner.viz.plot`
(2D) or as `planner.viz.plot3d` outlines in a top and a side view (3D), as the
paper shows Fig. 10 and 11. Only the results writer imports this module.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from planner.bench.scaling import ScalingFit  # noqa: E402
from planner.result import PlanResult  # noqa: E402
from planner.scene import Scene  # noqa: E402
from planner.viz.plot import plot_2d  # noqa: E402

_OURS: dict[str, Any] = dict(color="tab:red", lw=1.8, ls="-")
_BASE: dict[str, Any] = dict(color="k", lw=1.5, ls=":")


def _label(result: PlanResult) -> str:
    if result.ok:
        return f"{result.planner}: {result.length:.1f}"
    return f"{result.planner}: {result.status.value}"


def _drawn_path(result: PlanResult) -> np.ndarray:
    """The path, or for a failure the partial/rejected one the method left in `extra`."""
    pts = result.path or result.extra.get("rejected_path") or result.extra.get("partial_path") or ()
    return np.asarray(pts, float).reshape(-1, len(pts[0]) if len(pts) else 2)


def comparison_figure(scene: Scene, ours: PlanResult, baseline: PlanResult, out: Path, title: str) -> Path:
    """PNG of one paper comparison: `ours` solid, `baseline` dotted."""
    if scene.dim == 2:
        fig, ax = plt.subplots(figsize=(6.5, 6.5), dpi=110)
        plot_2d(scene, None, ax)
        for result, style in ((baseline, _BASE), (ours, _OURS)):
            p = _drawn_path(result)
            if len(p):
                ax.plot(p[:, 0], p[:, 1], label=_label(result), **style)
        ax.legend(loc="upper left", fontsize=8)
        ax.set_title(title, fontsize=10)
    else:
        from planner.viz.plot3d import side_outline, top_outline

        fig, (top, side) = plt.subplots(
            1, 2, figsize=(13, 5.5), dpi=110, gridspec_kw={"width_ratios": [1, 1.4]}
        )
        lo, hi = scene.bounds.lo, scene.bounds.hi
        for o in scene.obstacles:
            ring = top_outline(o)
            top.fill(ring[:, 0], ring[:, 1], facecolor="0.75", edgecolor="0.35", alpha=0.6, lw=0.6)
            s = side_outline(o, 0)
            side.fill(s[:, 0], s[:, 1], facecolor="0.75", edgecolor="0.35", alpha=0.4, lw=0.6)
        for result, style in ((baseline, _BASE), (ours, _OURS)):
            p = _drawn_path(result)
            if len(p):
                top.plot(p[:, 0], p[:, 1], label=_label(result), **style)
                side.plot(p[:, 0], p[:, 2], **style)
        for ax, (a, b) in ((top, (0, 1)), (side, (0, 2))):
            ax.plot(scene.start[a], scene.start[b], "s", color="tab:green", ms=6)
            ax.plot(scene.goal[a], scene.goal[b], "*", color="tab:orange", ms=10)
            ax.set_xlim(lo[a], hi[a])
            ax.set_ylim(lo[b], hi[b])
        top.set_aspect("equal")
        top.set_title("top view (x, y)", fontsize=9)
        side.set_title("side view (x, z)", fontsize=9)
        top.legend(loc="upper left", fontsize=8)
        fig.suptitle(title, fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def scaling_figure(fits: Sequence[ScalingFit], out: Path) -> Path:
    """Log-log planning time against obstacle count, one panel per dimension, with the fits."""
    dims = sorted({f.family[5:7] for f in fits})
    fig, axes = plt.subplots(1, len(dims), figsize=(6.2 * len(dims), 4.8), dpi=110, squeeze=False)
    markers = {"subgoal": "o", "astar": "s"}
    for ax, dim in zip(axes[0], dims):
        for f in (f for f in fits if f.family[5:7] == dim):
            ok = [p for p in f.points if p.status == "ok"]
            if not ok:
                continue
            n = np.array([p.obstacles for p in ok], float)
            t = np.array([p.time_ms for p in ok])
            label = f"{f.family[8:]} {f.method}" + ("" if f.exponent is None else f" (k = {f.exponent:.2f})")
            line = ax.plot(n, t, marker=markers.get(f.method, "^"), ls="none", label=label)[0]
            if f.exponent is not None and f.coefficient_ms is not None:
                grid = np.geomspace(n.min(), n.max(), 20)
                ax.plot(grid, f.coefficient_ms * grid**f.exponent, color=line.get_color(), lw=0.9)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("obstacles n")
        ax.set_ylabel("median planning time (ms)")
        ax.set_title(f"{dim.upper()} scaling families: time ~ n^k", fontsize=10)
        ax.grid(True, which="both", lw=0.3)
        ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out
