"""The results writer's tables and target checks on hand-made rows (no planning)."""

from __future__ import annotations

from planner.bench.bench import BenchRow
from planner.bench.results_doc import all_methods_table, comparison_table, machine, methods_for


def row(scene, method, length, time_ms, status="ok"):
    return BenchRow(
        scene=scene,
        dim=2,
        obstacles=1,
        method=method,
        status=status,
        length=length,
        optimum=100.0,
        ratio=None if length is None else length / 100.0,
        time_ms=time_ms,
        valid=status == "ok",
        checks=0,
        expansions=0,
        reason="" if status == "ok" else "stuck",
    )


def test_comparison_checks_lengths_and_speedups():
    rows = [
        row("fig9-rectangles", "subgoal", 128.0, 0.1),
        row("fig9-rectangles", "astar", 133.0, 10.0),
        row("fig9-rectangles", "ga", 160.0, 20.0),
        row("fig8-circles", "subgoal", 50.0, 1.0),
        row("fig8-circles", "apf", None, 2.0, "local_minimum"),
    ]
    table, checks = comparison_table(rows)
    assert "| fig9-rectangles (Fig. 9) | astar | 128.00 | 133.00 | 131 / 134 |" in table
    assert "local_minimum" in table
    text = "\n".join(checks)
    assert "fig9-rectangles: subgoal (128.00) no longer than astar (133.00): met" in text
    assert "100.0 times faster than astar (target 30): met" in text
    assert "200.0 times faster than ga (target 300): MISSED" in text
    assert "apf returned local_minimum (stuck)" in text
    assert "| fig8-circles | apf | local_minimum | no | - |" in all_methods_table(rows)


def test_machine_and_methods():
    info = machine()
    assert {"CPU", "cores", "Python", "numpy", "python-fcl"} <= set(info)
    assert methods_for(2)[0] == "subgoal" and "ifds" not in methods_for(2)
    assert "visgraph" not in methods_for(3)
