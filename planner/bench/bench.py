"""Benchmark: methods x scenes -> rows (dataclasses) -> a Markdown table.

`run(scenes, methods, repeat)` plans every scene with every method and
returns one `BenchRow` per pair (each timed run cold: the scene loaded
afresh, `planner.memo` cleared); `format_table(rows)` prints them. Scene
discovery (`default_scene_paths`, `expand_paths`) and reference lengths
(`load_optimal_lengths`) are separate so other reports can reuse them.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.bench.progress import Progress
from planner.bench.timing import DATA, cold_plan, shared_scenes
from planner.collision import CollisionWorld
from planner.result import PlanResult
from planner.scene import Scene

DEFAULT_METHODS = ("paper", "subgoal")


@dataclass(frozen=True)
class BenchRow:
    scene: str
    dim: int
    obstacles: int
    method: str
    status: str
    length: float | None
    optimum: float | None
    ratio: float | None  # length / optimum
    time_ms: float  # median planning time over the repeats
    valid: bool  # the path passes the collision world's check with the clearance
    checks: int
    expansions: int
    reason: str = ""


def default_scene_paths() -> list[Path]:
    """Every scene in the shared scenes folder when present (`planner.bench.timing`), else the bundled ones."""
    shared = shared_scenes()
    folder = shared if shared.is_dir() else DATA
    return sorted(p for p in folder.glob("*.json") if p.name != "optimal-lengths.json")


def expand_paths(items: Iterable[str | Path]) -> list[Path]:
    """Files as given, folders as their *.json scenes."""
    out: list[Path] = []
    for item in items:
        p = Path(item)
        if p.is_dir():
            out.extend(sorted(q for q in p.glob("*.json") if q.name != "optimal-lengths.json"))
        else:
            out.append(p)
    return out


def load_optimal_lengths(scene_path: Path) -> dict:
    """optimal-lengths.json beside the scene's folder (or in it), else the bundled one."""
    for f in (
        scene_path.parent.parent / "optimal-lengths.json",
        scene_path.parent / "optimal-lengths.json",
        DATA / "optimal-lengths.json",
    ):
        if f.is_file():
            return json.loads(f.read_text())
    return {}


def run(
    scene_paths: Sequence[Path],
    methods: Sequence[str] = DEFAULT_METHODS,
    repeat: int = 3,
    dims: Sequence[int] | None = None,
    progress: Progress | None = None,
) -> list[BenchRow]:
    """Plan every scene with every method `repeat` times; one row per (scene, method).

    The repeats go round the methods in turn (method A, B, C, then A, B, C
    again), so a slow spell of a shared machine falls on every method alike
    and the time ratios between them stay fair. `progress` is advanced once
    per timed plan.
    """
    rows: list[BenchRow] = []
    optima_cache: dict[Path, dict] = {}
    scenes = [(path, Scene.load(path)) for path in scene_paths]
    scenes = [(path, scene) for path, scene in scenes if dims is None or scene.dim in dims]
    if progress is not None:
        progress.add(len(scenes) * max(1, repeat) * len(methods))
    for path, scene in scenes:
        name = path.stem
        folder = path.parent
        optima = optima_cache.setdefault(folder, load_optimal_lengths(path))
        optimum = optima.get(name, {}).get("length") if isinstance(optima.get(name), dict) else None
        world = CollisionWorld.from_scene(scene)
        times: dict[str, list[float]] = {m: [] for m in methods}
        results: dict[str, PlanResult] = {}
        for _ in range(max(1, repeat)):
            for method in methods:
                results[method] = cold_plan(path, method)
                times[method].append(results[method].time_s * 1e3)
                if progress is not None:
                    progress.advance(f"{name} {method}")
        for method in methods:
            result = results[method]
            ok = result.status.value == "ok"
            valid = (
                bool(result.path)
                and world.path_free(result.path)
                and tuple(result.path[0]) == tuple(scene.start)
                and tuple(result.path[-1]) == tuple(scene.goal)
            )
            length = result.length if ok else None
            rows.append(
                BenchRow(
                    scene=name,
                    dim=scene.dim,
                    obstacles=len(scene.obstacles),
                    method=method,
                    status=result.status.value,
                    length=length,
                    optimum=optimum,
                    ratio=(length / optimum) if (length is not None and optimum) else None,
                    time_ms=statistics.median(times[method]),
                    valid=valid,
                    checks=result.stats.collision_checks,
                    expansions=result.stats.expansions,
                    reason=result.reason,
                )
            )
    return rows


def _fmt(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def format_table(rows: Sequence[BenchRow]) -> str:
    """Rows as a Markdown table."""
    head = "| scene | dim | obstacles | method | status | length | optimum | length/opt | time ms | valid |"
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(
            f"| {r.scene} | {r.dim} | {r.obstacles} | {r.method} | {r.status} | {_fmt(r.length, '.3f')} "
            f"| {_fmt(r.optimum, '.3f')} | {_fmt(r.ratio, '.4f')} | {r.time_ms:.2f} "
            f"| {'yes' if r.valid else 'no'} |"
        )
    return "\n".join(lines)
