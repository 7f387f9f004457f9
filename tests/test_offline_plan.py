"""`companion plan FILE --out OUT`: offline planning of a mission file, judged with shapely from the written file.

The route is read back from OUT with `load_plan` and measured in a local ENU
frame (companion/geo/geodesy.py) against the input file's fence with
shapely, not with the planner's geometry: every segment between
consecutive position items keeps the margin from every exclusion zone and
stays inside the inclusion fence by it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from companion.cli.main import main
from companion.files.plans import Plan, load_plan
from companion.geo.geodesy import GeoPoint, enu_to_horizontal, horizontal_to_enu
from companion.mavlink.command_ids import CMD_RTL, TAKEOFF_COMMANDS
from companion.mavlink.items import MissionItem

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
TOL_M = 0.05  # the 1e-7 degree grid of a .plan's coordinates, and float rounding
WAYPOINT, TAKEOFF, RTL = 16, 22, 20
POLY_INCL, POLY_EXCL, CIRCLE_INCL, CIRCLE_EXCL = 5001, 5002, 5003, 5004


# ---------------------------------------------------------------- building files


def ll(east: float, north: float, home: GeoPoint = HOME) -> list[float]:
    lat, lon = enu_to_horizontal(east, north, home)
    return [float(lat), float(lon)]


def item(command: int, east: float | None = None, north: float | None = None, alt: float = 30.0) -> dict:
    lat, lon = ll(east, north) if east is not None and north is not None else (0.0, 0.0)
    frame = 2 if command == RTL else 3
    return {
        "autoContinue": True,
        "command": command,
        "frame": frame,
        "params": [0, 0, 0, 0, lat, lon, alt],
        "type": "SimpleItem",
    }


def square(e0: float, n0: float, e1: float, n1: float) -> list[list[float]]:
    return [ll(e0, n0), ll(e1, n0), ll(e1, n1), ll(e0, n1)]


def plan_doc(
    items: list[dict],
    polygons: list[tuple[bool, list[list[float]]]] = (),  # type: ignore[assignment]
    circles: list[tuple[bool, tuple[float, float], float]] = (),  # type: ignore[assignment]
    rally: list[list[float]] = (),  # type: ignore[assignment]
    firmware: int | None = 3,
    vehicle: int | None = 2,
    home: GeoPoint | None = HOME,
) -> dict[str, Any]:
    mission: dict[str, Any] = {
        "version": 2,
        "items": [dict(it, doJumpId=k + 1) for k, it in enumerate(items)],
        "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m] if home else None,
        "cruiseSpeed": 15,
        "hoverSpeed": 5,
    }
    if firmware is not None:
        mission["firmwareType"] = firmware
    if vehicle is not None:
        mission["vehicleType"] = vehicle
    return {
        "fileType": "Plan",
        "groundStation": "QGroundControl",
        "version": 1,
        "mission": mission,
        "geoFence": {
            "version": 2,
            "polygons": [{"version": 1, "inclusion": inc, "polygon": verts} for inc, verts in polygons],
            "circles": [
                {"version": 1, "inclusion": inc, "circle": {"center": ll(*c), "radius": r}}
                for inc, c, r in circles
            ],
        },
        "rallyPoints": {"version": 2, "points": [[*ll(*p[:2]), p[2]] for p in rally]},
    }


def write(tmp_path: Path, doc: dict, name: str = "mission.plan") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(doc, indent=1))
    return path


def survey() -> list[dict]:
    """Take off, north across the box zone (260..340 m north), east, home."""
    return [
        item(TAKEOFF, alt=30),
        item(WAYPOINT, 0, 100),
        item(WAYPOINT, 0, 500),
        item(WAYPOINT, 150, 500),
        item(RTL, alt=0),
    ]


BOX = (False, square(-30, 260, 50, 340))  # west of the route is the shorter way round: no tie
FIELD = (True, square(-300, -100, 300, 700))


def run(argv: list[str], capsys) -> tuple[int, list[str], list[str]]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out.splitlines(), err.splitlines()


# ---------------------------------------------------------------- independent geometry


def zones_enu(fence: list[MissionItem], home: GeoPoint) -> tuple[list, list]:
    """(exclusion shapes, inclusion shapes) in ENU metres, from the fence items alone."""
    excl, incl = [], []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (POLY_INCL, POLY_EXCL):
            n = int(it.params[0])
            run_ = fence[i : i + n]
            e, nn = horizontal_to_enu([v.lat_deg for v in run_], [v.lon_deg for v in run_], home)
            (incl if it.command == POLY_INCL else excl).append(ShapelyPolygon(list(zip(e, nn))))
            i += n
            continue
        if it.command in (CIRCLE_INCL, CIRCLE_EXCL):
            e, nn = horizontal_to_enu(it.lat_deg, it.lon_deg, home)
            disk = Point(float(e), float(nn)).buffer(it.params[0], quad_segs=256)
            (incl if it.command == CIRCLE_INCL else excl).append(disk)
        i += 1
    return excl, incl


def route_xy(mission: list[MissionItem], home: GeoPoint) -> list[tuple[int, tuple[float, float]]]:
    """(seq, east/north) of the route as flown: home, each position item (0, 0: where the vehicle is), the
    way home after an RTL. A takeoff climbs where the vehicle stands."""
    here = (0.0, 0.0)
    out = [(0, here)]
    for it in mission[1:]:
        if it.command == CMD_RTL:
            here = (0.0, 0.0)
        elif (
            not it.is_position or (it.lat_deg == 0.0 and it.lon_deg == 0.0) or it.command in TAKEOFF_COMMANDS
        ):
            continue
        else:
            e, n = horizontal_to_enu(it.lat_deg, it.lon_deg, home)
            here = (float(e), float(n))
        out.append((it.seq, here))
    return out


def route_clearance(mission: list[MissionItem], fence: list[MissionItem], home: GeoPoint) -> float:
    """The least distance of every route segment to an exclusion zone, or to the inclusion fence's edge from
    inside (negative: the segment enters a zone or leaves the fence)."""
    excl, incl = zones_enu(fence, home)
    least = math.inf
    points = route_xy(mission, home)
    for (_, a), (_, b) in zip(points, points[1:]):
        seg = LineString([a, b]) if math.dist(a, b) > 1e-6 else Point(a)
        for zone in excl:
            least = min(
                least, seg.distance(zone) if not seg.intersects(zone) else -seg.intersection(zone).length
            )
        for zone in incl:
            least = min(least, zone.exterior.distance(seg) if zone.contains(seg) else -1.0)
    return least


def non_position(mission: list[MissionItem]) -> list[tuple[int, tuple[float, ...]]]:
    return [(it.command, it.params) for it in mission[1:] if not it.is_position]


# ---------------------------------------------------------------- planned round the zone


@pytest.mark.parametrize("profile", ["copter", "plane"])
def test_a_mission_across_a_zone_is_planned_round_it_with_the_margin(tmp_path, capsys, profile):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD], rally=[[200, 0, 40]]))
    out = tmp_path / "planned.plan"
    code, lines, err = run(["plan", src, "--out", out, "--profile", profile], capsys)
    assert code == 0, err
    original, planned = load_plan(src), load_plan(out)
    assert route_clearance(original.mission, original.fence, HOME) < 0  # the straight route crosses the box
    assert route_clearance(planned.mission, original.fence, HOME) >= 5.0 - TOL_M
    assert len(planned.mission) > len(original.mission)
    assert non_position(planned.mission) == non_position(original.mission)  # takeoff and RTL kept, in order
    assert planned.fence == original.fence and planned.rally == original.rally
    assert planned.home == original.home
    assert lines[0].startswith("geoplan: ") and "wp added, 1 zones avoided" in lines[0]
    closest = next(line for line in lines if line.startswith("closest approach:"))
    assert float(closest.split()[2]) >= 5.0 - TOL_M and "(margin 5 m)" in closest
    assert lines[-1] == f"written: {out}"


def test_the_margin_option_and_a_parameter_files_fence_margin(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX]))
    out = tmp_path / "wide.plan"
    assert run(["plan", src, "--out", out, "--margin", "15"], capsys)[0] == 0
    assert route_clearance(load_plan(out).mission, load_plan(src).fence, HOME) >= 15.0 - TOL_M
    params = tmp_path / "copter.param"
    params.write_text("WPNAV_SPEED,800\nWPNAV_ACCEL,200\nFENCE_MARGIN,25\n")
    code, lines, _ = run(["plan", src, "--out", out, "--params", params, "--margin", "3"], capsys)
    assert code == 0 and "clearance 25.0 m" in next(line for line in lines if line.startswith("limits:"))
    assert route_clearance(load_plan(out).mission, load_plan(src).fence, HOME) >= 25.0 - TOL_M


def test_circles_and_an_inclusion_fence(tmp_path, capsys):
    doc = plan_doc(survey(), polygons=[FIELD], circles=[(False, (0, 300), 45.0), (True, (0, 250), 480.0)])
    src = write(tmp_path, doc)
    out = tmp_path / "planned.plan"
    code, _, err = run(["plan", src, "--out", out], capsys)
    assert code == 0, err
    assert route_clearance(load_plan(out).mission, load_plan(src).fence, HOME) >= 5.0 - TOL_M


def test_a_clear_mission_is_written_unchanged(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[(False, square(300, 260, 380, 340))]))
    out = tmp_path / "same.plan"
    code, lines, _ = run(["plan", src, "--out", out], capsys)
    assert code == 0 and lines[0] == "geoplan: mission clear of fence, unchanged"
    assert load_plan(out).mission == load_plan(src).mission


def test_the_same_planner_as_plan_once(tmp_path, capsys):
    """The service's plan of the same Snapshot (as a vehicle with the profile's parameters gives it) is
    the mission `companion plan` writes, and its report is the line printed first."""
    from companion.mavlink.heartbeat import Autopilot
    from companion.planning.offline import profile_params
    from companion.service import report
    from companion.service.config import ServiceConfig
    from companion.service.service import plan_vehicle
    from companion.service.snapshot import Snapshot

    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD]))
    out = tmp_path / "planned.plan"
    code, lines, _ = run(["plan", src, "--out", out, "--profile", "copter"], capsys)
    assert code == 0
    plan = load_plan(src)
    snap = Snapshot(Autopilot(1, 1, 3, 2), profile_params("copter"), HOME, plan.fence, plan.mission)
    planned = plan_vehicle(snap, ServiceConfig())
    assert lines[0] == report.planned(planned.summary, uploaded=False).text
    assert lines[1] == report.planned(planned.summary, uploaded=False).log
    got = load_plan(out).mission
    assert [(it.command, round(it.lat_deg, 7), round(it.lon_deg, 7), it.alt_m) for it in got] == [
        (it.command, round(it.lat_deg, 7), round(it.lon_deg, 7), it.alt_m) for it in planned.mission.items
    ]


async def test_plan_once_on_the_simulated_vehicle_writes_the_same_mission(tmp_path, capsys):
    """plan-once --dry-run against the simulated ArduCopter (its own fence set-up off) and `companion plan
    --profile copter` on the same file write the same mission."""
    from dataclasses import replace

    from companion.mavlink.mission import MissionType
    from companion.service.config import ConnectionConfig, ServiceConfig
    from companion.service.service import PassStatus, plan_once
    from companion.sim import SimConfig, SimVehicle

    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD]))
    plan = load_plan(src)
    sim = SimVehicle(SimConfig(profile="copter", home=HOME))
    sim.set_param("FENCE_TYPE", 0)  # the profile leaves the vehicle's own circle and ceiling out
    sim.set_plan(MissionType.FENCE, plan.fence)
    sim.set_plan(MissionType.MISSION, plan.mission)
    await sim.start("udpin:127.0.0.1:0")
    try:
        assert sim.address is not None
        cfg = ServiceConfig(
            connection=ConnectionConfig(url=f"udpout:127.0.0.1:{sim.address[1]}", heartbeat_timeout_s=5)
        )
        cfg = replace(cfg, backup=replace(cfg.backup, dir=str(tmp_path / "backups")))
        result = await plan_once(cfg, dry_run=True, out_plan=tmp_path / "once.plan")
    finally:
        await sim.stop()
    assert result.status is PassStatus.DRY_RUN, result.report.log
    from companion.cli.main import parse_args

    args = parse_args(["plan", str(src), "--out", str(tmp_path / "offline.plan"), "--profile", "copter"])
    code = await args.handler(args)  # main's asyncio.run cannot nest in the test's loop
    lines = capsys.readouterr().out.splitlines()
    assert code == 0 and lines[0] == result.report.text
    once, offline = load_plan(tmp_path / "once.plan").mission, load_plan(tmp_path / "offline.plan").mission
    assert [(it.command, round(it.lat_deg, 7), round(it.lon_deg, 7)) for it in once] == [
        (it.command, round(it.lat_deg, 7), round(it.lon_deg, 7)) for it in offline
    ]


# ---------------------------------------------------------------- refused in one line


def assert_one_line_refusal(code: int, lines: list[str], err: list[str], *needles: str) -> None:
    assert code == 1
    assert lines == []
    assert len(err) == 1, err
    assert err[0].startswith("companion plan: error: ")
    for needle in needles:
        assert needle in err[0], err[0]


def test_a_waypoint_inside_a_zone_is_refused_in_one_line(tmp_path, capsys):
    items = [item(TAKEOFF), item(WAYPOINT, 0, 100), item(WAYPOINT, 0, 300), item(WAYPOINT, 0, 500)]
    src = write(tmp_path, plan_doc(items, polygons=[BOX]))
    out = tmp_path / "never.plan"
    code, lines, err = run(["plan", src, "--out", out], capsys)
    assert_one_line_refusal(
        code, lines, err, "mission.plan: not planned: leg from seq 2 to seq 3", "inside exclusion polygon"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "doc, extra, needles",
    [
        (plan_doc(survey()), [], ["holds no fence zone"]),
        (plan_doc([], polygons=[BOX]), [], ["holds no mission items"]),
        (plan_doc(survey(), polygons=[BOX]), ["--home", "1,2"], ["--home '1,2': expected LAT,LON,ALT"]),
        (plan_doc(survey(), polygons=[BOX]), ["--home", "north,2,3"], ["--home 'north,2,3'"]),
        (plan_doc(survey(), polygons=[BOX]), ["--home", "95,0,0"], ["latitude out of [-90, 90]"]),
        (plan_doc(survey(), polygons=[BOX], home=GeoPoint(0, 0, 0)), [], ["no home position", "--home"]),
        (plan_doc(survey(), polygons=[BOX]), ["--r1", "-3"], ["limits.r1_m"]),
        (plan_doc(survey(), polygons=[BOX]), ["--margin", "400"], ["not planned: leg from seq 1 to seq 2"]),
    ],
)
def test_refusals_are_one_line_naming_the_reason(tmp_path, capsys, doc, extra, needles):
    src = write(tmp_path, doc)
    code, lines, err = run(["plan", src, "--out", tmp_path / "o.plan", *extra], capsys)
    assert_one_line_refusal(code, lines, err, *needles)
    assert not (tmp_path / "o.plan").exists()


def test_unreadable_files_are_one_line(tmp_path, capsys):
    bad = tmp_path / "broken.plan"
    bad.write_text('{"fileType": "Plan", "version": 1, "mission": {')
    assert_one_line_refusal(
        *run(["plan", bad, "--out", tmp_path / "o.plan"], capsys), "broken.plan: plan: not valid JSON"
    )
    absent = tmp_path / "absent.plan"
    assert_one_line_refusal(
        *run(["plan", absent, "--out", tmp_path / "o.plan"], capsys), "absent.plan: cannot read"
    )
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX]))
    params = tmp_path / "vehicle.param"
    params.write_text("WPNAV_SPEED,1000\nWPNAV_ACCEL 250 300\n")
    code, lines, err = run(["plan", src, "--out", tmp_path / "o.plan", "--params", params], capsys)
    assert_one_line_refusal(code, lines, err, "vehicle.param line 2: expected NAME,VALUE")
    params.write_text("FRAME_CLASS,1\n")  # no speed: the limits name the parameter
    code, lines, err = run(["plan", src, "--out", tmp_path / "o.plan", "--params", params], capsys)
    assert_one_line_refusal(
        code, lines, err, "not planned: limits: speed: parameter WP_SPD or WPNAV_SPEED is missing"
    )


def test_the_input_is_never_overwritten(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX]))
    before = src.read_text()
    code, lines, err = run(["plan", src, "--out", tmp_path / "." / "mission.plan"], capsys)
    assert_one_line_refusal(code, lines, err, "is the input file")
    assert src.read_text() == before


def test_a_waypoints_file_has_no_fence_to_plan_round(tmp_path, capsys):
    path = tmp_path / "mission.waypoints"
    h = HOME
    path.write_text(
        "QGC WPL 110\n"
        f"0\t1\t0\t16\t0\t0\t0\t0\t{h.lat_deg}\t{h.lon_deg}\t{h.alt_m}\t1\n"
        f"1\t0\t3\t16\t0\t0\t0\t0\t{ll(0, 300)[0]}\t{ll(0, 300)[1]}\t30\t1\n"
    )
    assert_one_line_refusal(*run(["plan", path, "--out", tmp_path / "o.plan"], capsys), "holds no fence zone")


def test_out_and_file_are_required(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["plan", "mission.plan"])
    assert exit_.value.code == 2 and "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:
        main(["plan", "m.plan", "--out", "o.plan", "--params", "p.param", "--profile", "plane"])
    assert exit_.value.code == 2 and "not allowed with" in capsys.readouterr().err


# ---------------------------------------------------------------- where the limits come from


def limits_line(lines: list[str]) -> str:
    return next(line for line in lines if line.startswith("limits:"))


def test_a_parameter_file_and_a_profile_give_different_limits(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD], vehicle=1))
    out = tmp_path / "planned.plan"
    code, lines, _ = run(["plan", src, "--out", out, "--profile", "plane"], capsys)
    # 22 m/s at 45 deg: 49.3 m, raised to WP_LOITER_RAD 60 m; R2 = 22^2 / TECS_VERT_ACC 7
    assert code == 0 and limits_line(lines).startswith(
        "limits: R1 60.0 m, R2 69.1 m, speed 22.0 m/s (arduplane)"
    )
    params = tmp_path / "plane.param"
    params.write_text("AIRSPEED_CRUISE,25\nROLL_LIMIT_DEG,30\nWP_LOITER_RAD,40\nTECS_VERT_ACC,5\n")
    code, lines, err = run(["plan", src, "--out", out, "--params", params], capsys)
    r1 = 25.0**2 / (9.80665 * math.tan(math.radians(30)))  # 110.4 m
    assert code == 0, err
    assert limits_line(lines).startswith(f"limits: R1 {r1:.1f} m, R2 125.0 m, speed 25.0 m/s (arduplane)")
    assert "--params plane.param (4 parameters, ArduPilot fixed_wing)" in limits_line(lines)
    assert route_clearance(load_plan(out).mission, load_plan(src).fence, HOME) >= 5.0 - TOL_M


@pytest.mark.parametrize(
    "firmware, vehicle, kind, note",
    [
        (3, 1, "arduplane", "the file's vehicleType 1 (fixed_wing)"),
        (3, 20, "arduplane", "the file's vehicleType 20 (vtol"),
        (3, 2, "arducopter", "the file's vehicleType 2 (quadrotor)"),
        (3, None, "arducopter", "the file's vehicleType 0 (generic)"),
        (None, None, "arducopter", "the file's vehicleType 0 (generic)"),
        (12, 2, "arducopter", "the file names PX4: give --params"),
    ],
)
def test_with_neither_the_file_picks_the_profile(tmp_path, capsys, firmware, vehicle, kind, note):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD], firmware=firmware, vehicle=vehicle))
    out = tmp_path / "planned.plan"
    code, lines, err = run(["plan", src, "--out", out], capsys)
    assert code == 0, err
    assert f"({kind})" in limits_line(lines) and note in limits_line(lines)
    written = json.loads(out.read_text())["mission"]
    assert written["firmwareType"] == (3 if firmware is None else firmware)  # the file's, kept
    assert written["vehicleType"] == (0 if vehicle is None else vehicle)


def test_px4_parameters_plan_with_px4s_rules(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD], firmware=12))
    params = tmp_path / "px4.params"
    params.write_text(
        "# Vehicle-Id Component-Id Name Value Type\n"
        "1\t1\tMAV_TYPE\t2\t6\n1\t1\tMPC_XY_CRUISE\t5.0\t9\n1\t1\tMPC_ACC_HOR\t3.0\t9\n"
        "1\t1\tMPC_ACC_UP_MAX\t4.0\t9\n1\t1\tMPC_ACC_DOWN_MAX\t3.0\t9\n1\t1\tNAV_ACC_RAD\t2.0\t9\n"
    )
    out = tmp_path / "planned.plan"
    code, lines, err = run(["plan", src, "--out", out, "--params", params], capsys)
    assert code == 0, err
    assert limits_line(lines).startswith("limits: R1 8.3 m, R2 8.3 m, speed 5.0 m/s (px4_multicopter)")
    assert route_clearance(load_plan(out).mission, load_plan(src).fence, HOME) >= 5.0 - TOL_M


# ---------------------------------------------------------------- what is written


def test_the_plan_written_has_qgcs_version_fields(tmp_path, capsys):
    src = write(
        tmp_path,
        plan_doc(survey(), polygons=[BOX, FIELD], circles=[(False, (200, 200), 30)], rally=[[100, 0, 50]]),
    )
    out = tmp_path / "planned.plan"
    assert run(["plan", src, "--out", out], capsys)[0] == 0
    doc = json.loads(out.read_text())
    assert (doc["fileType"], doc["version"]) == ("Plan", 1)
    assert (
        doc["mission"]["version"] == 2
        and doc["geoFence"]["version"] == 2
        and doc["rallyPoints"]["version"] == 2
    )
    assert doc["mission"]["plannedHomePosition"] == [HOME.lat_deg, HOME.lon_deg, HOME.alt_m]
    assert (doc["mission"]["cruiseSpeed"], doc["mission"]["hoverSpeed"]) == (15, 5)
    assert all(it["type"] == "SimpleItem" and len(it["params"]) == 7 for it in doc["mission"]["items"])
    assert [it["doJumpId"] for it in doc["mission"]["items"]] == list(
        range(1, len(doc["mission"]["items"]) + 1)
    )
    assert len(doc["geoFence"]["polygons"]) == 2 and len(doc["geoFence"]["circles"]) == 1
    assert all(p["version"] == 1 for p in doc["geoFence"]["polygons"] + doc["geoFence"]["circles"])
    assert len(doc["rallyPoints"]["points"]) == 1


def test_a_waypoints_output_loads_in_pymavlink(tmp_path, capsys):
    from pymavlink import mavwp

    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD]))
    out = tmp_path / "planned.waypoints"
    code, lines, _ = run(["plan", src, "--out", out], capsys)
    assert code == 0 and lines[-1] == f"written: {out} (mission only: a .waypoints holds no fence or rally)"
    loader = mavwp.MAVWPLoader()
    mission = load_plan(out).mission
    assert loader.load(str(out)) == len(mission)
    theirs = [
        (w.seq, w.command, round(w.x, 7), round(w.y, 7), w.z)
        for w in (loader.wp(i) for i in range(loader.count()))
    ]
    assert theirs == [
        (it.seq, it.command, round(it.lat_deg, 7), round(it.lon_deg, 7), it.alt_m) for it in mission
    ]
    assert route_clearance(mission, load_plan(src).fence, HOME) >= 5.0 - TOL_M


def test_home_option_moves_the_mission_home(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD]))
    out = tmp_path / "planned.plan"
    code, _, err = run(["plan", src, "--out", out, f"--home={ll(0, -20)[0]},{ll(0, -20)[1]},590"], capsys)
    assert code == 0, err
    got = load_plan(out)
    assert got.home is not None and got.home.alt_m == 590.0 and got.mission[0].alt_m == 590.0
    assert math.dist(horizontal_to_enu(got.home.lat_deg, got.home.lon_deg, HOME), (0, -20)) < 0.01
    assert route_clearance(got.mission, got.fence, got.home) >= 5.0 - TOL_M


def test_png_picture(tmp_path, capsys):
    src = write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD]))
    png = tmp_path / "pictures" / "planned.png"
    code, lines, _ = run(["plan", src, "--out", tmp_path / "p.plan", "--png", png], capsys)
    assert code == 0 and lines[-1] == f"picture: {png}"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_profile_limits_are_the_documented_ones():
    """docs/offline-plan.md states the profiles' limits: copter 10 m/s, R1 = R2 = 40 m; plane 22 m/s, R1 60 m."""
    from companion.planning.limits import VehicleKind, derive_limits
    from companion.planning.offline import profile_params

    copter = derive_limits(VehicleKind.ARDUCOPTER, profile_params("copter"))
    plane = derive_limits(VehicleKind.ARDUPLANE, profile_params("plane"))
    assert (copter.speed_ms, copter.r1_m, copter.r2_m) == (10.0, 40.0, 40.0)
    assert (plane.speed_ms, plane.r1_m, round(plane.r2_m, 1)) == (22.0, 60.0, 69.1)
    assert not any(name.startswith("FENCE_") for name in profile_params("copter") | profile_params("plane"))


def test_library_result_keeps_the_input(tmp_path):
    """`plan_offline` without the command line: the plan to write keeps the file's fence, rally and types."""
    from companion.planning.offline import from_profile, plan_offline

    plan = load_plan(
        write(tmp_path, plan_doc(survey(), polygons=[BOX, FIELD], rally=[[100, 0, 50]], vehicle=1))
    )
    result = plan_offline(plan, from_profile("plane", plan, chosen=True))
    assert isinstance(result.plan, Plan)
    assert (result.plan.fence, result.plan.rally) == (plan.fence, plan.rally)
    assert (result.plan.firmware_type, result.plan.vehicle_type) == (3, 1)
    assert result.approach.closest_m >= result.planned.world.clearance_m - TOL_M
