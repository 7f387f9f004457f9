"""Plan files: .plan and .waypoints round trips, QGC's layout, and every refusal."""

import json
import math
from pathlib import Path

import pytest

from companion.files.plans import (
    Plan,
    PlanError,
    load_plan,
    plan_from_dict,
    plan_from_json,
    plan_from_waypoints_text,
    plan_to_dict,
    plan_to_json,
    plan_to_waypoints_text,
    save_plan,
    with_home,
)
from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem

HOME = GeoPoint(-35.3632621, 149.1652374, 584.09)
DEMO = Path(__file__).resolve().parents[1] / "companion" / "data" / "demo_survey.plan"


def sample_plan() -> Plan:
    mission = with_home(
        HOME,
        [
            MissionItem(0, 22, 3, (15.0, 0.0, 0.0, math.nan), 0.0, 0.0, 30.0),
            MissionItem(0, 16, 3, (0.0, 2.0, 0.0, 0.0), -35.3612345, 149.1671234, 50.0),
            MissionItem(0, 178, 2, (0.0, 12.0, -1.0, 0.0)),
            MissionItem(0, 16, 0, (0.0, 0.0, 0.0, 0.0), -35.3602345, 149.1681234, 650.5, autocontinue=False),
            MissionItem(0, 177, 2, (2.0, 3.0, 0.0, 0.0)),
        ],
    )
    fence = [
        MissionItem(i, 5001, 0, (4.0, 0, 0, 0), lat, lon, 0.0, mission_type=FENCE)
        for i, (lat, lon) in enumerate(
            [(-35.37, 149.16), (-35.37, 149.18), (-35.35, 149.18), (-35.35, 149.16)]
        )
    ]
    fence += [
        MissionItem(4 + i, 5002, 0, (3.0, 0, 0, 0), lat, lon, 0.0, mission_type=FENCE)
        for i, (lat, lon) in enumerate([(-35.361, 149.166), (-35.361, 149.168), (-35.359, 149.167)])
    ]
    fence += [
        MissionItem(7, 5004, 0, (45.5, 0, 0, 0), -35.365, 149.17, 0.0, mission_type=FENCE),
        MissionItem(8, 5000, 3, (0, 0, 0, 0), -35.362, 149.165, 80.0, mission_type=FENCE),
    ]
    rally = [MissionItem(0, 5100, 3, (0, 0, 0, 0), -35.364, 149.164, 70.0, mission_type=RALLY)]
    return Plan(
        home=HOME, mission=mission, fence=fence, rally=rally, cruise_speed_ms=18.0, hover_speed_ms=6.0
    )


def same_items(a, b):
    return len(a) == len(b) and all(x.same_as(y) for x, y in zip(a, b))


def test_plan_json_round_trip():
    plan = sample_plan()
    back = plan_from_json(plan_to_json(plan))
    assert back.home == HOME
    assert same_items(back.mission, plan.mission)
    assert math.isnan(back.mission[1].params[3])
    assert back.mission[4].autocontinue is False
    assert back.fence == plan.fence
    assert same_items(back.rally, plan.rally)
    assert back.cruise_speed_ms == 18.0 and back.hover_speed_ms == 6.0


def test_plan_writer_puts_seq0_into_planned_home_like_qgc():
    doc = plan_to_dict(sample_plan())
    m = doc["mission"]
    assert m["plannedHomePosition"] == [HOME.lat_deg, HOME.lon_deg, HOME.alt_m]
    assert len(m["items"]) == 5  # seq 1..5; home is not an item
    first = m["items"][0]
    assert first["type"] == "SimpleItem" and first["doJumpId"] == 1 and first["command"] == 22
    assert first["params"][3] is None  # NaN is written as null
    assert len(first["params"]) == 7
    geo = doc["geoFence"]
    assert geo["version"] == 2
    assert geo["polygons"][0]["inclusion"] is True and len(geo["polygons"][0]["polygon"]) == 4
    assert geo["polygons"][1]["inclusion"] is False
    assert geo["circles"] == [
        {"circle": {"center": [-35.365, 149.17], "radius": 45.5}, "inclusion": False, "version": 1}
    ]
    assert geo["breachReturn"] == [-35.362, 149.165, 80.0]
    assert doc["rallyPoints"]["points"] == [[-35.364, 149.164, 70.0]]
    json.dumps(doc, allow_nan=False)  # strict JSON


def test_reads_a_qgc_style_document():
    doc = {
        "fileType": "Plan",
        "groundStation": "QGroundControl",
        "version": 1,
        "mission": {
            "cruiseSpeed": 15,
            "firmwareType": 3,
            "hoverSpeed": 5,
            "vehicleType": 2,
            "version": 2,
            "plannedHomePosition": [47.3977419, 8.545594, 487.989],
            "items": [
                {
                    "AMSLAltAboveTerrain": None,
                    "Altitude": 50,
                    "AltitudeMode": 1,
                    "autoContinue": True,
                    "command": 22,
                    "doJumpId": 1,
                    "frame": 3,
                    "params": [15, 0, 0, None, 47.3985099, 8.5451002, 50],
                    "type": "SimpleItem",
                },
            ],
        },
        "geoFence": {
            "circles": [{"circle": {"center": [47.39, 8.54], "radius": 30}, "inclusion": True, "version": 1}],
            "polygons": [
                {"inclusion": False, "polygon": [[47.1, 8.1], [47.1, 8.2], [47.2, 8.2]], "version": 1}
            ],
            "version": 2,
        },
        "rallyPoints": {"points": [[47.39, 8.54, 30]], "version": 2},
    }
    plan = plan_from_dict(doc)
    assert plan.home == GeoPoint(47.3977419, 8.545594, 487.989)
    assert [i.seq for i in plan.mission] == [0, 1]
    home, takeoff = plan.mission
    assert (home.command, home.frame, home.alt_m) == (16, 0, 487.989)
    assert takeoff.command == 22 and takeoff.params[0] == 15 and math.isnan(takeoff.params[3])
    assert (takeoff.lat_deg, takeoff.lon_deg, takeoff.alt_m) == (47.3985099, 8.5451002, 50)
    assert [f.command for f in plan.fence] == [5002, 5002, 5002, 5003]
    assert all(f.params[0] == 3 for f in plan.fence[:3]) and plan.fence[3].params[0] == 30
    assert all(f.mission_type == FENCE for f in plan.fence)
    assert plan.rally[0].command == 5100 and plan.rally[0].mission_type == RALLY


def test_do_jump_target_is_mapped_from_do_jump_id_to_seq():
    items = [
        {
            "type": "SimpleItem",
            "command": 16,
            "frame": 3,
            "doJumpId": 10,
            "params": [0, 0, 0, 0, 1.0, 2.0, 30],
        },
        {
            "type": "SimpleItem",
            "command": 16,
            "frame": 3,
            "doJumpId": 20,
            "params": [0, 0, 0, 0, 1.1, 2.0, 30],
        },
        {"type": "SimpleItem", "command": 177, "frame": 2, "doJumpId": 30, "params": [20, 4, 0, 0, 0, 0, 0]},
    ]
    doc = {"fileType": "Plan", "mission": {"items": items, "plannedHomePosition": [1.0, 2.0, 10.0]}}
    plan = plan_from_dict(doc)
    assert plan.mission[3].params[:2] == (2.0, 4)
    items[2]["params"][0] = 99
    with pytest.raises(PlanError, match=r"mission item 2: DO_JUMP target 99"):
        plan_from_dict(doc)


def test_complex_item_is_refused_by_name():
    doc = {
        "fileType": "Plan",
        "mission": {
            "plannedHomePosition": [1, 2, 3],
            "items": [
                {"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 1, 2, 30]},
                {"type": "ComplexItem", "complexItemType": "survey"},
            ],
        },
    }
    with pytest.raises(PlanError, match=r"mission item 1: ComplexItem 'survey'"):
        plan_from_dict(doc)


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda d: d.update(fileType="Mission"), "fileType"),
        (
            lambda d: d["mission"]["items"][0].update(params=[0, 0, 0]),
            r"mission item 0: params must hold exactly 7",
        ),
        (lambda d: d["mission"]["items"][0].pop("command"), r"mission item 0: 'command' is required"),
        (lambda d: d["mission"]["items"][0]["params"].__setitem__(4, "x"), r"mission item 0 param5"),
        (lambda d: d["mission"].pop("plannedHomePosition"), "plannedHomePosition: required"),
        (lambda d: d["mission"].update(plannedHomePosition=[95, 0, 0]), "plannedHomePosition"),
        (
            lambda d: d.update(geoFence={"polygons": [{"polygon": [[1, 2], [3]], "inclusion": False}]}),
            r"geoFence polygon 0 vertex 1",
        ),
        (lambda d: d.update(geoFence={"circles": [{"inclusion": True}]}), r"geoFence circle 0"),
        (lambda d: d.update(rallyPoints={"points": [[1, 2]]}), r"rally point 0"),
    ],
)
def test_malformed_plan_files_are_refused(mutate, match):
    doc = {
        "fileType": "Plan",
        "mission": {
            "plannedHomePosition": [1, 2, 3],
            "items": [{"type": "SimpleItem", "command": 16, "frame": 3, "params": [0, 0, 0, 0, 1, 2, 30]}],
        },
    }
    mutate(doc)
    with pytest.raises(PlanError, match=match):
        plan_from_dict(doc)


def test_not_json_is_a_plan_error():
    with pytest.raises(PlanError, match="not valid JSON"):
        plan_from_json("{nope")


def test_waypoints_round_trip_keeps_every_field():
    plan = sample_plan()
    text = plan_to_waypoints_text(plan)
    lines = text.splitlines()
    assert lines[0] == "QGC WPL 110"
    assert lines[1].split("\t")[:4] == ["0", "0", "0", "16"]  # line 0 is home, AMSL frame
    assert all(len(line.split("\t")) == 12 for line in lines[1:])
    back = plan_from_waypoints_text(text)
    assert same_items(back.mission, plan.mission)
    assert back.home == HOME
    assert back.mission[4].lat_deg == plan.mission[4].lat_deg  # lossless float text
    assert back.fence == [] and back.rally == []


def test_reads_mission_planner_text():
    text = (
        "QGC WPL 110\n"
        "0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.090000\t1\n"
        "1\t0\t3\t22\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t0.00000000\t20.000000\t1\n"
        "2\t0\t3\t16\t0\t0\t0\t0\t-35.361\t149.163\t100\t1\r\n"
    )
    plan = plan_from_waypoints_text(text)
    assert plan.home == GeoPoint(-35.363262, 149.165237, 584.09)
    assert [(i.seq, i.command, i.frame) for i in plan.mission] == [(0, 16, 0), (1, 22, 3), (2, 16, 3)]
    assert plan.mission[0].current and plan.mission[2].alt_m == 100


@pytest.mark.parametrize(
    "text,match",
    [
        ("QGC WPL 100\n", "version"),
        ("hello\n", "header"),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\n", r"line 2: expected 12"),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n2\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1\n",
            r"line 3: index 2",
        ),
        ("QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\tx\t2\t3\t1\n", r"line 2: a field is not a number"),
    ],
)
def test_malformed_waypoints_are_refused(text, match):
    with pytest.raises(PlanError, match=match):
        plan_from_waypoints_text(text)


def test_load_and_save_choose_the_format_by_suffix(tmp_path):
    plan = sample_plan()
    save_plan(plan, tmp_path / "a.plan")
    save_plan(plan, tmp_path / "a.waypoints")
    assert (tmp_path / "a.plan").read_text().lstrip().startswith("{")
    assert (tmp_path / "a.waypoints").read_text().startswith("QGC WPL 110")
    assert load_plan(tmp_path / "a.plan").fence == plan.fence
    assert same_items(load_plan(tmp_path / "a.waypoints").mission, plan.mission)
    with pytest.raises(PlanError, match="unknown plan suffix"):
        save_plan(plan, tmp_path / "a.kml")


def test_plan_requires_consecutive_seqs_and_matching_types():
    with pytest.raises(PlanError, match="mission item 1: seq is 5"):
        Plan(mission=[MissionItem(0, 16), MissionItem(5, 16)])
    with pytest.raises(PlanError, match="fence item 0: mission_type"):
        Plan(fence=[MissionItem(0, 5001, mission_type=MISSION)])


def test_bundled_demo_plan_loads():
    plan = load_plan(DEMO)
    assert plan.home is not None
    positions = [i for i in plan.mission[1:] if i.is_position]
    assert 15 <= len(positions) <= 20
    assert any(i.command == 178 for i in plan.mission) and any(i.command == 206 for i in plan.mission)
    assert {f.command for f in plan.fence} >= {5001, 5002, 5004}
