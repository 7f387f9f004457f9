"""The command line through main(argv): exit codes, JSON fields, PNGs, bench table."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

from planner.bench.bench import BenchRow, format_table, run
from planner.cli import main

DATA = Path(__file__).resolve().parents[1] / "planner" / "data"
FIG9 = DATA / "fig9-rectangles.json"


def _write(tmp_path, obstacles, name="s.json", goal=(25, 25)):
    f = tmp_path / name
    f.write_text(
        json.dumps(
            {
                "format": 1,
                "dim": 2,
                "bounds": {"min": [0, 0], "max": [50, 50]},
                "start": [1, 1],
                "goal": list(goal),
                "obstacles": obstacles,
            }
        )
    )
    return f


def test_plan_json_ok(capsys):
    assert main(["plan", str(FIG9), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and out["planner"] == "subgoal"
    assert out["path"][0] == [1.0, 1.0] and out["path"][-1] == [90.0, 90.0]
    assert out["length"] > 0 and out["time_ms"] >= 0


def test_plan_paper_human_summary(capsys):
    assert main(["plan", str(FIG9), "--method", "paper"]) == 0
    assert "length" in capsys.readouterr().out


def test_unreachable_exits_1(tmp_path, capsys):
    ring = [
        {"type": "circle", "center": [25 + 6 * math.cos(a), 25 + 6 * math.sin(a)], "radius": 2.5}
        for a in [2 * math.pi * i / 12 for i in range(12)]
    ]
    assert main(["plan", str(_write(tmp_path, ring)), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "unreachable" and out["reason"]


def test_invalid_scene_exits_2(tmp_path, capsys):
    bad = _write(tmp_path, [{"type": "circle", "center": [5, 5], "radius": -1}])
    assert main(["plan", str(bad)]) == 2
    assert "radius" in capsys.readouterr().err
    assert main(["check", str(bad)]) == 2
    assert main(["check", str(FIG9)]) == 0


def test_plot_and_demo_write_pngs(tmp_path):
    out = tmp_path / "fig9.png"
    assert main(["plot", str(FIG9), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 0
    assert (tmp_path / "demo" / "fig8-circles.png").is_file()


def test_bench_rows_and_table(tmp_path, capsys):
    rows = run([FIG9, DATA / "fig8-circles.json"], methods=("paper", "subgoal"), repeat=1)
    assert len(rows) == 4 and all(isinstance(r, BenchRow) for r in rows)
    sub = [r for r in rows if r.method == "subgoal"]
    assert all(r.status == "ok" and r.valid and r.ratio <= 1.01 for r in sub)
    table = format_table(rows)
    assert table.splitlines()[0].startswith("| scene |") and "fig9-rectangles" in table
    out = tmp_path / "bench.md"
    assert main(["bench", str(FIG9), "--repeat", "1", "--out", str(out)]) == 0
    assert "subgoal" in out.read_text()


def test_version_and_every_argument_has_help(capsys):
    import importlib.metadata

    import pytest

    from planner.bench.command import build_parser as bench_parser
    from planner.cli import build_parser

    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert importlib.metadata.version("geoplan") in capsys.readouterr().out
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    parsers = {name: p for name, p in sub.choices.items() if name != "bench"}
    parsers["bench"] = bench_parser()
    for name, p in parsers.items():
        assert "exit status:" in (p.epilog or ""), name
        for action in p._actions:
            assert action.help, f"planner {name}: {action.dest} has no help"


def test_bench_rejects_an_unknown_method(capsys):
    assert main(["bench", str(FIG9), "--methods", "nosuch", "--repeat", "1"]) == 2
    assert "nosuch" in capsys.readouterr().err


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_only_on_a_terminal(capsys):
    from planner.bench.progress import Progress

    assert main(["bench", str(FIG9), "--repeat", "1"]) == 0
    assert capsys.readouterr().err == ""  # captured stderr is no terminal: nothing drawn
    tty = _Terminal()
    with Progress(title="planner bench", stream=tty) as progress:
        rows = run([FIG9], methods=("paper", "subgoal"), repeat=2, progress=progress)
        assert progress.done == progress.total == 4 and len(rows) == 2
    text = tty.getvalue()
    assert "planner bench: [4/4] fig9-rectangles subgoal" in text
    assert text.endswith("\r")  # the line is blanked when the run ends
    quiet = io.StringIO()
    with Progress(stream=quiet) as progress:
        run([FIG9], methods=("subgoal",), repeat=1, progress=progress)
    assert quiet.getvalue() == ""
