"""The classic `lat lon` fence file and MAVProxy's RALLY file, read as pymavlink's mavwp converts them;
refusals name the line; the format is told by the content, not the suffix."""

from __future__ import annotations

import pytest
from pymavlink import mavutil, mavwp
from pymavlink.dialects.v20 import ardupilotmega

from companion.files.plans import PlanError, load_plan, plan_from_text

FENCE_TEXT = """\
-35.363720\t149.163651
-35.358738\t149.165070
-35.359295\t149.154434
-35.372292\t149.157135
-35.368290\t149.166809
-35.358738\t149.165070
"""
RALLY_TEXT = (
    "RALLY -35.363160\t149.164101\t60.000000\t40.000000\t0.000000\t0\nRALLY -35.3640 149.1650 80 0 0 0\n"
)


@pytest.fixture
def mavlink2(monkeypatch):
    """pymavlink's fence and rally loaders want MAVLink 2 (MAVLINK20 set before mavutil was imported)."""
    monkeypatch.setenv("MAVLINK20", "1")
    monkeypatch.setattr(mavutil, "mavlink", ardupilotmega)


def write(tmp_path, text, name="f.txt"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_latlon_fence_as_pymavlink_converts_it(tmp_path, mavlink2):
    path = write(tmp_path, FENCE_TEXT)
    plan = load_plan(path)
    ref = mavwp.MissionItemProtocol_Fence()
    ref.load(str(path))
    assert (
        [f.command for f in plan.fence] == [w.command for w in ref.wpoints] == [5000, 5001, 5001, 5001, 5001]
    )
    assert [f.params[0] for f in plan.fence[1:]] == [w.param1 for w in ref.wpoints[1:]] == [4, 4, 4, 4]
    assert [round(f.lat_deg * 1e7) for f in plan.fence] == [w.x for w in ref.wpoints]
    assert plan.mission == [] and plan.rally == []
    assert any("line 6: repeats the first vertex" in n for n in plan.notes)
    assert any("line 1: the breach return point" in n for n in plan.notes)


def test_latlon_fence_dialects_comments_spaces_and_no_closing_line():
    text = "# saved by hand\n-35.3637 149.1636\n\n-35.3587  149.1650\n-35.3592 149.1544\n-35.3722 149.1571\n"
    plan = plan_from_text(text, ".fen")
    assert [f.command for f in plan.fence] == [5000, 5001, 5001, 5001]  # the last line kept as a vertex
    assert any("does not repeat the first vertex" in n and "kept as a vertex" in n for n in plan.notes)


@pytest.mark.parametrize(
    "text,match",
    [
        (
            "-35.36 149.16\n-35.35 149.17\n-35.35 149.16\n",
            r"needs at least 3 vertices after the return point, got 2",
        ),
        ("-35.36 149.16\n-35.35 149.17 12\n", r"fence line 2: expected 'lat lon' \(2 fields\), got 3"),
        ("-35.36 149.16\n-95.35 149.17\n", r"fence line 2: .*latitude out of"),
        ("-35.36 149.16\n-35.35 abc\n", r"fence line 2: longitude 'abc' is not a number"),
    ],
)
def test_latlon_fence_refusals(tmp_path, text, match):
    with pytest.raises(PlanError, match=match):
        load_plan(write(tmp_path, text))


def test_rally_file_as_pymavlink_reads_it(tmp_path, mavlink2):
    path = write(tmp_path, RALLY_TEXT, "rally.txt")
    plan = load_plan(path)
    ref = mavwp.MissionItemProtocol_Rally()
    ref.load(str(path))
    old = mavwp.MAVRallyLoader()
    assert len(plan.rally) == ref.count() == old.load(str(path)) == 2
    assert [r.command for r in plan.rally] == [5100, 5100]
    assert [(r.lat_deg, r.lon_deg, r.alt_m, r.frame) for r in plan.rally] == [
        (-35.36316, 149.164101, 60.0, 3),
        (-35.364, 149.165, 80.0, 3),
    ]
    assert [round(r.lat_deg * 1e7) for r in plan.rally] == [w.x for w in ref.wpoints]
    notes = [n for n in plan.notes if "not carry them" in n]
    assert len(notes) == 1 and notes[0].startswith("rally line 1: break altitude 40 m")


@pytest.mark.parametrize(
    "text,match",
    [
        ("RALLY 1 2 3 4 5\n", r"rally line 1: expected 7 fields"),
        ("RALLY 1 2 3 4 5 0\nFENCE 1 2 3 4 5 0\n", r"rally line 2: expected 'RALLY lat lon alt"),
        ("RALLY 1 2 x 4 5 0\n", r"rally line 1: altitude 'x' is not a number"),
    ],
)
def test_rally_refusals(tmp_path, text, match):
    with pytest.raises(PlanError, match=match):
        load_plan(write(tmp_path, text))


def test_format_is_told_by_content(tmp_path):
    assert load_plan(write(tmp_path, FENCE_TEXT, "fence.waypoints")).fence
    assert load_plan(write(tmp_path, RALLY_TEXT, "rally.waypoints")).rally
    assert load_plan(write(tmp_path, "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n", "m.plan")).mission
    with pytest.raises(PlanError, match=r"x\.kml: not a plan file geoplan reads"):
        load_plan(write(tmp_path, "<kml/>", "x.kml"))
    with pytest.raises(PlanError, match=r"x\.plan: plan: not valid JSON"):
        load_plan(write(tmp_path, "hello", "x.plan"))
