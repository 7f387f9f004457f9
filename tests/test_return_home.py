"""The way home: the RTL's return altitude per autopilot, the planned return leg, and where the
autopilot's own straight return (from anywhere on the route) would cross a zone."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from shapely.geometry import LineString, Point, Polygon

from companion.files.plans import with_home
from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import enu_to_horizontal, horizontal_to_enu
from companion.geo.track import segments_break
from companion.mavlink.items import FENCE, MissionItem
from companion.planning import return_home
from companion.planning.limits import VehicleKind
from companion.planning.mission import Leg, LegFailure, MissionPlanError, plan_mission
from companion.planning.return_home import ReturnSettings, check_returns, return_settings
from companion.service import report
from tests.route_items import HOME, circle

AMSL, REL = mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH


def polygon(vertices, inclusion=False):
    cmd = (
        mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION
        if inclusion
        else mavlink.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION
    )
    out = []
    for x, y in vertices:
        lat, lon = enu_to_horizontal(x, y, HOME)
        out.append(
            MissionItem(
                0, cmd, 0, (float(len(vertices)), 0, 0, 0), float(lat), float(lon), 0.0, mission_type=FENCE
            )
        )
    return out


def world_of(*zones, margin=5.0):
    items = [it for zone in zones for it in zone]
    return fence_to_world([it.with_seq(i) for i, it in enumerate(items)], HOME, {}, margin)


SQUARE = [(100, -50), (200, -50), (200, 50), (100, 50)]


def at(x, y, z, frame=REL, cmd=mavlink.MAV_CMD_NAV_WAYPOINT):
    lat, lon = enu_to_horizontal(x, y, HOME)
    alt = z + HOME.alt_m if frame == AMSL else z
    return MissionItem(0, cmd, frame, (0, 0, 0, 0), float(lat), float(lon), alt)


def rtl():
    return MissionItem(0, RTL, 2, (0, 0, 0, 0))


# ---------------------------------------------------------------- the autopilots' return


@pytest.mark.parametrize(
    "kind, params, from_z, z, radius",
    [
        (VehicleKind.ARDUCOPTER, {"RTL_ALT": 1500.0}, 40.0, 40.0, 0.0),  # above RTL_ALT: returns where it is
        (VehicleKind.ARDUCOPTER, {"RTL_ALT": 6000.0}, 40.0, 60.0, 0.0),  # climbs first
        (VehicleKind.ARDUCOPTER, {"RTL_ALT": 0.0}, 40.0, 40.0, 0.0),  # 0: its current altitude
        (
            VehicleKind.ARDUPLANE,
            {"RTL_ALTITUDE": 100.0, "RTL_RADIUS": 0.0, "WP_LOITER_RAD": -60.0},
            150.0,
            100.0,
            60.0,
        ),
        (VehicleKind.ARDUPLANE, {"RTL_ALTITUDE": -1.0, "RTL_RADIUS": 90.0}, 150.0, 150.0, 90.0),
        (VehicleKind.PX4_MULTICOPTER, {"RTL_RETURN_ALT": 60.0}, 30.0, 60.0, 0.0),
        (VehicleKind.PX4_FIXED_WING, {"RTL_RETURN_ALT": 60.0, "RTL_LOITER_RAD": 80.0}, 120.0, 120.0, 80.0),
        (VehicleKind.PX4_FIXED_WING, {"NAV_LOITER_RAD": 50.0}, 120.0, 120.0, 50.0),
    ],
)
def test_return_altitude_and_circle_follow_each_autopilots_parameters(kind, params, from_z, z, radius):
    got = return_settings(kind, params)
    assert got.z_from(from_z) == pytest.approx(z)
    assert got.loiter_radius_m == pytest.approx(radius)
    assert all(name in got.describe() for name in params if name != "WP_LOITER_RAD" or radius == 60.0)


# ---------------------------------------------------------------- the mission's own RTL


def round_the_square(start, goal):
    """A fake planner: a leg through the square goes round it by (150, -80)."""
    if LineString([start[:2], goal[:2]]).intersects(Polygon(SQUARE)):
        return [(150.0, -80.0, (start[2] + goal[2]) / 2)]
    return []


def test_the_way_home_after_rtl_is_planned_before_it_in_the_frame_of_the_last_position():
    items = with_home(HOME, [at(0, 0, 40, cmd=mavlink.MAV_CMD_NAV_TAKEOFF), at(300, 0, 40, AMSL), rtl()])
    result = plan_mission(items, HOME, round_the_square, ReturnSettings(60.0, True, 0.0).z_from)
    cmds = [it.command for it in result.items]
    assert cmds == [16, 22, 16, 16, 16, RTL]  # round on the way out, round on the way home
    back = result.items[4]
    x, y = horizontal_to_enu(back.lat_deg, back.lon_deg, HOME)
    assert (float(x), float(y)) == pytest.approx((150.0, -80.0), abs=1e-3)
    assert back.frame == AMSL  # the RTL item's frame (2, MISSION) is no position frame
    assert back.alt_m == pytest.approx(HOME.alt_m + (40 + 60) / 2, abs=1e-6)  # climbing to RTL_ALT
    home_leg = result.legs[-1]
    assert (home_leg.from_seq, home_leg.to_seq, home_leg.inserted) == (2, 3, 1)
    assert home_leg.polyline_m[-1] == (0.0, 0.0, 60.0)
    assert result.seq_map[3] == 5


def test_a_clear_way_home_inserts_nothing():
    items = with_home(HOME, [at(0, 0, 40, cmd=mavlink.MAV_CMD_NAV_TAKEOFF), at(0, 300, 40), rtl()])
    result = plan_mission(items, HOME, round_the_square)
    assert [it.command for it in result.items] == [16, 22, 16, RTL]
    assert result.legs[-1].planned and result.legs[-1].inserted == 0


def test_a_way_home_that_cannot_be_planned_names_the_rtl():
    items = with_home(HOME, [at(0, 0, 40, cmd=mavlink.MAV_CMD_NAV_TAKEOFF), at(0, 300, 40), rtl()])

    def no_way_home(start, goal):
        return LegFailure("home is inside a zone") if goal[1] == 0.0 else []

    with pytest.raises(
        MissionPlanError, match=r"return home \(RTL seq 3\) from seq 2: home is inside a zone"
    ):
        plan_mission(items, HOME, no_way_home)


# ---------------------------------------------------------------- straight segments against shapely

coords = st.floats(-300, 300, allow_nan=False)


C_SHAPE = [(-100, -100), (100, -100), (100, -60), (-60, -60), (-60, 60), (100, 60), (100, 100), (-100, 100)]
MIXED = world_of(
    polygon(C_SHAPE),
    [circle(150, 150, 40)],
    polygon([(-250, -250), (250, -250), (250, 250), (-250, 250)], True),
)


@given(st.tuples(coords, coords), st.tuples(coords, coords), st.floats(0.0, 30.0))
def test_segments_break_agrees_with_shapely(p, q, clearance):
    world = MIXED
    got = segments_break(world, np.array([p]), np.array([q]), clearance)[:, 0]
    line = LineString([p, q]) if p != q else Point(p)
    zones = {z.kind + str(z.inclusion): z for z in world.zones}
    c_poly = Polygon(zones["polygonFalse"].vertices_m)
    (cx, cy), r = zones["circleFalse"].circle
    fence = Polygon(zones["polygonTrue"].vertices_m)
    want = {
        "polygonFalse": c_poly.distance(line) < clearance or c_poly.intersects(line),
        "circleFalse": Point(cx, cy).distance(line) < r + clearance,
        "polygonTrue": not (fence.contains(line) and fence.exterior.distance(line) >= clearance),
    }
    for zone, broke in zip(world.zones, got):
        key = zone.kind + str(zone.inclusion)
        margin = abs(c_poly.distance(line) - clearance) if key == "polygonFalse" else 1.0
        if margin > 1e-6:  # exactly at the clearance either answer is right
            assert bool(broke) == want[key], key


# ---------------------------------------------------------------- returns from anywhere on the route


LANE = Leg(1, 2, ((300.0, -200.0, 40.0), (300.0, 200.0, 40.0)), True)  # x = 300, south to north


def test_a_straight_return_from_the_lane_crosses_the_square_where_geometry_says():
    world = world_of(polygon(SQUARE))
    got = check_returns(world, [LANE], ReturnSettings(None, True, 0.0))
    # The line from (300, y) home passes x = 100 at y / 3 and x = 200 at 2 y / 3: it keeps the
    # 5 m margin of the square (|y| <= 50) only where |y| / 3 >= 55, i.e. |y| >= 165.
    assert got.crossing_share == pytest.approx(330 / 400, abs=20 / 400)
    assert got.first_crossing == (1, 2)
    assert got.crossed_zones == (world.zones[0].describe(),)
    assert not got.clear


def test_a_rally_point_beside_the_lane_takes_the_return_clear():
    world = world_of(polygon(SQUARE))
    settings = ReturnSettings(None, True, 0.0)
    got = check_returns(world, [LANE], settings, [(320.0, 0.0)], include_home=True)
    assert got.clear and got.crossing_m == 0.0
    only_rally = check_returns(world, [LANE], settings, [(320.0, -400.0)], include_home=False)
    assert only_rally.clear  # RALLY_INCL_HOME = 0: home is never the destination


def test_a_rally_point_in_a_zone_and_a_planes_circle_at_home_are_reported():
    world = world_of(polygon(SQUARE), polygon([(60, 150), (160, 150), (160, 250), (60, 250)]))
    got = check_returns(world, [], ReturnSettings(100.0, False, 80.0), [(150.0, 0.0)])
    assert any("rally point 1 (150 E, 0 N m) is inside" in p for p in got.rally_problems)
    # home's 80 m circle plus the 5 m margin reaches 85 m; the square's edge is 100 m away; the
    # rally point's circle reaches into the square and the other zone
    assert [p for p in got.circle_problems if "home" in p] == []
    assert any("circle at rally point 1" in p for p in got.circle_problems)
    near = world_of(polygon([(60, -50), (160, -50), (160, 50), (60, 50)]))
    at_home = check_returns(near, [], ReturnSettings(100.0, False, 80.0))
    assert at_home.circle_problems == (
        f"the 80 m circle at home comes 25 m into the clearance of {near.zones[0].describe()}",
    )


def test_the_operator_is_warned_in_one_short_line_and_told_why_in_the_log():
    world = world_of(polygon(SQUARE))
    got = report.returns(
        check_returns(world, [LANE], return_settings(VehicleKind.ARDUCOPTER, {"RTL_ALT": 3000.0}))
    )
    assert got is not None and got.severity == report.WARNING
    assert got.text.startswith(report.PREFIX) and len(got.text) <= 50
    assert "RTL_ALT=3000" in got.log and "flies straight across exclusion polygon" in got.log
    assert report.returns(check_returns(world_of(), [LANE], ReturnSettings(None, True, 0.0))) is None
    assert math.isfinite(check_returns(world, [LANE], ReturnSettings(None, True, 0.0)).route_m)


def test_px4_is_told_the_parameter_that_keeps_its_return_on_the_route_and_rtl_type_2_is_not_warned():
    """PX4 with RTL_TYPE 0 flies straight: the WARNING names RTL_TYPE=2; with RTL_TYPE 2 it returns along
    the mission path (seen on the SIH quad), so no straight return is checked or warned about."""
    world = world_of(polygon(SQUARE))
    straight = return_settings(VehicleKind.PX4_MULTICOPTER, {"RTL_TYPE": 0.0, "RTL_RETURN_ALT": 60.0})
    warned = report.returns(check_returns(world, [LANE], straight))
    assert (
        warned is not None and warned.text.endswith("crosses a zone: RTL_TYPE=2") and len(warned.text) <= 50
    )
    assert "set RTL_TYPE=2: PX4 then returns along the mission path" in warned.log
    path = return_settings(VehicleKind.PX4_MULTICOPTER, {"RTL_TYPE": 2.0})
    assert path.follows_mission and "along the mission path" in path.describe()
    assert check_returns(world, [LANE], path).clear
    copter = report.returns(check_returns(world, [LANE], return_settings(VehicleKind.ARDUCOPTER, {})))
    assert copter is not None and copter.text.endswith("crosses a zone: SMART_RTL")
    assert "reroutes such an RTL ([inflight] return_route)" in copter.log and "FS_THR_ENABLE" in copter.log
    plane = report.returns(check_returns(world, [LANE], return_settings(VehicleKind.ARDUPLANE, {})))
    assert plane is not None and plane.text.endswith("of route crosses a zone")
    assert "no setting that keeps it on the route" in plane.log
    assert return_home.follows_mission(True, {"RTL_TYPE": 2.0})
    assert not return_home.follows_mission(False, {"RTL_TYPE": 2.0})  # ArduPilot's RTL_TYPE is not PX4's


# ---------------------------------------------------------------- the service's watch of RTL


def flight(mode: str, armed: bool = True, landed=None):
    from companion.service.flight_state import FlightState, Landed

    return FlightState(armed, mode, mode == "AUTO", 0, 0, landed if landed is not None else Landed.IN_AIR)


def test_only_entering_rtl_in_the_air_is_taken_over():
    from companion.service.flight_state import Landed
    from companion.service.return_watch import entered_rtl

    assert entered_rtl("AUTO", flight("RTL")) and entered_rtl(None, flight("AUTO.RTL"))
    assert not entered_rtl("RTL", flight("RTL"))  # already in it: an RTL handed back stays
    assert not entered_rtl("AUTO", flight("SMART_RTL"))  # retraces the flown path
    assert not entered_rtl("AUTO", flight("AUTO_RTL"))  # the mission's landing sequence
    assert not entered_rtl("AUTO", flight("RTL", landed=Landed.ON_GROUND))


def test_the_way_home_goes_to_the_nearest_rally_point_and_names_what_it_crosses():
    from companion.service.return_watch import way_home

    world = world_of(polygon(SQUARE))
    here = np.array([300.0, 0.0])
    straight = way_home(world, here, np.zeros((0, 2)), include_home=True)
    assert straight.destination == (0.0, 0.0) and straight.blockers == (world.zones[0].describe(),)
    beside = way_home(world, here, np.array([[320.0, 40.0], [-500.0, 0.0]]), include_home=True)
    assert beside.destination == (320.0, 40.0) and beside.blockers == ()
    far_rally = way_home(world, here, np.array([[-500.0, 0.0]]), include_home=False)
    assert far_rally.destination == (-500.0, 0.0) and far_rally.blockers
