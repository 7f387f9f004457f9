"""Planning time against obstacle count on the scaling families, and the fitted exponent.

The families are the ``scale2d-{disjoint,overlap}-N`` and
``scale3d-{disjoint,overlap}-N`` scenes (N = 10 ... 1000): the same
generator at growing N. For each family and method the median planning time
over `repeat` runs is taken per N, and ``time ~ c * n^k`` is fitted by least
squares on log time against log n over the points whose status is ``ok``,
so k says how the method grows (1: linear) independently of the machine.

No plotting here (`planner.bench.results_figures` draws the points and fits).
"""

from __future__ import annotations

import math
import re
import statistics
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.bench.progress import Progress
from planner.bench.timing import cold_plan
from planner.result import PlanResult
from planner.scene import Scene

_FAMILY = re.compile(r"^(scale[23]d-[a-z]+)-(\d+)$")
DEFAULT_METHODS = ("subgoal", "astar")


@dataclass(frozen=True)
class ScalingPoint:
    family: str
    method: str
    obstacles: int
    status: str
    time_ms: float  # median over the repeats
    length: float | None


@dataclass(frozen=True)
class ScalingFit:
    family: str
    method: str
    exponent: float | None  # k in time ~ c n^k; None with fewer than two ok points
    coefficient_ms: float | None  # c, in ms
    points: tuple[ScalingPoint, ...]


def family_paths(folder: Path) -> dict[str, list[tuple[int, Path]]]:
    """Scaling scenes in `folder` by family, each sorted by obstacle count."""
    out: dict[str, list[tuple[int, Path]]] = {}
    for path in sorted(Path(folder).glob("scale*.json")):
        m = _FAMILY.match(path.stem)
        if m:
            out.setdefault(m.group(1), []).append((int(m.group(2)), path))
    return {k: sorted(v) for k, v in sorted(out.items())}


def fit_power_law(ns: Sequence[float], times: Sequence[float]) -> tuple[float, float] | None:
    """(k, c) of the least-squares line log t = log c + k log n; None for fewer than two points."""
    pts = [(math.log(n), math.log(t)) for n, t in zip(ns, times) if n > 0 and t > 0]
    if len(pts) < 2:
        return None
    mx = sum(x for x, _ in pts) / len(pts)
    my = sum(y for _, y in pts) / len(pts)
    sxx = sum((x - mx) ** 2 for x, _ in pts)
    if sxx == 0:
        return None
    k = sum((x - mx) * (y - my) for x, y in pts) / sxx
    return k, math.exp(my - k * mx)


def measure(
    families: dict[str, list[tuple[int, Path]]],
    methods: Iterable[str] = DEFAULT_METHODS,
    repeat: int = 3,
    progress: Progress | None = None,
) -> list[ScalingFit]:
    """Median time of each method on each scene of each family, and the fit per (family, method).

    `progress` is advanced once per timed plan.
    """
    fits: list[ScalingFit] = []
    methods = list(methods)
    if progress is not None:
        progress.add(sum(len(members) for members in families.values()) * len(methods) * max(1, repeat))
    for family, members in families.items():
        scenes = [(n, p, Scene.load(p)) for n, p in members]
        for method in methods:
            points = []
            for n, path, scene in scenes:
                results: list[PlanResult] = []
                for _ in range(max(1, repeat)):
                    results.append(cold_plan(path, method))
                    if progress is not None:
                        progress.advance(f"{family}-{n} {method}")
                result, times = results[-1], [r.time_s * 1e3 for r in results]
                points.append(
                    ScalingPoint(
                        family,
                        method,
                        len(scene.obstacles),
                        result.status.value,
                        statistics.median(times),
                        result.length if result.ok else None,
                    )
                )
            ok = [p for p in points if p.status == "ok"]
            fit = fit_power_law([p.obstacles for p in ok], [p.time_ms for p in ok])
            fits.append(
                ScalingFit(family, method, fit[0] if fit else None, fit[1] if fit else None, tuple(points))
            )
    return fits


def format_scaling(fits: Sequence[ScalingFit]) -> str:
    """Markdown: one row per (family, method) with the times per N and the exponent."""
    counts = sorted({p.obstacles for f in fits for p in f.points})
    head = "| family | method | " + " | ".join(f"n={n} ms" for n in counts) + " | k (time ~ n^k) |"
    lines = [head, "|---|---|" + "---|" * len(counts) + "---|"]
    for f in fits:
        by_n = {p.obstacles: p for p in f.points}
        cells = []
        for n in counts:
            p = by_n.get(n)
            cells.append("" if p is None else (f"{p.time_ms:.2f}" if p.status == "ok" else f"{p.status}"))
        k = "-" if f.exponent is None else f"{f.exponent:.2f}"
        lines.append(f"| {f.family} | {f.method} | " + " | ".join(cells) + f" | {k} |")
    return "\n".join(lines)


def parse_scaling(markdown: str) -> list[ScalingFit]:
    """The fits back from a `format_scaling` table found in `markdown` (docs/results.md), refitted from its times.

    A published table can so be drawn again (`scaling_figure`) without
    measuring: the plot then shows exactly the figures the document gives.
    An empty cell is a count the family does not reach; a word is a status.
    """
    lines = [line.strip() for line in markdown.splitlines()]
    head = next((i for i, line in enumerate(lines) if line.startswith("| family | method | n=")), None)
    if head is None:
        return []
    counts = [int(cell.strip()[2:-3]) for cell in lines[head].strip("|").split("|")[2:-1]]
    fits = []
    for line in lines[head + 2 :]:
        if not line.startswith("|"):
            break
        family, method, *cells, _k = (cell.strip() for cell in line.strip("|").split("|"))
        points = tuple(_point(family, method, n, cell) for n, cell in zip(counts, cells) if cell)
        ok = [p for p in points if p.status == "ok"]
        fit = fit_power_law([p.obstacles for p in ok], [p.time_ms for p in ok])
        fits.append(ScalingFit(family, method, fit[0] if fit else None, fit[1] if fit else None, points))
    return fits


def _point(family: str, method: str, n: int, cell: str) -> ScalingPoint:
    """One table cell: a time in ms (status ok) or a failure status."""
    try:
        return ScalingPoint(family, method, n, "ok", float(cell), None)
    except ValueError:
        return ScalingPoint(family, method, n, cell, math.nan, None)
