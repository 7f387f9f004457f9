"""Malformed .plan and .waypoints files, one per class of issue 14: shared by tests/test_plan_fuzz.py
(offline: every one refused with an `InputError` naming the item and the rule) and
sitl_tests/test_bad_uploads.py (through `companion mission|fence upload` against the sim)."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from companion.files.plans import load_plan, plan_to_waypoints_text

DEMO = Path(__file__).resolve().parents[1] / "companion" / "data" / "demo_survey.plan"


def demo_doc() -> dict[str, Any]:
    return json.loads(DEMO.read_text())


def _item(doc: dict, index: int, **changes) -> dict:
    d = copy.deepcopy(doc)
    it = d["mission"]["items"][index]
    for k, v in changes.items():
        if k.startswith("p") and k[1:].isdigit():
            it["params"][int(k[1:]) - 1] = v
        else:
            it[k] = v
    return d


def _fence(doc: dict, polygons=None, circles=None) -> dict:
    d = copy.deepcopy(doc)
    d["geoFence"] = {"version": 2, "polygons": polygons or [], "circles": circles or []}
    return d


def _circle(lat: float, lon: float, radius: Any, inclusion: bool = False) -> dict:
    return {"circle": {"center": [lat, lon], "radius": radius}, "inclusion": inclusion, "version": 1}


def _poly(verts, inclusion: bool = True) -> dict:
    return {"polygon": verts, "inclusion": inclusion, "version": 1}


LAT, LON = -35.3632, 149.1652
SQUARE = [[LAT, LON], [LAT + 0.01, LON], [LAT + 0.01, LON + 0.01], [LAT, LON + 0.01]]
FAR_SQUARE = [
    [LAT + 0.1, LON + 0.1],
    [LAT + 0.11, LON + 0.1],
    [LAT + 0.11, LON + 0.11],
    [LAT + 0.1, LON + 0.11],
]


def bad_plan_docs() -> dict[str, tuple[str, Any]]:
    """name -> (kind the file is uploaded as: "mission" or "fence", .plan document or raw text)."""
    doc = demo_doc()
    out: dict[str, tuple[str, Any]] = {}
    # mission items (index 5 is a waypoint in the middle: a mid-transfer failure would show)
    out["lat-nan"] = (
        "mission",
        json.dumps(_item(doc, 5, p5=0)).replace(
            '"params": [0.0, 0.0, 0.0, 0.0, 0', '"params": [0.0, 0.0, 0.0, 0.0, NaN', 1
        ),
    )
    out["lat-null"] = ("mission", _item(doc, 5, p5=None))
    out["lon-inf"] = ("mission", json.dumps(_item(doc, 5, p6=1e400)))
    out["lat-100"] = ("mission", _item(doc, 5, p5=100.0))
    out["alt-1e308"] = ("mission", _item(doc, 5, p7=1e308))
    out["param-1e300"] = ("mission", _item(doc, 5, p1=1e300))
    out["command-70000"] = ("mission", _item(doc, 5, command=70000))
    out["command-negative"] = ("mission", _item(doc, 5, command=-1))
    out["command-1e300"] = ("mission", _item(doc, 5, command=1e300))
    out["frame-300"] = ("mission", _item(doc, 5, frame=300))
    out["frame-unknown-99"] = ("mission", _item(doc, 5, frame=99))
    out["command-string"] = ("mission", _item(doc, 5, command="16"))
    out["params-6"] = ("mission", _item(doc, 5, params=[0, 0, 0, 0, 0, 0]))
    out["autocontinue-1"] = ("mission", _item(doc, 5, autoContinue=1))
    out["home-nan"] = (
        "mission",
        json.dumps(doc)
        .replace('"plannedHomePosition": [', '"plannedHomePosition": [NaN, ', 1)
        .replace("NaN, -35", "NaN, 149", 0),
    )
    d = copy.deepcopy(doc)
    d["mission"]["plannedHomePosition"] = [91.0, 149.0, 500.0]
    out["home-lat-91"] = ("mission", d)
    d = copy.deepcopy(doc)
    d["version"] = 7
    out["version-7"] = ("mission", d)
    d = copy.deepcopy(doc)
    d["mission"]["version"] = 99
    out["mission-version-99"] = ("mission", d)
    d = copy.deepcopy(doc)
    d["geoFence"]["version"] = "2"
    out["fence-version-text"] = ("fence", d)
    d = copy.deepcopy(doc)
    d["rallyPoints"]["version"] = 3
    out["rally-version-3"] = ("mission", d)
    d = copy.deepcopy(doc)
    d["fileType"] = "Mission"
    out["filetype"] = ("mission", d)
    d = copy.deepcopy(doc)
    d["mission"]["items"] = {"0": 1}
    out["items-object"] = ("mission", d)
    out["deep-nesting"] = ("mission", "[" * 50_000 + "]" * 50_000)
    out["digits-5000"] = (
        "mission",
        json.dumps(_item(doc, 5, p1=1)).replace('"params": [1,', '"params": [1' + "0" * 5000 + ",", 1),
    )
    out["not-json"] = ("mission", "{fileType: Plan}")
    out["utf16"] = ("mission", json.dumps(doc).encode("utf-16"))
    out["latin1"] = ("mission", json.dumps(doc).replace('"geoplan"', '"caf\u00e9"').encode("latin-1"))
    # fences
    out["circle-radius-0"] = ("fence", _fence(doc, circles=[_circle(LAT, LON, 0)]))
    out["circle-radius-negative"] = ("fence", _fence(doc, circles=[_circle(LAT, LON, -5)]))
    out["circle-radius-nan"] = (
        "fence",
        json.dumps(_fence(doc, circles=[_circle(LAT, LON, 1)])).replace('"radius": 1', '"radius": NaN'),
    )
    out["circle-radius-1e308"] = ("fence", _fence(doc, circles=[_circle(LAT, LON, 1e308)]))
    out["circle-center-nan"] = (
        "fence",
        json.dumps(_fence(doc, circles=[_circle(LAT, 1, 10)])).replace(
            '"center": [-35.3632, 1]', '"center": [-35.3632, NaN]'
        ),
    )
    out["polygon-2-vertices"] = ("fence", _fence(doc, polygons=[_poly(SQUARE[:2])]))
    out["polygon-0-vertices"] = ("fence", _fence(doc, polygons=[_poly([])]))
    out["polygon-self-intersecting"] = (
        "fence",
        _fence(doc, polygons=[_poly([SQUARE[0], SQUARE[2], SQUARE[1], SQUARE[3]])]),
    )
    out["polygon-collinear"] = (
        "fence",
        _fence(doc, polygons=[_poly([[LAT, LON], [LAT + 0.01, LON], [LAT + 0.02, LON]])]),
    )
    out["polygon-repeated"] = (
        "fence",
        _fence(doc, polygons=[_poly([SQUARE[0], SQUARE[1], SQUARE[1], SQUARE[2], SQUARE[3]])]),
    )
    out["polygon-vertex-nan"] = (
        "fence",
        json.dumps(_fence(doc, polygons=[_poly(SQUARE)])).replace(
            f"[{LAT + 0.01}, {LON}]", f"[NaN, {LON}]", 1
        ),
    )
    out["polygon-vertex-lon-200"] = ("fence", _fence(doc, polygons=[_poly([*SQUARE[:3], [LAT, 200.0]])]))
    out["inclusions-disjoint"] = ("fence", _fence(doc, polygons=[_poly(SQUARE), _poly(FAR_SQUARE)]))
    out["inclusion-circles-disjoint"] = (
        "fence",
        _fence(doc, circles=[_circle(LAT, LON, 100, True), _circle(LAT + 0.1, LON, 100, True)]),
    )
    out["polygon-vertex-text"] = ("fence", _fence(doc, polygons=[_poly([*SQUARE[:3], ["a", "b"]])]))
    out["circles-object"] = (
        "fence",
        {**_fence(doc), "geoFence": {"version": 2, "circles": {"a": 1}, "polygons": []}},
    )
    return out


def bad_waypoints_texts() -> dict[str, str]:
    good = plan_to_waypoints_text(load_plan(DEMO))
    lines = good.splitlines()

    def with_field(line: int, field: int, value: str) -> str:
        out = list(lines)
        f = out[line].split("\t")
        f[field] = value
        out[line] = "\t".join(f)
        return "\n".join(out) + "\n"

    return {
        "wp-lat-nan": with_field(6, 8, "nan"),
        "wp-lon-inf": with_field(6, 9, "inf"),
        "wp-lat-1e400": with_field(6, 8, "1e400"),
        "wp-alt-1e308": with_field(6, 10, "1e308"),
        "wp-command-70000": with_field(6, 3, "70000"),
        "wp-command-negative": with_field(6, 3, "-3"),
        "wp-frame-300": with_field(6, 2, "300"),
        "wp-frame-99": with_field(6, 2, "99"),
        "wp-current-7": with_field(6, 1, "7"),
        "wp-autocontinue-5": with_field(6, 11, "5"),
        "wp-index-1e30": with_field(6, 0, "1e30"),
        "wp-index-float": with_field(6, 0, "5.5"),
        "wp-command-float": with_field(6, 3, "16.5"),
        "wp-fields-11": "\n".join([*lines[:6], "\t".join(lines[6].split("\t")[:11]), *lines[7:]]) + "\n",
        "wp-version-120": good.replace("QGC WPL 110", "QGC WPL 120", 1),
        "wp-header-missing": "\n".join(lines[1:]) + "\n",
        "wp-home-nan": with_field(1, 8, "nan"),
    }


def write_bad_files(folder: Path) -> list[tuple[str, str, Path]]:
    """Every bad file written into `folder`: (name, kind, path)."""
    out = []
    for name, (kind, doc) in bad_plan_docs().items():
        p = folder / f"{name}.plan"
        if isinstance(doc, bytes):
            p.write_bytes(doc)
        else:
            p.write_text(doc if isinstance(doc, str) else json.dumps(doc), encoding="utf-8")
        out.append((name, kind, p))
    for name, text in bad_waypoints_texts().items():
        p = folder / f"{name}.waypoints"
        p.write_text(text, encoding="utf-8")
        out.append((name, "mission", p))
    return out
