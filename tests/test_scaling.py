"""Scaling: scene families parsed from names, the power-law fit, a tiny measured family."""

from __future__ import annotations

import json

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
