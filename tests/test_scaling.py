"""Scaling: scene families parsed from names, the power-law fit, a tiny measured family."""

from __future__ import annotations

import json

import numpy as np
import pytest

from planner.bench.scaling import family_paths, fit_power_law, format_scaling, measure


def test_fit_recovers_an_exact_power_law():
    ns = [10, 30, 100, 300, 1000]
    k, c = fit_power_law(ns, [0.5 * n**1.3 for n in ns])
    assert k == pytest.approx(1.3) and c == pytest.approx(0.5)
    assert fit_power_law([10], [1.0]) is None


def _write_scene(path, n):
    obstacles = [{"type": "circle", "center": [10 + 8 * i, 50], "radius": 2} for i in range(n)]
    path.write_text(
        json.dumps(
            {
                "format": 1,
                "dim": 2,
                "bounds": {"min": [0, 0], "max": [100, 100]},
                "start": [2, 50],
                "goal": [98, 50],
                "obstacles": obstacles,
            }
        )
    )


def test_families_are_grouped_and_measured(tmp_path):
    for n in (1, 3, 9):
        _write_scene(tmp_path / f"scale2d-line-{n}.json", n)
    (tmp_path / "fig8-circles.json").write_text("{}")  # not a scaling scene: ignored
    families = family_paths(tmp_path)
    assert list(families) == ["scale2d-line"] and [n for n, _ in families["scale2d-line"]] == [1, 3, 9]
    fits = measure(families, methods=["astar"], repeat=1)
    assert len(fits) == 1 and [p.obstacles for p in fits[0].points] == [1, 3, 9]
    assert all(p.status == "ok" for p in fits[0].points) and fits[0].exponent is not None
    table = format_scaling(fits)
    assert "scale2d-line | astar" in table and "n=9 ms" in table


def test_large_scenes_continue_a_family_at_its_density(tmp_path):
    from planner.bench.large import large_families
    from planner.scene import Scene

    base = tmp_path / "scale2d-disjoint-1000.json"
    template = [{"type": "circle", "center": [5, 5], "radius": 0.5}]
    base.write_text(json.dumps({"obstacles": template}))
    large = large_families({"scale2d-disjoint": [(1000, base)]}, tmp_path / "large", counts=(40,))
    [(n, path)] = large["scale2d-disjoint"]
    scene = Scene.load(path)
    assert n == 40 and len(scene.obstacles) == 40 and scene.bounds.max == (20.0, 20.0)
    centers = np.array([o.center for o in scene.obstacles])
    gaps = np.linalg.norm(centers[:, None] - centers[None], axis=2) + 100 * np.eye(40)
    assert gaps.min() >= 1.1 - 1e-3  # bounding circles apart, and 0.1 m more
    assert large_families({"scale3d-overlap": [(1000, base)]}, tmp_path / "none") == {}


def test_a_published_table_is_read_back_as_it_was_written(tmp_path):
    from planner.bench.results_figures import scaling_figure
    from planner.bench.scaling import ScalingFit, ScalingPoint, parse_scaling

    def fit(family, method, times):
        points = tuple(
            ScalingPoint(family, method, n, "ok" if t else "timeout", t or float("nan"), None)
            for n, t in times
        )
        ok = [p for p in points if p.status == "ok"]
        k, c = fit_power_law([p.obstacles for p in ok], [p.time_ms for p in ok]) or (None, None)
        return ScalingFit(family, method, k, c, points)

    fits = [
        fit("scale2d-disjoint", "subgoal", [(10, 1.25), (100, 6.5), (10000, 97.34)]),
        fit("scale3d-overlap", "astar", [(10, 217.35), (100, None)]),  # no 10,000: an empty cell
    ]
    table = format_scaling(fits)
    back = parse_scaling("# Results\n\nsome text\n\n" + table + "\n\n![scaling](img/scaling.png)\n")
    assert format_scaling(back) == table
    assert [(p.obstacles, p.status) for p in back[1].points] == [(10, "ok"), (100, "timeout")]
    assert back[0].exponent == pytest.approx(fits[0].exponent, abs=1e-3)
    assert parse_scaling("no table here") == []
    png = scaling_figure(back, tmp_path / "scaling.png")
    assert png.stat().st_size > 0
