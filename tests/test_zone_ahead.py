"""The zone ahead on a route left as it was, measured along the route, and when it is said again
(companion/service/zone_ahead.py)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.plans import home_item
from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import enu_to_geodetic
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.items import MissionItem
from companion.mavlink.telemetry import MissionCurrent, Position
from companion.service import report
from companion.service.flight_state import FlightState
from companion.service.zone_ahead import ZoneAhead, due, first_zone_ahead, zone_ahead_of
from tests.route_items import HOME, circle, wp

COPTER = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_QUADROTOR)
PX4 = Autopilot(1, 1, mavlink.MAV_AUTOPILOT_PX4, mavlink.MAV_TYPE_QUADROTOR)


def flying(east: float, north: float, seq: int, vn: float = 0.0, ve: float = 0.0) -> FlightState:
    lat, lon, _ = enu_to_geodetic(east, north, 40.0, HOME)
    pos = Position(float(lat), float(lon), 624.0, 40.0, vn, ve, 0.0, None, 0)
    return FlightState(True, "AUTO", True, 0, 3, mission=MissionCurrent(seq, 4, 2, 0, 0, 0), position=pos)


# home, then north 1000 m, east 1000 m, home
MISSION = [home_item(HOME), wp(1, 0, 1000), wp(2, 1000, 1000), MissionItem(3, 20, 2, (0, 0, 0, 0))]


def test_distance_is_along_the_route_to_the_edge_of_the_clearance():
    # a 40 m circle centred on the second lane, 600 m east of its start: with 5 m of clearance the route
    # comes within it 600 - 45 m along that lane, after the 500 m still to fly on the first one
    world = fence_to_world([circle(600.0, 1000.0, 40.0)], HOME, None, 5.0)
    route = np.array([[0.0, 500.0], [0.0, 1000.0], [1000.0, 1000.0], [0.0, 0.0]])
    found = first_zone_ahead(world, route, 10.0)
    assert found is not None and found.index == 0
    assert found.distance_m == pytest.approx(500.0 + 600.0 - 45.0 + 0.5, abs=2.5)  # within a sample
    assert found.time_s == pytest.approx(found.distance_m / 10.0)


def test_the_nearest_zone_along_the_route_wins_not_the_nearest_in_a_straight_line():
    # zone 0 is 60 m east of the vehicle but off the route; zone 1 is on it 400 m ahead
    world = fence_to_world([circle(100.0, 500.0, 30.0), circle(0.0, 900.0, 30.0)], HOME, None, 5.0)
    found = first_zone_ahead(world, np.array([[0.0, 500.0], [0.0, 1000.0]]), 5.0)
    assert found is not None and found.index == 1
    assert found.distance_m == pytest.approx(400.0 - 35.0, abs=2.5)


def test_a_route_that_keeps_the_clearance_has_no_zone_ahead():
    world = fence_to_world([circle(60.0, 500.0, 40.0)], HOME, None, 5.0)  # 20 m off the lane: clear by 15 m
    assert first_zone_ahead(world, np.array([[0.0, 0.0], [0.0, 1000.0]]), 5.0) is None
    assert first_zone_ahead(world, np.array([[0.0, 0.0], [0.0, 1000.0]]), 5.0, clearance_m=30.0) is not None


@pytest.mark.parametrize("autopilot", [COPTER, PX4], ids=["ardupilot", "px4"])
def test_from_the_vehicle_and_its_current_item_including_the_way_home(autopilot):
    # on the second lane; a zone on the diagonal home, clear of both lanes: the straight way home meets it
    world = fence_to_world([circle(400.0, 400.0, 30.0)], HOME, None, 5.0)
    stored = MISSION if autopilot is COPTER else [replace(it, seq=it.seq - 1) for it in MISSION[1:]]
    seq = 2 if autopilot is COPTER else 1  # PX4 counts from its first item
    found = zone_ahead_of(flying(500.0, 1000.0, seq, ve=8.0), stored, autopilot, world, HOME)
    assert found is not None
    # 500 m to the corner, then the diagonal home to where it first comes within 35 m of the circle
    assert found.distance_m == pytest.approx(500.0 + np.hypot(600, 600) - 35.0 + 0.5, abs=2.5)
    assert found.time_s == pytest.approx(found.distance_m / 8.0)
    no_position = replace(flying(500.0, 1000.0, seq), position=None)
    assert zone_ahead_of(no_position, stored, autopilot, world, HOME) is None


def test_the_warning_names_the_zone_distance_and_time_in_one_statustext():
    world = fence_to_world([circle(600.0, 1000.0, 40.0)], HOME, None, 5.0)
    found = ZoneAhead(0, world.zones[0], 250.0, 10.0)
    rep = found.warning('inflight.policy "defer"')
    assert rep.severity == report.CRITICAL
    assert rep.text == "geoplan: ZONE AHEAD circle seq 0: 250 m, 25 s"
    assert len(rep.text) <= 50  # one STATUSTEXT, not chunked
    assert "exclusion circle (seq 0)" in rep.log and "25 s at 10.0 m/s" in rep.log and "defer" in rep.log
    assert ZoneAhead(0, world.zones[0], 250.0, 0.0).time_s is None
    assert "hovering" in ZoneAhead(0, world.zones[0], 250.0, 0.0).warning("x").text


def test_said_again_at_each_time_mark_or_half_the_distance_not_every_poll():
    world = fence_to_world([circle(600.0, 1000.0, 40.0), circle(0.0, 2000.0, 40.0)], HOME, None, 5.0)
    z = world.zones[0]

    def at(d: float, v: float = 10.0) -> ZoneAhead:
        return ZoneAhead(0, z, d, v)

    assert due(None, at(2000.0))
    assert not due(at(2000.0), at(1990.0))  # 200 s -> 199 s: no mark passed
    assert due(at(1210.0), at(1190.0))  # the 120 s mark
    assert due(at(610.0), at(590.0))  # 60 s
    assert not due(at(590.0), at(570.0))
    assert due(at(160.0), at(140.0))  # 15 s
    assert due(at(45.0), at(45.0, 10.0)) is False
    assert due(at(55.0), at(45.0))  # 5 s
    assert due(at(2000.0), ZoneAhead(1, world.zones[1], 1990.0, 10.0))  # another zone
    hovering = ZoneAhead(0, z, 400.0, 0.0)
    assert not due(hovering, ZoneAhead(0, z, 390.0, 0.0))
    assert due(hovering, ZoneAhead(0, z, 190.0, 0.0))  # half the distance, drifting at no speed
