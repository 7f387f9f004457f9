"""QGC WPL 110 dialects, one small hand-written file each, read with pymavlink's `mavwp` item counts; fence
and rally rows routed to the fence and rally; refusals name the line; what is written loads in pymavlink."""

from __future__ import annotations

import math

import pytest
from pymavlink import mavutil, mavwp
from pymavlink.dialects.v20 import ardupilotmega

from companion.files.plans import Plan, PlanError, load_plan, plan_from_waypoints_text, save_plan, with_home
from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import FENCE, RALLY, MissionItem

HOME_ROW = "0\t1\t0\t16\t0\t0\t0\t0\t-35.363262\t149.165237\t584.0\t1"
ROWS = [
    "1\t0\t3\t22\t15\t0\t0\t0\t0\t0\t30\t1",
    "2\t0\t3\t16\t0\t0\t0\t0\t-35.3612\t149.1652\t50\t1",
    "3\t0\t3\t16\t0\t0\t0\t0\t-35.3602\t149.1662\t50\t1",
    "4\t0\t0\t177\t2\t1\t0\t0\t0\t0\t0\t1",
]


@pytest.fixture
def mavlink2(monkeypatch):
    """pymavlink's fence and rally loaders want MAVLink 2 (MAVLINK20 set before mavutil was imported)."""
    monkeypatch.setenv("MAVLINK20", "1")
    monkeypatch.setattr(mavutil, "mavlink", ardupilotmega)


def wpl(*rows: str, crlf: bool = False) -> str:
    end = "\r\n" if crlf else "\n"
    return end.join(["QGC WPL 110", *rows]) + end


def write(tmp_path, text: str, name: str = "m.waypoints"):
    path = tmp_path / name
    path.write_bytes(text.encode())
    return path


def pymavlink_count(path, loader=mavwp.MAVWPLoader) -> int:
    w = loader()
    w.load(str(path))
    return w.count()


def test_plain_mission_planner_file(tmp_path):
    path = write(tmp_path, wpl(HOME_ROW, *ROWS, crlf=True))
    plan = load_plan(path)
    assert len(plan.mission) == pymavlink_count(path) == 5
    assert plan.home == GeoPoint(-35.363262, 149.165237, 584.0)
    assert plan.mission[4].params[0] == 2.0 and not plan.notes


def test_space_and_mixed_separators(tmp_path):
    rows = [HOME_ROW.replace("\t", "    "), ROWS[0].replace("\t", " \t "), *ROWS[1:]]
    path = write(tmp_path, wpl(*rows))
    plan = load_plan(path)
    assert len(plan.mission) == pymavlink_count(path) == 5
    assert plan.mission[1].params[0] == 15.0
    assert any("separated by spaces" in n for n in plan.notes)


def test_comment_and_blank_lines(tmp_path):
    path = write(tmp_path, wpl("# home", HOME_ROW, "", "# takeoff", ROWS[0], "#", *ROWS[1:]))
    plan = load_plan(path)
    assert len(plan.mission) == pymavlink_count(path) == 5


def test_current_column_holding_the_row_number():
    rows = [HOME_ROW.replace("0\t1\t", "0\t0\t", 1)] + [r.replace("\t0\t", f"\t{r[0]}\t", 1) for r in ROWS]
    plan = plan_from_waypoints_text(wpl(*rows))
    assert not any(it.current for it in plan.mission)
    assert any("current column holds each row's number" in n for n in plan.notes)
    bad = [HOME_ROW, ROWS[0].replace("\t0\t", "\t7\t", 1)]
    with pytest.raises(PlanError, match=r"waypoints line 3: current must be 0 or 1 .* got 7"):
        plan_from_waypoints_text(wpl(*bad))


def test_rows_numbered_from_1_without_a_home_row(tmp_path):
    path = write(tmp_path, wpl(*ROWS))
    plan = load_plan(path)
    assert plan.home is None
    assert len(plan.mission_without_home) == pymavlink_count(path) == 4
    assert (plan.mission[0].lat_deg, plan.mission[0].alt_m) == (-35.3612, 0.0)  # the placeholder
    assert plan.mission[4].params[0] == 2.0  # the DO_JUMP still points at row 2
    assert any("no home row" in n for n in plan.notes)


def test_several_missions_concatenated(tmp_path):
    second = ["0\t0\t0\t16\t0\t0\t0\t0\t-35.37\t149.17\t600\t1", *ROWS]
    path = write(tmp_path, wpl(HOME_ROW, *ROWS[:3], *second))
    plan = load_plan(path)
    assert len(plan.mission) == pymavlink_count(path) == 9
    assert [it.seq for it in plan.mission] == list(range(9))
    assert plan.mission[8].params[0] == 6.0  # the second mission's "DO_JUMP 2" is its row 2, now seq 6
    assert any("numbering restarts at 0" in n for n in plan.notes)
    assert any("DO_JUMP target 2" in n and "seq 6" in n for n in plan.notes)


def test_command_0_home_row_reads_as_waypoint_like_pymavlink():
    plan = plan_from_waypoints_text(wpl(HOME_ROW.replace("\t16\t", "\t0\t", 1), *ROWS))
    assert plan.mission[0].command == 16


def test_fence_and_rally_rows_go_to_the_fence_and_rally(tmp_path, mavlink2):
    fence_rows = [
        f"{i}\t0\t0\t5001\t3\t0\t0\t0\t{lat}\t{lon}\t0\t0"
        for i, (lat, lon) in enumerate([(1.0, 2.0), (1.0, 2.01), (1.01, 2.01)])
    ]
    fence_rows.append("3\t0\t0\t5004\t20\t0\t0\t0\t1.005\t2.005\t0\t0")
    path = write(tmp_path, wpl(*fence_rows), "fence.txt")
    plan = load_plan(path)
    assert plan.mission == [] and plan.home is None
    assert [f.command for f in plan.fence] == [5001, 5001, 5001, 5004]
    assert all(f.mission_type == FENCE for f in plan.fence)
    assert len(plan.fence) == pymavlink_count(path, mavwp.MissionItemProtocol_Fence)
    rally_rows = ["0\t0\t0\t5100\t0\t0\t0\t0\t1.0\t2.0\t30\t0", "1\t0\t0\t5100\t0\t0\t0\t0\t1.1\t2.1\t40\t0"]
    path = write(tmp_path, wpl(*rally_rows), "rally.txt")
    plan = load_plan(path)
    assert [r.alt_m for r in plan.rally] == [30, 40] and all(r.mission_type == RALLY for r in plan.rally)
    assert len(plan.rally) == pymavlink_count(path, mavwp.MissionItemProtocol_Rally)
    mixed = load_plan(write(tmp_path, wpl(HOME_ROW, "1\t0\t3\t5001\t3\t0\t0\t0\t1\t2\t0\t1")))
    assert len(mixed.mission) == 1 and len(mixed.fence) == 1
    assert any("fence commands" in n for n in mixed.notes)


def test_closed_ring_fence_polygon_is_explained():
    verts = [(1.0, 2.0), (1.0, 2.01), (1.01, 2.01), (1.0, 2.0)]
    rows = [f"{i}\t0\t0\t5001\t4\t0\t0\t0\t{lat}\t{lon}\t0\t0" for i, (lat, lon) in enumerate(verts)]
    plan = plan_from_waypoints_text(wpl(*rows))
    assert len(plan.fence) == 4  # kept as the vehicle would store it
    assert any("line 5: the polygon from line 2 repeats its first vertex" in n for n in plan.notes)


@pytest.mark.parametrize(
    "rows,match",
    [
        ([HOME_ROW, "1\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3"], r"waypoints line 3: expected 12 fields"),
        ([HOME_ROW, "3\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1"], r"waypoints line 3: index 3 should be 1"),
        (["5\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t1"], r"waypoints line 2: index 5: the first row is numbered 0"),
        ([HOME_ROW, "1\t0\t3\tx\t0\t0\t0\t0\t1\t2\t3\t1"], r"line 3: a field is not a number: command 'x'"),
        (
            [HOME_ROW, "1\t0\t3\t16\t0\t0\t0\t0\t1\tinf\t3\t1"],
            r"line 3: latitude, longitude and altitude must be finite",
        ),
        ([HOME_ROW, "1\t0\t3\t16\t0\t0\t0\t0\t1\t2\t3\t4"], r"line 3: autocontinue must be 0 or 1"),
    ],
)
def test_refusals_name_the_line_and_the_rule(rows, match):
    with pytest.raises(PlanError, match=match):
        plan_from_waypoints_text(wpl(*rows))


def test_header_rules(tmp_path):
    with pytest.raises(PlanError, match=r"m.waypoints: waypoints line 1: version '100' is not supported"):
        load_plan(write(tmp_path, "QGC WPL 100\n"))
    with pytest.raises(PlanError, match=r"first line must be the header 'QGC WPL 110'"):
        load_plan(write(tmp_path, HOME_ROW + "\n"))
    with pytest.raises(PlanError, match=r"m.waypoints: waypoints: the file is empty"):
        load_plan(write(tmp_path, ""))


def sample_mission() -> list[MissionItem]:
    home = GeoPoint(-35.3632621, 149.1652374, 584.09)
    return with_home(
        home,
        [
            MissionItem(0, 22, 3, (15.0, 0.0, 0.0, math.nan), 0.0, 0.0, 30.0),
            MissionItem(0, 16, 3, (0.0, 2.0, 0.0, 0.0), -35.3612345678, 149.1671234567, 50.0),
            MissionItem(0, 178, 2, (0.0, 12.5, -1.0, 0.0)),
            MissionItem(0, 177, 2, (2.0, 3.0, 0.0, 0.0)),
        ],
    )


def test_written_waypoints_load_in_pymavlink_with_every_field(tmp_path):
    mission = sample_mission()
    save_plan(Plan(home=None, mission=mission), tmp_path / "out.waypoints")
    loader = mavwp.MAVWPLoader()
    assert loader.load(str(tmp_path / "out.waypoints")) == len(mission)
    for ours, theirs in zip(mission, loader.wpoints):
        assert (theirs.seq, theirs.frame, theirs.command) == (ours.seq, ours.frame, ours.command)
        assert (theirs.x, theirs.y, theirs.z) == (ours.lat_deg, ours.lon_deg, ours.alt_m)
        for a, b in zip((theirs.param1, theirs.param2, theirs.param3, theirs.param4), ours.params):
            assert a == b or (math.isnan(a) and math.isnan(b))
    back = load_plan(tmp_path / "out.waypoints")
    assert all(a.same_as(b) for a, b in zip(back.mission, mission))


def test_written_fence_and_rally_waypoints_load_in_pymavlink(tmp_path, mavlink2):
    fence = [
        MissionItem(i, 5001, 0, (3.0, 0, 0, 0), lat, lon, mission_type=FENCE)
        for i, (lat, lon) in enumerate([(1.0, 2.0), (1.0, 2.01), (1.01, 2.01)])
    ]
    fence.append(MissionItem(3, 5000, 3, lat_deg=1.005, lon_deg=2.005, alt_m=20, mission_type=FENCE))
    save_plan(Plan(fence=fence), tmp_path / "fence.waypoints")
    loader = mavwp.MissionItemProtocol_Fence()
    loader.load(str(tmp_path / "fence.waypoints"))
    assert [w.command for w in loader.wpoints] == [5001, 5001, 5001, 5000]
    assert load_plan(tmp_path / "fence.waypoints").fence == fence
    rally = [MissionItem(0, 5100, 3, lat_deg=1.0, lon_deg=2.0, alt_m=30, mission_type=RALLY)]
    save_plan(Plan(rally=rally), tmp_path / "rally.waypoints")
    loader = mavwp.MissionItemProtocol_Rally()
    loader.load(str(tmp_path / "rally.waypoints"))
    assert [w.command for w in loader.wpoints] == [5100]
    assert load_plan(tmp_path / "rally.waypoints").rally == rally
