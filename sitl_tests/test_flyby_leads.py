"""The simulated plane over one sharp corner, with and without the corner's lead point (companion/flyby.py).

The corner (60 degrees) is a planned waypoint with a zone inside it placed
just outside the arc of radius R1 the planner would fly there. Without a
lead point the plane switches WP_RADIUS before the corner and flies into
the zone's margin; with it, it turns where the arc of its own turn radius
starts and keeps the margin.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import LineString, Point

from companion.geo.geodesy import GeoPoint, enu_to_horizontal, to_enu
from companion.mavlink.items import MissionItem
from companion.planning.flyby import FlyBy, turn_arc
from companion.sim import SimConfig, SimVehicle, kinematics

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
MARGIN_M = 5.0


def _wp(x: float, y: float, z: float = 100.0) -> MissionItem:
    lat, lon = enu_to_horizontal(x, y, HOME)
    return MissionItem(0, 16, 3, (0.0, 0.0, 0.0, 0.0), float(lat), float(lon), z)


def _fly(points) -> np.ndarray:
    items = [MissionItem(0, 16, 0, (0.0,) * 4, HOME.lat_deg, HOME.lon_deg, HOME.alt_m)] + [
        _wp(*p[:2]) for p in points
    ]
    items = [
        MissionItem(i, it.command, it.frame, it.params, it.lat_deg, it.lon_deg, it.alt_m)
        for i, it in enumerate(items)
    ]
    limits = SimVehicle(SimConfig(profile="plane", home=HOME)).limits()
    start = kinematics.State(east_m=points[0][0], north_m=points[0][1], up_m=100.0, heading_rad=math.pi / 2)
    track = kinematics.fly(items, HOME, limits, dt=0.2, start=start)
    return to_enu(np.array([(p.lat_deg, p.lon_deg, p.alt_m) for p in track]), HOME)[:, :2]


def test_lead_point_makes_the_plane_turn_on_the_arc():
    limits = SimVehicle(SimConfig(profile="plane", home=HOME)).limits()
    r1 = 60.0  # the planner's R1 (WP_LOITER_RAD), wider than the plane's own turn
    prev, corner, nxt = (
        (0.0, 0.0, 100.0),
        (600.0, 0.0, 100.0),
        (600.0 + 600 * math.cos(math.pi / 3), 600 * math.sin(math.pi / 3), 100.0),
    )
    # A zone just outside the planner's arc of radius R1 (the margin off it), inside the corner.
    arc_r1 = LineString(turn_arc(prev, corner, nxt, r1))
    mid = np.asarray(arc_r1.interpolate(0.5, normalized=True).coords[0])
    inward = mid - np.asarray(corner[:2])
    inward /= np.linalg.norm(inward)
    zone = Point(*(mid + inward * (MARGIN_M + 20.0))).buffer(20.0, quad_segs=128)
    assert arc_r1.distance(zone) >= MARGIN_M - 1e-6

    flyby = FlyBy(limits.accept_radius_m, limits.turn_radius_m)
    lead = flyby.lead(prev, corner, nxt)
    assert lead is not None
    d = limits.turn_radius_m * math.tan(math.radians(60) / 2)
    assert abs(math.dist(lead[:2], corner[:2]) - (limits.accept_radius_m - d)) < 1e-9
    assert abs(lead[1]) < 1e-9 and lead[0] > corner[0]  # on the incoming line, beyond the corner

    far = (nxt[0] + 600 * math.cos(math.pi / 3), nxt[1] + 600 * math.sin(math.pi / 3), 100.0)
    plain = LineString(_fly([prev, corner, nxt, far]))
    led = LineString(_fly([prev, lead, corner, nxt, far]))
    assert plain.distance(zone) < MARGIN_M, "without the lead point the plane should cut into the margin"
    assert led.distance(zone) >= MARGIN_M, (
        f"with the lead point the track comes within {led.distance(zone):.2f} m"
    )
    # and it flies the arc of its own turn radius: within a few metres of it (0.2 s steps of 4.4 m)
    arc_r = LineString(turn_arc(prev, corner, nxt, limits.turn_radius_m))
    assert max(led.distance(Point(p)) for p in arc_r.coords) < 2.0
