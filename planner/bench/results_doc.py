"""`planner bench --paper`: regenerate docs/results.md, its figures and the scaling study.

One process plans the paper's four scenes with every method (each timed
`repeat` times, median kept, via `planner.bench.bench.run`), sets the rows beside
the figures the paper reports for its Sec. 5 pairings (Fig. 8 APF, Fig. 9
A*, Fig. 10 GA, Fig. 11 IFDS), checks the targets, measures the scaling
families, and writes the Markdown with the machine it ran on. The file is
this module's output; edit this module, not the file.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from planner.bench.bench import BenchRow, run
from planner.bench.large import cli_seconds, large_families
from planner.bench.progress import Progress
from planner.bench.scaling import DEFAULT_METHODS as SCALING_METHODS
from planner.bench.scaling import ScalingFit, family_paths, format_scaling, measure
from planner.bench.timing import DATA, REPO, shared_scenes
from planner.planning import methods as registered_methods
from planner.planning import plan
from planner.scene import Scene


@dataclass(frozen=True)
class PaperCase:
    """One of the paper's Sec. 5 comparisons and the figures it reports."""

    scene: str
    figure: str
    baseline: str
    length_ours: float
    length_baseline: float
    time_ours_s: float
    time_baseline_s: float


PAPER_CASES = (
    PaperCase("fig8-circles", "Fig. 8", "apf", 51, 53, 0.837, 0.682),
    PaperCase("fig9-rectangles", "Fig. 9", "astar", 131, 134, 1.476, 1.837),
    PaperCase("fig10-cuboids", "Fig. 10", "ga", 135, 157, 0.912, 100.0),
    PaperCase("fig11-hybrid", "Fig. 11", "ifds", 148, 151, 3.271, 6.854),
)
OURS = "subgoal"
DOCS = REPO / "docs"  # the repository's docs/ (an editable install)
# Speed targets from the issue: subgoal at least this many times faster.
SPEEDUP_TARGETS = {"astar": 30.0, "ga": 300.0}


def scene_path(stem: str) -> Path:
    """The shared scene when ../shared/scenes exists, else the bundled copy."""
    for folder in (shared_scenes(), DATA):
        p = folder / f"{stem}.json"
        if p.is_file():
            return p
    raise FileNotFoundError(f"{stem}.json is neither in {shared_scenes()} nor in {DATA}")


def methods_for(dim: int) -> list[str]:
    """Every registered method that plans in `dim`, ours first (visgraph only where installed)."""
    from planner.baselines.visgraph import available

    known = registered_methods()
    order = [OURS, "paper", "apf", "astar", "ga"] + (["visgraph"] if dim == 2 else ["ifds"])
    return [m for m in order if m in known and not (m == "visgraph" and not available())]


def machine() -> dict[str, str]:
    """CPU model, cores, Python and library versions of the machine the run is on."""
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass

    def version(dist: str) -> str:
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return "not installed"

    return {
        "CPU": cpu,
        "cores": str(os.cpu_count()),
        "OS": platform.platform(),
        "Python": sys.version.split()[0],
        "numpy": version("numpy"),
        "python-fcl": version("python-fcl"),
        "shapely": version("shapely"),
        "extremitypathfinder": version("extremitypathfinder"),
    }


def _f(x: float | None, spec: str) -> str:
    return "-" if x is None else format(x, spec)


def _row(rows: Sequence[BenchRow], scene: str, method: str) -> BenchRow | None:
    return next((r for r in rows if r.scene == scene and r.method == method), None)


def comparison_table(rows: Sequence[BenchRow]) -> tuple[str, list[str]]:
    """The paper's four pairings beside its figures, and the target checks as sentences."""
    lines = [
        "| scene | baseline | subgoal length | baseline length | paper lengths (ours / baseline) "
        "| subgoal ms | baseline ms | paper times s (ours / baseline) | baseline time / subgoal time |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    checks = []
    for case in PAPER_CASES:
        ours, base = _row(rows, case.scene, OURS), _row(rows, case.scene, case.baseline)
        if ours is None or base is None:
            continue
        speed = base.time_ms / ours.time_ms if ours.time_ms > 0 else None
        base_len = _f(base.length, ".2f") if base.status == "ok" else base.status
        lines.append(
            f"| {case.scene} ({case.figure}) | {case.baseline} | {_f(ours.length, '.2f')} | {base_len} "
            f"| {case.length_ours:g} / {case.length_baseline:g} | {ours.time_ms:.2f} | {base.time_ms:.2f} "
            f"| {case.time_ours_s:g} / {case.time_baseline_s:g} | {_f(speed, '.1f')} |"
        )
        if base.length is not None and ours.length is not None:
            verdict = "met" if ours.length <= base.length + 1e-9 else "MISSED"
            checks.append(
                f"{case.scene}: subgoal ({ours.length:.2f}) no longer than {case.baseline} "
                f"({base.length:.2f}): {verdict}"
            )
        else:
            checks.append(
                f"{case.scene}: {case.baseline} returned {base.status} ({base.reason or 'no reason'}), "
                f"so there is no length to compare; subgoal: {ours.status}"
            )
    for case in PAPER_CASES:
        ours = _row(rows, case.scene, OURS)
        for method, target in SPEEDUP_TARGETS.items():
            other = _row(rows, case.scene, method)
            if ours is None or other is None or ours.time_ms <= 0:
                continue
            ratio = other.time_ms / ours.time_ms
            verdict = "met" if ratio >= target else "MISSED"
            checks.append(
                f"{case.scene}: subgoal {ratio:.1f} times faster than {method} (target {target:g}): {verdict}"
            )
    return "\n".join(lines), checks


def all_methods_table(rows: Sequence[BenchRow]) -> str:
    lines = [
        "| scene | method | status | valid | length | length / optimum | median ms | time / subgoal's | note |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        ours = _row(rows, r.scene, OURS)
        rel = r.time_ms / ours.time_ms if ours and ours.time_ms > 0 else None
        note = r.reason.replace("|", "/")[:90]
        lines.append(
            f"| {r.scene} | {r.method} | {r.status} | {'yes' if r.valid else 'no'} | {_f(r.length, '.2f')} "
            f"| {_f(r.ratio, '.4f')} | {r.time_ms:.2f} | {_f(rel, '.1f')} | {note} |"
        )
    return "\n".join(lines)


def baseline_parameters() -> list[str]:
    """The defaults each baseline ran with, read from the functions themselves."""
    import inspect

    from planner.baselines.apf import plan_apf
    from planner.baselines.astar import plan_astar
    from planner.baselines.ga import plan_ga
    from planner.baselines.visgraph import plan_visgraph

    out = []
    for name, fn in (("apf", plan_apf), ("astar", plan_astar), ("ga", plan_ga), ("visgraph", plan_visgraph)):
        params = [
            f"{p.name}={p.default!r}"
            for p in inspect.signature(fn).parameters.values()
            if p.default is not inspect.Parameter.empty
        ]
        out.append(f"`{name}`: {', '.join(params)} (`{fn.__module__}`)")
    return out


def _figures(rows: Sequence[BenchRow], img: Path) -> list[tuple[str, str]]:
    """One comparison PNG per paper case (re-planned once, outside the timing)."""
    from planner.bench.results_figures import comparison_figure

    out = []
    for case in PAPER_CASES:
        scene = Scene.load(scene_path(case.scene))
        ours, base = plan(scene, OURS), plan(scene, case.baseline)
        title = f"{case.figure} setting ({case.scene}): {OURS} solid, {case.baseline} dotted"
        p = comparison_figure(scene, ours, base, img / f"{case.scene}.png", title)
        out.append((case.figure, p.name))
    return out


def write_results(
    out_dir: Path | None = None,
    repeat: int = 5,
    scaling_repeat: int = 3,
    scaling: bool = True,
    command: str = "planner bench --paper",
    progress: Progress | None = None,
) -> Path:
    """Run everything and write `out_dir`/results.md and `out_dir`/img/*.png; returns the Markdown path.

    `progress` (default: one on stderr, drawn only when it is a terminal) is
    advanced once per timed plan.
    """
    t0 = time.perf_counter()
    out_dir = DOCS if out_dir is None else Path(out_dir)
    img = out_dir / "img"
    rows: list[BenchRow] = []
    cases = [
        (scene_path(case.scene), methods_for(Scene.load(scene_path(case.scene)).dim)) for case in PAPER_CASES
    ]
    families = family_paths(shared_scenes()) if scaling and shared_scenes().is_dir() else {}
    large_dir = Path(tempfile.mkdtemp(prefix="geoplan-large-"))
    for family, members in large_families(families, large_dir).items():
        families[family] = sorted(families[family] + members)
    largest = [(family, members[-1][1]) for family, members in families.items() if members[-1][0] >= 10000]
    with progress or Progress(title="planner bench --paper") as bar:
        bar.expect(
            sum(len(methods) for _, methods in cases) * max(1, repeat)
            + sum(len(members) for members in families.values())
            * len(SCALING_METHODS)
            * max(1, scaling_repeat)
        )
        for path, methods in cases:
            rows.extend(run([path], methods, repeat, progress=bar))
        bar.note(f"paper scenes: {len(rows)} rows in {time.perf_counter() - t0:.0f} s")
        comparison, checks = comparison_table(rows)
        figures = _figures(rows, img)

        fits: list[ScalingFit] = []
        if families:
            fits = measure(families, SCALING_METHODS, repeat=scaling_repeat, progress=bar)
            from planner.bench.results_figures import scaling_figure

            scaling_figure(fits, img / "scaling.png")
        processes = [(path.stem, *cli_seconds(path, scaling_repeat)) for _, path in largest]
        shutil.rmtree(large_dir, ignore_errors=True)
        elapsed = time.perf_counter() - t0
        text = _markdown(
            rows, comparison, checks, figures, fits, repeat, scaling_repeat, command, elapsed, processes
        )
        out_dir.mkdir(parents=True, exist_ok=True)
        md = out_dir / "results.md"
        md.write_text(text)
        bar.note(f"wrote {md} in {elapsed:.0f} s")
    return md


def _markdown(
    rows, comparison, checks, figures, fits, repeat, scaling_repeat, command, elapsed, processes=()
) -> str:
    info = machine()
    scene_dir = shared_scenes() if shared_scenes().is_dir() else DATA
    parts = [
        "# Results: the paper's Sec. 5 comparisons, rerun",
        "",
        f"Generated by `{command}` (planner/bench/results_doc.py) in {elapsed:.0f} s; do not edit by hand.",
        f"Scenes from `{scene_dir.name}/` ({'the shared scenes' if scene_dir == shared_scenes() else 'bundled copies'}); "
        f"every method on every scene in one process, each timed {repeat} times from cold (scene loaded afresh, "
        "memoised geometry cleared) with the methods taking turns, median kept. "
        "Times are planning time alone (no scene parsing, no start-up, no final certification); "
        "grid methods include building their grid. `valid` is the collision world's check of the returned "
        "path with the scene's clearance; a path that fails it is reported as `invalid`, never kept.",
        "",
        "## Machine",
        "",
        "| | |",
        "|---|---|",
        *[f"| {k} | {v} |" for k, v in info.items()],
        "",
        "## The paper's pairings",
        "",
        "Our `subgoal` against the baseline the paper compares with on each setting, beside the paper's own "
        "figures (lengths in grid units, the paper's times in seconds on its machine, ours in milliseconds).",
        "",
        comparison,
        "",
        "Targets:",
        "",
        *[f"- {c}" for c in checks],
        "",
        "## Every method on every scene",
        "",
        "length / optimum uses `optimal-lengths.json`: the visibility-graph optimum in 2D, an upper bound "
        "from a fine grid search in 3D (so a 3D ratio can fall below 1). `visgraph` is extremitypathfinder's "
        "exact shortest path among circumscribed polygons of the grown obstacles (circles as 16-gons), "
        "a reference slightly above the true optimum.",
        "",
        all_methods_table(rows),
        "",
        "Baselines ran with their defaults:",
        "",
        *[f"- {p}" for p in baseline_parameters()],
        "",
        "## Figures",
        "",
        *[f"![{fig}](img/{name})" for fig, name in figures],
        "",
    ]
    if fits:
        parts += [
            "## Scaling",
            "",
            f"Median planning time ({scaling_repeat} runs) against obstacle count on the scaling families, "
            "with k fitted by least squares on log time against log n (`planner/bench/scaling.py`). "
            "The 2D families go on past the shared scenes' 1,000 obstacles to 3,000 and 10,000: the same "
            "obstacles at the same density in a larger square (`planner/bench/large.py`).",
            "",
            format_scaling(fits),
            "",
            "![scaling](img/scaling.png)",
            "",
        ]
    if processes:
        parts += [
            f"The whole `planner plan SCENE` process on 10,000 obstacles (median wall time of {scaling_repeat} "
            "runs: start-up, loading and validating the scene, planning, certifying, printing):",
            "",
            "| scene | `planner plan` s | exit status |",
            "|---|---|---|",
            *[f"| {name} | {seconds:.2f} | {code} |" for name, seconds, code in processes],
            "",
        ]
    return "\n".join(parts)
