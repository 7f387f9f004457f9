"""The route ahead of a vehicle in flight, and whether a changed fence touches it (companion/service/route_ahead.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.plans import home_item
from companion.geo.fence_world import fence_to_world
from companion.mavlink.items import MissionItem
from companion.service.route_ahead import clear_of, disk_clear, new_zones, route_ahead, sampled
from tests.route_items import HOME, circle, wp

MISSION = [
    home_item(HOME),
    wp(1, 0, 100),
    wp(2, 500, 100),
    wp(3, 500, 400),
    MissionItem(4, mavlink.MAV_CMD_DO_JUMP, 2, (2, 1, 0, 0)),
    wp(5, 0, 400),
    MissionItem(6, mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 2, (0, 0, 0, 0)),
]


def test_route_ahead_starts_at_the_vehicle_follows_a_jump_once_and_returns_home():
    pts = route_ahead(MISSION, 3, (500.0, 250.0), HOME)
    expected = [(500, 250), (500, 400), (500, 100), (500, 400), (0, 400), (0, 0)]
    assert np.allclose(pts, expected, atol=0.5)


def test_sampled_keeps_the_ends_and_the_spacing():
    pts = sampled(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 5.0]]), 2.0)
    assert np.allclose(pts[0], (0, 0)) and np.allclose(pts[-1], (10, 5))
    assert np.max(np.linalg.norm(np.diff(pts, axis=0), axis=1)) <= 2.0 + 1e-9


@pytest.mark.parametrize(
    ("zone", "clear"),
    [
        ((250.0, 400.0, 30.0), False),  # across the leg 5 -> 3's return
        ((250.0, 100.0, 30.0), True),  # on the leg 1 -> 2, already flown
        ((250.0, 140.0, 30.0), True),  # 10 m from the flown leg, far from the route ahead
        ((540.0, 250.0, 30.0), True),  # 10 m from the current leg: outside the 5 m margin
        ((536.0, 250.0, 30.0), False),  # 6 m from it: inside margin 5 m + 2 m corner buffer
    ],
)
def test_only_a_new_zone_within_the_clearance_of_the_route_ahead_matters(zone, clear):
    old = fence_to_world([circle(900.0, 900.0, 20.0)], HOME, None, 5.0)
    world = fence_to_world([circle(900.0, 900.0, 20.0), circle(*zone)], HOME, None, 5.0)
    added = new_zones(world, old)
    assert len(added.zones) == 1
    ahead = route_ahead(MISSION, 3, (500.0, 250.0), HOME)
    assert clear_of(added, ahead, world.clearance_m + 2.0) is clear


def test_a_zone_the_old_fence_had_is_not_new_and_a_plane_loiter_disk_is_checked_against_all_zones():
    fence = [circle(300.0, 300.0, 40.0)]
    world = fence_to_world(fence, HOME, None, 8.0)
    assert new_zones(world, fence_to_world(fence, HOME, None, 8.0)).zones == ()
    assert len(new_zones(world, None).zones) == 1
    here = np.array([[300.0, 150.0], [300.0, 170.0]])  # 90 m from the circle's edge at the far end
    assert disk_clear(world, here, 60.0)
    assert not disk_clear(world, here, 90.0)
