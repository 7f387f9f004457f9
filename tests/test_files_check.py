"""`companion check FILE [--json]`: offline, the upload rules, one stderr line per refusal, items shaped as
`mission download --json` prints them; and `fence|rally upload` taking the fence and rally formats."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from companion.cli import parse_args
from companion.cli.main import main

DEMO = Path(__file__).resolve().parents[1] / "companion" / "data" / "demo_survey.plan"
LATLON_FENCE = (
    "-35.3637 149.1636\n-35.3587 149.1650\n-35.3592 149.1544\n-35.3722 149.1571\n-35.3587 149.1650\n"
)
RALLY = "RALLY -35.3631 149.1641 60 40 0 0\n"


def check(capsys, *argv: str) -> tuple[int, str, list[str]]:
    code = main(["check", *argv])
    out, err = capsys.readouterr()
    return code, out, err.splitlines()


def errors(lines: list[str]) -> list[str]:
    return [line for line in lines if line.startswith("companion check: error:")]


def test_a_readable_plan_prints_what_it_holds(capsys):
    code, out, err = check(capsys, str(DEMO))
    assert code == 0 and errors(err) == []
    assert out.startswith(f"{DEMO}: QGroundControl .plan")
    assert "mission: " in out and "fence: " in out and "inclusion polygon of" in out and "rally: " in out


def test_json_items_are_shaped_as_mission_download_prints_them(capsys):
    from companion.cli.commands import _item_json
    from companion.files.plans import load_plan

    code, out, _ = check(capsys, str(DEMO), "--json")
    assert code == 0
    doc = json.loads(out)
    assert set(doc) == {"mission", "fence", "rally"}
    plan = load_plan(DEMO)
    for kind, items in (("mission", plan.mission), ("fence", plan.fence), ("rally", plan.rally)):
        got = doc[kind]["items"]
        want = json.loads(json.dumps([_item_json(it) for it in items]))
        assert len(got) == len(want) and set(doc[kind]) == {"items"}
        for a, b in zip(got, want):
            assert a.keys() == b.keys()
            assert all(a[k] == b[k] or (k == "params" and _same_params(a[k], b[k])) for k in a)


def _same_params(a, b) -> bool:
    return all(x == y or (math.isnan(x) and math.isnan(y)) for x, y in zip(a, b))


def test_an_unreadable_file_is_one_line_naming_the_file_and_rule(capsys, tmp_path):
    bad = tmp_path / "bad.waypoints"
    bad.write_text("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n2\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\n")
    code, out, err = check(capsys, str(bad))
    assert code == 1 and out == ""
    assert err == [
        f"companion check: error: {bad}: waypoints line 3: index 2 should be 1 "
        + err[0].split("should be 1 ", 1)[1]
    ]
    assert "Traceback" not in "\n".join(err)
    code, _, err = check(capsys, str(tmp_path / "missing.plan"))
    assert code == 1 and len(err) == 1 and "missing.plan" in err[0]


def test_a_rule_broken_is_exit_1_after_what_the_file_holds(capsys, tmp_path):
    doc = json.loads(DEMO.read_text())
    doc["geoFence"]["circles"] = [
        {"circle": {"center": [-35.363, 149.165], "radius": -5}, "inclusion": False, "version": 1}
    ]
    path = tmp_path / "neg.plan"
    path.write_text(json.dumps(doc))
    code, out, err = check(capsys, str(path), "--json")
    assert code == 1 and json.loads(out)["fence"]["items"]
    assert (
        len(errors(err)) == 1 and f"{path}: fence item seq" in errors(err)[0] and "radius" in errors(err)[0]
    )
    doc = json.loads(DEMO.read_text())
    doc["mission"]["items"][2]["params"][4] = 95.0
    path.write_text(json.dumps(doc))
    code, _, err = check(capsys, str(path))
    assert code == 1 and "mission item 3 (seq 3): latitude/longitude (95.0" in errors(err)[0]


def test_notes_and_warnings_go_to_stderr(capsys, tmp_path):
    path = tmp_path / "fence.txt"
    path.write_text(LATLON_FENCE)
    code, out, err = check(capsys, str(path))
    assert (
        code == 0 and "fence: 4 items: return point (seq 0); inclusion polygon of 3 vertices (seq 1-3)" in out
    )
    assert any(
        line.startswith(f"companion check: note: {path}: fence line 5: repeats the first vertex")
        for line in err
    )
    jump = tmp_path / "jump.waypoints"
    jump.write_text(
        "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n1\t0\t2\t177\t9\t1\t0\t0\t0\t0\t0\t1\n"
    )
    code, _, err = check(capsys, str(jump))
    assert code == 0
    assert any(
        "warning:" in line and "mission item 1 (seq 1): ArduPilot refuses DO_JUMP to item 9" in line
        for line in err
    )


def test_help_lists_the_exit_status(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["check", "--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    assert "exit status:" in text and "0    readable" in text and "1    a rule broken" in text
    assert "--json" in text and "QGC WPL" in text


# ---------------------------------------------------------------- uploads take the same formats


@pytest.fixture
async def sim_url():
    from companion.sim import SimConfig, SimVehicle

    sim = SimVehicle(SimConfig(profile="copter"))
    await sim.start("udpin:127.0.0.1:0")
    assert sim.address is not None
    yield sim, f"udpout:127.0.0.1:{sim.address[1]}"
    await sim.stop()


async def _run(argv: list[str]) -> int:
    args = parse_args(argv)
    return await args.handler(args)


async def test_fence_and_rally_upload_take_the_classic_files(sim_url, tmp_path, monkeypatch, capsys):
    sim, url = sim_url
    monkeypatch.chdir(tmp_path)  # the backup folder
    (tmp_path / "fence.txt").write_text(LATLON_FENCE)
    (tmp_path / "rally.txt").write_text(RALLY)
    assert await _run(["fence", "upload", "fence.txt", "-c", url, "--timeout", "0.5"]) == 0
    assert [f.command for f in sim.fence] == [5000, 5001, 5001, 5001]
    assert await _run(["rally", "upload", "rally.txt", "-c", url, "--timeout", "0.5"]) == 0
    assert len(sim.rally) == 1 and sim.rally[0].alt_m == pytest.approx(60.0)
    err = capsys.readouterr().err
    assert "companion fence upload: note: fence.txt: fence line 1: the breach return point" in err
    assert "companion rally upload: note: rally.txt: rally line 1: break altitude 40 m" in err
    assert await _run(["fence", "upload", str(DEMO), "-c", url, "--timeout", "0.5"]) == 0
    assert (
        "a fence upload leaves them off the vehicle (`companion mission upload FILE`"
        in capsys.readouterr().err
    )
