"""End to end on loopback: MAVSDK uploads fence and mission, the service plans and uploads, MAVSDK downloads.

The result is checked with shapely, not the planner's geometry: every
segment between consecutive position items keeps the margin from every
exclusion zone and stays inside the inclusion fence by the margin, every
non-position item survived in order, the corners at planned waypoints are
flyable with R1, the plane's planned waypoints carry their acceptance radius
(param2, which ArduPlane honours), and the simulated vehicle, calibrated to
how real ArduCopter and ArduPlane fly corners (companion/sim/kinematics.py,
docs/limits.md), flies a track that keeps the margin from every zone: the
planner's corner buffer covers the copter's rounded corners and the plane's
cut corners and overshoot.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from service_fixtures import demo_plan, fast_config, free_udp_port, ground_station_for, polyline_enu  # noqa: F401
from shapely.geometry import LineString, Point
from shapely.geometry import Polygon as ShapelyPolygon

from companion.geo.geodesy import horizontal_to_enu, to_enu
from companion.mavlink.command_ids import CMD_WAYPOINT
from companion.service.service import PassStatus, plan_once
from companion.sim import SimConfig, SimVehicle

SPAN_M = 5.0
TOL_M = 0.05  # float32 altitudes and the 1e-7 degree grid of MISSION_ITEM_INT


def zones_enu(fence, home):
    """(exclusion shapes, inclusion polygons) in ENU metres, from the fence items alone."""
    excl, incl = [], []
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (5001, 5002):
            n = int(it.params[0])
            run = fence[i : i + n]
            e, nn = horizontal_to_enu([v.lat_deg for v in run], [v.lon_deg for v in run], home)
            poly = ShapelyPolygon(list(zip(e, nn)))
            (incl if it.command == 5001 else excl).append(poly)
            i += n
            continue
        if it.command == 5004:
            e, nn = horizontal_to_enu(it.lat_deg, it.lon_deg, home)
            excl.append(Point(float(e), float(nn)).buffer(it.params[0], quad_segs=256))
        i += 1
    return excl, incl


def track_clearance_m(track_xy, excl, incl):
    """Least distance of the flown track (the polyline through its points) to an exclusion zone, or to the
    inclusion fence's edge from inside (negative: it entered a zone or left the fence)."""
    line = LineString(track_xy)
    least = min(line.distance(zone) if not zone.intersects(line) else -1.0 for zone in excl)
    for zone in incl:
        least = min(least, zone.exterior.distance(line) if zone.contains(line) else -1.0)
    return least


def circumradius(a, b, c) -> float:
    """Radius of the circle through three points (inf when they are collinear)."""
    ab, bc, ca = math.dist(a, b), math.dist(b, c), math.dist(c, a)
    area2 = abs((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))
    return math.inf if area2 < 1e-12 else ab * bc * ca / (2 * area2)


@pytest.mark.parametrize("profile", ["plane", "copter"])
async def test_planned_mission_keeps_the_margin_and_flies_clear(profile, tmp_path, ground_station_for):
    plan = demo_plan()
    sim = SimVehicle(SimConfig(profile=profile, home=plan.home))
    sim.set_param("FENCE_TYPE", 5)  # alt max + polygons: the bundled inclusion polygon is the boundary
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    try:
        gs = await ground_station_for(sim)
        await gs.upload_fence(plan.fence)
        await gs.upload_mission(plan.mission)
        cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")
        result = await plan_once(cfg)
        assert result.status is PassStatus.UPLOADED, result.report.log
        assert result.upload.backup_path.exists()
        got = await gs.download_mission()
        track = sim.fly_now()
    finally:
        await sim.stop()

    home = plan.home
    margin = result.planned.world.clearance_m
    assert margin == 5.0
    r1 = result.planned.limits.r1_m
    excl, incl = zones_enu(plan.fence, home)
    assert len(excl) == 5 and len(incl) == 1

    # Every segment between consecutive position items keeps the margin.
    points = polyline_enu(got, home)
    for (sa, a), (sb, b) in zip(points, points[1:]):
        seg = LineString([a[:2], b[:2]]) if math.dist(a[:2], b[:2]) > 1e-6 else Point(a[:2])
        for k, zone in enumerate(excl):
            assert seg.distance(zone) >= margin - TOL_M, (
                f"segment seq {sa}->{sb} within {margin} m of zone {k}"
            )
        for zone in incl:
            assert zone.contains(seg) and zone.exterior.distance(seg) >= margin - TOL_M, (
                f"segment seq {sa}->{sb} leaves the inclusion fence's margin"
            )

    # Every non-position item survived, in order.
    def non_position(items):
        return [(it.command, it.params) for it in items[1:] if not it.is_position]

    assert non_position(got) == non_position(plan.mission)
    originals = [
        (round(it.lat_deg, 6), round(it.lon_deg, 6), it.command) for it in plan.mission[1:] if it.is_position
    ]
    kept = [(round(it.lat_deg, 6), round(it.lon_deg, 6), it.command) for it in got[1:] if it.is_position]
    it_kept = iter(kept)
    assert all(any(o == k for k in it_kept) for o in originals), (
        "an original position item is missing or reordered"
    )

    # Corners at planned waypoints: the circle through each planned waypoint and its neighbours on the
    # ground track has at least radius R1. Neighbours are taken at least SPAN_M away, as waypoints a metre
    # apart carry the 1e-7 degree (1 cm) grid of MISSION_ITEM_INT, which bends a circle through them.
    planned_seqs = {
        it.seq
        for it in got[1:]
        if it.is_position and (round(it.lat_deg, 6), round(it.lon_deg, 6), it.command) not in set(originals)
    }
    assert planned_seqs, "nothing was planned around the zones"
    if profile == "plane":
        accepts = [it.params[1] for it in got[1:] if it.seq in planned_seqs and it.command == CMD_WAYPOINT]
        assert accepts and all(a >= 1 for a in accepts), (
            f"the plane's planned waypoints should carry their acceptance radius (param2): {accepts}"
        )
    xy = [p[:2] for _, p in points]
    for i, (seq, _) in enumerate(points):
        if seq not in planned_seqs:
            continue
        j = next(
            (
                j
                for j in range(i - 1, -1, -1)
                if math.dist(xy[j], xy[i]) >= SPAN_M or points[j][0] not in planned_seqs
            ),
            0,
        )
        k = next(
            (
                k
                for k in range(i + 1, len(xy))
                if math.dist(xy[k], xy[i]) >= SPAN_M or points[k][0] not in planned_seqs
            ),
            len(xy) - 1,
        )
        radius = circumradius(xy[j], xy[i], xy[k])
        assert radius >= r1 * 0.98 - 0.5, (
            f"corner at planned seq {seq}: radius {radius:.1f} m < R1 {r1:.1f} m"
        )

    # The simulated vehicle flies it and its track never enters a zone.
    lla = np.array([(p.lat_deg, p.lon_deg, p.alt_m) for p in track])
    xy = to_enu(lla, home)[:, :2]
    assert len(xy) > 100
    for k, zone in enumerate(excl):
        entered = [i for i, p in enumerate(xy) if zone.contains(Point(p))]
        assert not entered, f"track enters zone {k} at point {entered[0]}"
    assert all(incl[0].contains(Point(p)) for p in xy)

    # ... and keeps the margin all along: the sim flies corners as the real autopilots do (the copter
    # rounds them within WPNAV_RADIUS, the plane cuts inside and swings outside them), and the plan's
    # corner buffer is there for exactly that.
    least = track_clearance_m(xy, excl, incl)
    assert least >= margin - TOL_M, (
        f"{profile}: flown track comes within {least:.2f} m of a zone (margin {margin} m)"
    )
