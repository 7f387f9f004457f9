"""QGroundControl .plan dialects, one small hand-written file each: complex items, the older item format,
geoFence / rallyPoints version 1, plannedHomePosition with nulls, a plan without a mission; and the
writer's QGC format rules."""

from __future__ import annotations

import json
import math

import pytest

from companion.files.plans import (
    Plan,
    PlanError,
    load_plan,
    plan_from_dict,
    plan_to_dict,
    save_plan,
    with_home,
)
from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import FENCE, RALLY, MissionItem

HOME = [47.3980, 8.5451, 483.4]


def simple(command, frame, params, jump_id=None, **extra):
    d = {"type": "SimpleItem", "command": command, "frame": frame, "params": params, "autoContinue": True}
    if jump_id is not None:
        d["doJumpId"] = jump_id
    return {**d, **extra}


def plan_doc(items, **sections):
    return {
        "fileType": "Plan",
        "groundStation": "QGroundControl",
        "version": 1,
        "mission": {
            "version": 2,
            "firmwareType": 12,
            "vehicleType": 2,
            "plannedHomePosition": HOME,
            "items": items,
        },
        "geoFence": {"version": 2, "polygons": [], "circles": []},
        "rallyPoints": {"version": 2, "points": []},
        **sections,
    }


def survey(items, kind="survey"):
    return {
        "type": "ComplexItem",
        "complexItemType": kind,
        "version": 5,
        "polygon": [[47.39, 8.54], [47.39, 8.55], [47.40, 8.55]],
        "TransectStyleComplexItem": {"version": 1, "CameraCalc": {}, "Items": items},
    }


def write(tmp_path, doc, name="p.plan"):
    path = tmp_path / name
    path.write_text(json.dumps(doc))
    return path


SURVEY_ITEMS = [
    simple(16, 3, [0, 0, 0, None, 47.3977, 8.5463, 50], 2),
    simple(206, 2, [25, 0, 1, 0, 0, 0, 0], 3),
    simple(16, 3, [0, 0, 0, None, 47.3977, 8.5457, 50], 4),
    simple(206, 2, [0, 0, 1, 0, 0, 0, 0], 5),
]


@pytest.mark.parametrize("kind", ["survey", "CorridorScan"])
def test_transect_items_are_expanded_to_their_stored_items(tmp_path, kind):
    doc = plan_doc(
        [
            simple(530, 2, [0, 2, None, None, None, None, None], 1),
            survey(SURVEY_ITEMS, kind),
            simple(177, 2, [4, 1, 0, 0, 0, 0, 0], 6),  # DO_JUMP to the survey's third item (doJumpId 4)
        ]
    )
    plan = load_plan(write(tmp_path, doc))
    assert [it.command for it in plan.mission] == [16, 530, 16, 206, 16, 206, 177]
    assert plan.mission[6].params[0] == 4.0  # doJumpId 4 is seq 4
    assert any(f"{kind} expanded to the 4 mission items" in n for n in plan.notes)
    # SET_CAMERA_MODE's unused lat/lon/alt (null) are read as 0, and said so
    assert (plan.mission[1].lat_deg, plan.mission[1].alt_m) == (0.0, 0.0)
    assert math.isnan(plan.mission[1].params[2])
    assert any("has no position: read as 0" in n for n in plan.notes)


def test_survey_without_its_items_is_refused_with_the_reason(tmp_path):
    item = survey([])
    del item["TransectStyleComplexItem"]["Items"]
    with pytest.raises(
        PlanError,
        match=r"p\.plan: mission item 0: survey has no stored items \(TransectStyleComplexItem\.Items",
    ):
        load_plan(write(tmp_path, plan_doc([item])))


def test_structure_scan_is_refused_it_stores_no_items(tmp_path):
    item = {
        "type": "ComplexItem",
        "complexItemType": "StructureScan",
        "version": 3,
        "polygon": [],
        "Layers": 2,
    }
    with pytest.raises(PlanError, match=r"mission item 1: ComplexItem StructureScan stores no mission items"):
        load_plan(write(tmp_path, plan_doc([simple(22, 3, [0, 0, 0, 0, 47.39, 8.54, 20], 1), item])))


def test_unknown_complex_item_is_refused_by_name():
    doc = plan_doc([{"type": "ComplexItem", "complexItemType": "Spiral"}])
    with pytest.raises(PlanError, match=r"mission item 0: ComplexItem 'Spiral' is not supported"):
        plan_from_dict(doc)


def test_older_item_format_coordinate_and_four_params():
    items = [
        {"type": "SimpleItem", "command": 22, "frame": 3, "autoContinue": True, "doJumpId": 1,
         "coordinate": [47.6331, -122.0907, 20], "params": [0, 0, 0, None]},
        {"type": "SimpleItem", "command": 16, "frame": 3, "autoContinue": True, "doJumpId": 2,
         "coordinate": [47.6336, -122.0892, 25], "params": [0, 0, 0, 0]},
    ]  # fmt: skip
    plan = plan_from_dict(plan_doc(items))
    takeoff, wp = plan.mission[1:]
    assert (takeoff.lat_deg, takeoff.lon_deg, takeoff.alt_m) == (47.6331, -122.0907, 20)
    assert math.isnan(takeoff.params[3]) and wp.alt_m == 25
    assert any("older item format" in n for n in plan.notes)
    items[0]["coordinate"] = [1, 2]
    with pytest.raises(PlanError, match=r"mission item 0: coordinate must be \[lat, lon, alt\]"):
        plan_from_dict(plan_doc(items))


def test_version_1_fence_and_rally_are_read_not_dropped():
    poly = [[47.39, 8.54], [47.39, 8.55], [47.40, 8.55]]
    doc = plan_doc(
        [],
        geoFence={"version": 1, "polygon": poly, "breachReturn": [47.395, 8.545, 30]},
        rallyPoints={"version": 1, "points": [[47.396, 8.546, 40]]},
    )
    plan = plan_from_dict(doc)
    assert [f.command for f in plan.fence] == [5001, 5001, 5001, 5000]
    assert all(f.params[0] == 3 for f in plan.fence[:3])
    assert [(r.lat_deg, r.alt_m) for r in plan.rally] == [(47.396, 40)]
    assert any("geoFence version 1" in n for n in plan.notes)
    assert any("rallyPoints version 1" in n for n in plan.notes)
    empty = plan_from_dict(plan_doc([], geoFence={"version": 1, "polygon": []}))
    assert empty.fence == [] and not empty.notes


def test_planned_home_with_nulls():
    rally_only = plan_from_dict(plan_doc([], rallyPoints={"version": 2, "points": [[47.39, 8.54, 0]]}))
    assert rally_only.home is not None
    doc = plan_doc([])
    doc["mission"]["plannedHomePosition"] = [None, None, None]
    assert plan_from_dict(doc).home is None and plan_from_dict(doc).mission == []
    doc["mission"]["plannedHomePosition"] = [47.39, 8.54, None]
    plan = plan_from_dict(doc)
    assert plan.home == GeoPoint(47.39, 8.54, 0.0)
    assert any("altitude is null" in n for n in plan.notes)
    # no home at all, but mission items: seq 0 is a placeholder and home stays None
    doc = plan_doc([simple(16, 3, [0, 0, 0, 0, 47.391, 8.541, 30], 1)])
    doc["mission"]["plannedHomePosition"] = [None, None, None]
    plan = plan_from_dict(doc)
    assert plan.home is None and (plan.mission[0].lat_deg, plan.mission[0].alt_m) == (47.391, 0.0)
    assert any("placeholder" in n for n in plan.notes)


def test_a_plan_with_a_fence_and_no_mission(tmp_path):
    doc = {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "geoFence": {"version": 2, "circles": [{"circle": {"center": [47.39, 8.54], "radius": 50}, "inclusion": False, "version": 1}], "polygons": []},
    }  # fmt: skip
    plan = load_plan(write(tmp_path, doc))
    assert plan.mission == [] and plan.home is None and [f.command for f in plan.fence] == [5004]
    assert any("no 'mission' section" in n for n in plan.notes)


def test_terrain_altitude_left_to_qgc_is_explained():
    item = simple(
        16, 0, [0, 0, 0, None, -35.39, 149.19, None], 1, AltitudeMode=3, Altitude=80, AMSLAltAboveTerrain=None
    )
    plan = plan_from_dict(plan_doc([item]))
    assert math.isnan(plan.mission[1].alt_m)  # the upload rules refuse it, naming the item
    assert any("computes it from terrain data" in n and "80 m above terrain" in n for n in plan.notes)


def test_writer_follows_qgc_format_rules_and_reads_back(tmp_path):
    home = GeoPoint(-35.36, 149.16, 584.0)
    mission = with_home(
        home,
        [MissionItem(0, 22, 3, alt_m=30), MissionItem(0, 16, 3, lat_deg=-35.35, lon_deg=149.17, alt_m=50)],
    )
    fence = [MissionItem(0, 5004, 0, (40.0, 0, 0, 0), -35.355, 149.165, mission_type=FENCE)]
    rally = [MissionItem(0, 5100, 3, lat_deg=-35.361, lon_deg=149.161, alt_m=40, mission_type=RALLY)]
    plan = Plan(home=home, mission=mission, fence=fence, rally=rally)
    save_plan(plan, tmp_path / "out.plan")
    doc = json.loads((tmp_path / "out.plan").read_text())
    assert (doc["fileType"], doc["version"], doc["groundStation"]) == ("Plan", 1, "geoplan")
    m = doc["mission"]
    assert m["version"] == 2 and m["firmwareType"] == 3 and "vehicleType" in m
    assert isinstance(m["plannedHomePosition"], list) and len(m["plannedHomePosition"]) == 3
    for item in m["items"]:
        assert set(item) >= {"type", "command", "frame", "params", "autoContinue", "doJumpId"}
        assert len(item["params"]) == 7
    assert doc["geoFence"]["version"] == 2 and {"polygons", "circles"} <= set(doc["geoFence"])
    assert doc["rallyPoints"] == {"points": [[-35.361, 149.161, 40]], "version": 2}
    back = load_plan(tmp_path / "out.plan")
    assert [it.command for it in back.mission] == [16, 22, 16] and back.fence == fence


def test_writer_gives_qgc_a_planned_home_even_without_one():
    fence_only = Plan(fence=[MissionItem(0, 5004, 0, (40.0, 0, 0, 0), -35.355, 149.165, mission_type=FENCE)])
    doc = plan_to_dict(fence_only)
    assert doc["mission"]["plannedHomePosition"] == [-35.355, 149.165, 0.0]
    assert doc["mission"]["items"] == [] and doc["rallyPoints"]["version"] == 2
    assert plan_to_dict(Plan())["mission"]["plannedHomePosition"] == [0.0, 0.0, 0.0]
