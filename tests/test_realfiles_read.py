"""Every file of the real-file corpus (../shared/realfiles, or $GEOPLAN_REALFILES) through `companion check`.

The corpus holds mission, fence and rally files written by other people's tools (MANIFEST.tsv names
each file's source and dialect; the NEGATIVE ones are broken on purpose). It is read where it lies,
never copied into the repository; the tests skip with the reason when it is absent.

- every file that is not NEGATIVE is read, with the item counts its own tool sees: pymavlink's mavwp
  loaders for QGC WPL, `lat lon` fence and RALLY files (mission, fence and rally rows counted by
  command, a home row aside), the file's own structure for a .plan (simple items plus the items a
  complex item stores, polygon vertices, circles and the breach return point, rally points);
- `companion check --json` prints those items; a file that breaks an upload rule exits 1 with one
  error line naming the file (the known ones below, with their rule), the others exit 0;
- every NEGATIVE file is refused in exactly one stderr line naming the file; no traceback on any.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from pymavlink import mavutil, mavwp
from pymavlink.dialects.v20 import ardupilotmega

from companion.cli.main import main

REALFILES = Path(
    os.environ.get("GEOPLAN_REALFILES") or Path(__file__).resolve().parents[1].parent / "shared" / "realfiles"
)
MANIFEST = REALFILES / "MANIFEST.tsv"
ABSENT = f"the real-file corpus is not at {REALFILES} (MANIFEST.tsv missing; set GEOPLAN_REALFILES)"

FENCE_COMMANDS = {5000, 5001, 5002, 5003, 5004}
RALLY_COMMAND = 5100

#: Files their tools load that break an upload rule of geoplan's, and the words of the rule.
KNOWN_RULES = {
    "fence/fence_test_mission_with_5001.waypoints": "declares 5 vertices, only 4 follow",
    "qgc_plan/qgc_ArduPilotSITL-ArduCopter.plan": "mission item 6 (seq 6): altitude nan",  # QGC's terrain altitude
}


def manifest() -> list[dict[str, str]]:
    if not MANIFEST.is_file():
        return []
    with MANIFEST.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f, delimiter="\t"))


ENTRIES = manifest()


def _params(negative: bool) -> list[Any]:
    rows = [e for e in ENTRIES if ("NEGATIVE" in e["note"]) == negative]
    if not ENTRIES:
        return [pytest.param(None, marks=pytest.mark.skip(reason=ABSENT))]
    return [pytest.param(e, id=e["local_path"]) for e in rows]


@pytest.fixture
def mavlink2(monkeypatch):
    """pymavlink's fence and rally loaders want MAVLink 2 (MAVLINK20 set before mavutil was imported)."""
    monkeypatch.setenv("MAVLINK20", "1")
    monkeypatch.setattr(mavutil, "mavlink", ardupilotmega)


def _first_data_line(text: str) -> str:
    lines = [ln.strip() for ln in text.splitlines() if ln.strip() and not ln.strip().startswith("#")]
    return lines[0] if lines else ""


def expected_counts(path: Path) -> dict[str, int]:
    """{"mission": items after home, "fence": ..., "rally": ...} as the file's own tool sees them."""
    text = path.read_text(encoding="utf-8-sig")
    first = _first_data_line(text)
    if path.suffix == ".plan":
        return _plan_counts(json.loads(text))
    if first.startswith("QGC WPL"):
        loader = mavwp.MAVWPLoader()
        loader.load(str(path))
        commands = [w.command for w in loader.wpoints]
        mission = [c for c in commands if c not in FENCE_COMMANDS and c != RALLY_COMMAND]
        rows = [ln for ln in text.splitlines()[1:] if ln.strip() and not ln.strip().startswith("#")]
        home_row = (
            bool(rows) and rows[0].split()[0] == "0" and commands[0] not in (*FENCE_COMMANDS, RALLY_COMMAND)
        )
        return {
            "mission": len(mission) - (1 if home_row else 0),
            "fence": sum(c in FENCE_COMMANDS for c in commands),
            "rally": commands.count(RALLY_COMMAND),
        }
    if first.upper().startswith("RALLY"):
        rally = mavwp.MissionItemProtocol_Rally()
        rally.load(str(path))
        return {"mission": 0, "fence": 0, "rally": rally.count()}
    fence = mavwp.MissionItemProtocol_Fence()
    fence.load(str(path))
    return {"mission": 0, "fence": fence.count(), "rally": 0}


def _plan_counts(doc: dict[str, Any]) -> dict[str, int]:
    items = 0
    for it in (doc.get("mission") or {}).get("items", []):
        items += len(it["TransectStyleComplexItem"]["Items"]) if it.get("type") == "ComplexItem" else 1
    geo = doc.get("geoFence") or {}
    fence = sum(len(p["polygon"]) for p in geo.get("polygons", [])) + len(geo.get("circles", []))
    fence += len(geo.get("polygon") or []) + (1 if geo.get("breachReturn") else 0)
    rally = len((doc.get("rallyPoints") or {}).get("points", []))
    return {"mission": items, "fence": fence, "rally": rally}


def run_check(capsys, path: Path) -> tuple[int, str, list[str]]:
    code = main(["check", str(path), "--json"])
    out, err = capsys.readouterr()
    return code, out, err.splitlines()


@pytest.mark.parametrize("entry", _params(negative=False))
def test_every_file_its_tool_loads_is_read_with_its_item_counts(entry, capsys, mavlink2):
    path = REALFILES / entry["local_path"]
    code, out, err = run_check(capsys, path)
    assert not any("Traceback" in line for line in err)
    errors = [line for line in err if line.startswith("companion check: error:")]
    doc = json.loads(out)
    got = {kind: len(doc[kind]["items"]) for kind in ("mission", "fence", "rally")}
    got["mission"] = max(got["mission"] - 1, 0)  # home (or its placeholder) is seq 0
    assert got == expected_counts(path), entry["note"]
    kind = entry["kind"]
    if kind in ("fence_latlon", "fence_qgcwpl"):
        assert got["fence"] and not got["mission"]
    elif kind in ("rally", "rally_qgcwpl"):
        assert got["rally"] and not got["fence"]
    elif kind in ("waypoints", "fence_as_wpl_cmd16"):
        assert got["mission"]
    rule = KNOWN_RULES.get(entry["local_path"])
    if rule is None:
        assert code == 0 and errors == [], errors
    else:
        assert code == 1 and len(errors) == 1
        assert errors[0].startswith(f"companion check: error: {path}: ") and rule in errors[0]


@pytest.mark.parametrize("entry", _params(negative=True))
def test_every_negative_file_is_refused_in_one_line(entry, capsys):
    path = REALFILES / entry["local_path"]
    code, out, err = run_check(capsys, path)
    assert code == 1 and out == ""
    assert len(err) == 1 and err[0].startswith(f"companion check: error: {path}: "), err


def test_the_known_refusals_give_their_reason(capsys):
    if not ENTRIES:
        pytest.skip(ABSENT)
    reasons = {
        "datastore2_1727592-PLAN-TEST_badjson.plan": "plan: not valid JSON (Expecting ',' delimiter: line 31",
        "mavsdk_sample_with_survey_missing_items.plan": "mission item 1: survey has no stored items",
        "mavsdk_sample_wrong_overall_version.plan": "plan: version 42 is not supported (need 1)",
    }
    for path in sorted(REALFILES.glob("qgc_plan/*.plan")):
        if path.name in reasons:
            code, _, err = run_check(capsys, path)
            assert code == 1 and reasons[path.name] in err[0]


def test_the_command_itself_never_shows_a_traceback():
    """Through the installed entry point, on one file of each outcome."""
    if not ENTRIES:
        pytest.skip(ABSENT)
    names = [
        "qgc_plan/datastore2_1727592-PLAN-TEST_badjson.plan",
        "qgc_plan/mavsdk_sample_with_survey.plan",
        "waypoints/ardupilot_copter_nav_delay_takeoff_mixedws.txt",
        "fence/psuuas_fence-items.txt",
    ]
    for name in names:
        path = REALFILES / name
        if not path.is_file():
            continue
        done = subprocess.run(
            [sys.executable, "-m", "companion", "check", str(path)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert "Traceback" not in done.stderr
        assert done.returncode == (1 if "badjson" in name else 0), done.stderr
        errors = [line for line in done.stderr.splitlines() if "error:" in line]
        assert len(errors) == (done.returncode == 1)


def _wpl_entries() -> list[Any]:
    out = []
    for e in ENTRIES:
        path = REALFILES / e["local_path"]
        if "NEGATIVE" not in e["note"] and _first_data_line(path.read_text(encoding="utf-8-sig")).startswith(
            "QGC WPL"
        ):
            out.append(pytest.param(e, id=e["local_path"]))
    return out or [pytest.param(None, marks=pytest.mark.skip(reason=ABSENT))]


@pytest.mark.parametrize("entry", _wpl_entries())
def test_wpl_rows_match_pymavlink_field_by_field(entry):
    """Every row of a real QGC WPL file becomes the item pymavlink's MAVWPLoader reads, in the file's order
    within the mission, the fence and the rally."""
    from companion.files.plans import load_plan

    path = REALFILES / entry["local_path"]
    plan = load_plan(path)
    loader = mavwp.MAVWPLoader()
    loader.load(str(path))

    def part(commands_of):
        return [w for w in loader.wpoints if commands_of(w.command)]

    def mission_command(c):
        return c not in FENCE_COMMANDS and c != RALLY_COMMAND

    mission = plan.mission if plan.home is not None else plan.mission[1:]
    for ours, theirs in (
        (mission, part(mission_command)),
        (plan.fence, part(lambda c: c in FENCE_COMMANDS)),
        (plan.rally, part(lambda c: c == RALLY_COMMAND)),
    ):
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs):
            assert (a.command, a.frame, a.lat_deg, a.lon_deg, a.alt_m) == (b.command, b.frame, b.x, b.y, b.z)
            theirs_params = (b.param1, b.param2, b.param3, b.param4)
            assert all(x == y or (x != x and y != y) for x, y in zip(a.params, theirs_params))
            assert a.autocontinue == bool(b.autocontinue)
