"""In flight on the simulated vehicle: the service never uploads under an armed, flying vehicle by default.

The copter flies the service's planned survey in AUTO (companion.sim.flight_modes:
a mission changed in flight restarts the current command at the same index,
as ArduCopter does); the operator's ground station (MAVSDK) uploads a new
fence meanwhile. The STATUSTEXTs the service sends are read where the vehicle
receives them (ArduPilot forwards them to the ground station).
"""

from __future__ import annotations

import asyncio
import math
import re
import time
from dataclasses import replace

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from service_fixtures import (  # noqa: F401
    demo_plan,
    fast_config,
    free_udp_port,
    ground_station_for,
    polls_done,
    polyline_enu,
)
from shapely.geometry import LineString, Point

from companion.geo.geodesy import enu_to_geodetic, horizontal_to_enu
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.service import report
from companion.service.service import PassStatus, Service
from companion.sim import SimConfig, SimVehicle
from companion.transfer.compare import plans_equal

COPTER_LOITER = 5


async def wait_for(cond, timeout_s: float = 30.0) -> None:
    async with asyncio.timeout(timeout_s):
        while not cond():
            await asyncio.sleep(0.05)


def circle_between(a: MissionItem, b: MissionItem, radius_m: float = 40.0) -> MissionItem:
    return MissionItem(
        0,
        mavlink.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
        frame=0,
        params=(radius_m, 0, 0, 0),
        lat_deg=(a.lat_deg + b.lat_deg) / 2,
        lon_deg=(a.lon_deg + b.lon_deg) / 2,
        mission_type=1,
    )


class Flight:
    """The simulated copter, the service watching it, the ground station, the STATUSTEXTs the vehicle got."""

    def __init__(self, sim: SimVehicle, service: Service, gs, task: asyncio.Task, stop: asyncio.Event):
        self.sim, self.service, self.gs, self.task, self.stop = sim, service, gs, task, stop
        self.texts: list[tuple[float, int, str]] = []
        self.where: list[tuple[float, float, int]] = []  # east, north, current item when each text came
        assert sim.link is not None
        sim.link.add_listener(self._on_message)

        self._chunks: dict[int, int] = {}  # STATUSTEXT id -> index in texts

    def _on_message(self, msg) -> None:
        if msg.get_type() != "STATUSTEXT":
            return
        text = msg.text if isinstance(msg.text, str) else msg.text.decode()
        chunk_id = getattr(msg, "id", 0)
        if chunk_id and chunk_id in self._chunks:  # a long text's next chunk
            t, sev, head = self.texts[self._chunks[chunk_id]]
            self.texts[self._chunks[chunk_id]] = (t, sev, head + text)
            return
        if chunk_id:
            self._chunks[chunk_id] = len(self.texts)
        self.texts.append((time.monotonic(), int(msg.severity), text))
        self.where.append((self.sim.state.east_m, self.sim.state.north_m, self.sim.current_seq))


@pytest.fixture
async def flight(tmp_path, ground_station_for, request):
    policy = getattr(request, "param", "defer")
    plan = demo_plan()
    sim = SimVehicle(SimConfig(profile="copter", home=plan.home))
    sim.set_param("FENCE_TYPE", 5)
    sim.flight.time_scale = 5.0
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    stop = asyncio.Event()
    task = None
    try:
        gs = await ground_station_for(sim)
        await gs.upload_fence(plan.fence)
        await gs.upload_mission(plan.mission)
        cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")
        if policy is not None:  # None: the default configuration
            cfg = replace(cfg, inflight=replace(cfg.inflight, policy=policy))
        service = Service(cfg)
        task = asyncio.create_task(service.run(stop))
        await wait_for(lambda: len(service.passes) == 1)
        assert service.passes[0].status is PassStatus.UPLOADED
        f = Flight(sim, service, gs, task, stop)
        assert sim.flight.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert sim.flight.mission_start() == mavlink.MAV_RESULT_ACCEPTED
        yield f
    finally:
        stop.set()
        if task is not None:
            await asyncio.wait_for(task, 10)
        await sim.stop()


def mid_leg(sim: SimVehicle, clear_m: float) -> bool:
    """At least `clear_m` from the waypoints before and after the vehicle."""
    pts = polyline_enu(sim.mission, sim.home)
    here = (sim.state.east_m, sim.state.north_m)
    k = next((i for i, (seq, _) in enumerate(pts) if seq == sim.current_seq), None)
    if k is None or k == 0:
        return False
    return all(math.dist(here, pts[j][1][:2]) > clear_m for j in (k - 1, k))


def along_route_to(mission, seq: int, here, zone: MissionItem, home, margin_m: float) -> float:
    """Metres along the route from `here` through the mission's waypoints from `seq` on to the first point
    within `margin_m` of the circle `zone` (shapely: a check independent of the service's)."""
    pts = [here] + [p[:2] for s, p in polyline_enu(mission, home) if s >= seq]
    route = LineString(pts)
    e, n = horizontal_to_enu(zone.lat_deg, zone.lon_deg, home)
    near = route.intersection(Point(float(e), float(n)).buffer(zone.params[0] + margin_m, quad_segs=128))
    return min(route.project(Point(c)) for g in getattr(near, "geoms", [near]) for c in g.coords)


def operator_item(plan, seq: int) -> MissionItem:
    return plan.mission[seq]


async def change_fence_in_flight(f: Flight, new_zone: MissionItem) -> tuple[float, list[MissionItem], int]:
    """Upload the demo fence plus `new_zone` from the ground station; (time the upload ended, mission
    before, current seq before)."""
    plan = demo_plan()
    before = f.sim.mission
    seq = f.sim.current_seq
    await f.gs.upload_fence(list(plan.fence) + [new_zone])
    return time.monotonic(), before, seq


@pytest.mark.parametrize("flight", ["defer"], indirect=True)
async def test_defer_uploads_nothing_in_flight_and_replans_once_landed(flight: Flight):
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    await wait_for(lambda: sim.current_seq >= 6 and sim.state.up_m > 50, 60)
    restarts = len(sim.flight.restarts)
    # a circle on a lane still to be flown (the fifth, items 12 -> 13 of the operator's mission)
    zone = circle_between(operator_item(plan, 12), operator_item(plan, 13))
    t0, before, seq0 = await change_fence_in_flight(f, zone)
    await wait_for(lambda: len(service.passes) >= 2)
    deferred = service.passes[1]
    reaction_s = time.monotonic() - t0
    assert deferred.status is PassStatus.DEFERRED, deferred.report.log
    assert deferred.report.severity == report.WARNING
    assert deferred.report.text == "geoplan: fence changed in flight: replan deferred until landed/disarmed"
    await wait_for(lambda: any("deferred until landed" in t for _, _, t in f.texts), 5)
    # the circle lies on the route ahead: a CRITICAL names it, the distance along the route within 30 m
    # of shapely's (the vehicle flies 50 m/s of simulated time while the warning is on its way)
    await wait_for(lambda: any("ZONE AHEAD" in t for _, _, t in f.texts), 5)
    k = next(i for i, (_, _, t) in enumerate(f.texts) if "ZONE AHEAD" in t)
    said = re.fullmatch(r"geoplan: ZONE AHEAD circle seq (\d+): (\d+) m, (\d+) s", f.texts[k][2])
    assert said and f.texts[k][1] == report.CRITICAL, f.texts[k]
    assert int(said[1]) == len(plan.fence)  # the new circle's fence item
    east, north, seq = f.where[k]
    expected = along_route_to(sim.mission, seq, (east, north), zone, plan.home, 5.0)
    print(f"defer: ZONE AHEAD said {said[2]} m, {said[3]} s; shapely {expected:.0f} m")
    assert abs(int(said[2]) - expected) < 30.0, (f.texts[k], expected)
    await polls_done(service, 8)  # several polls while still flying: nothing more happens
    assert len(service.passes) == 2, [p.report.log for p in service.passes]
    assert sim.mission == before, "the mission was touched in flight"
    assert len(sim.flight.restarts) == restarts, "the current command was restarted"
    assert sim.current_seq >= seq0 and sim.flight.armed
    print(f"defer: fence change to DEFERRED STATUSTEXT {reaction_s:.2f} s; item {seq0} -> {sim.current_seq}")

    # landed and disarmed: the deferred replan runs by itself, around the new circle
    sim.flight.land_here()
    assert sim.flight.disarm() == mavlink.MAV_RESULT_ACCEPTED
    t1 = time.monotonic()
    await wait_for(lambda: len(service.passes) >= 3, 20)
    replan = service.passes[2]
    print(f"defer: disarm to replan uploaded {time.monotonic() - t1:.2f} s")
    assert replan.status is PassStatus.UPLOADED, replan.report.log
    e, n = horizontal_to_enu(zone.lat_deg, zone.lon_deg, plan.home)
    circle = Point(float(e), float(n)).buffer(40.0, quad_segs=128)
    pts = [p for _, p in polyline_enu(sim.mission, plan.home)]
    closest = min(LineString([a[:2], b[:2]]).distance(circle) for a, b in zip(pts, pts[1:]) if a[:2] != b[:2])
    assert closest >= 5.0 - 0.05
    assert service.memory.deferred is None


@pytest.mark.parametrize("flight", ["refuse"], indirect=True)
async def test_refuse_uploads_nothing_while_armed_and_waits_for_the_operator(flight: Flight):
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    await wait_for(lambda: sim.current_seq >= 6, 60)
    zone = circle_between(operator_item(plan, 12), operator_item(plan, 13))
    _, before, _ = await change_fence_in_flight(f, zone)
    await wait_for(lambda: len(service.passes) >= 2)
    refused = service.passes[1]
    assert refused.status is PassStatus.REFUSED, refused.report.log
    assert refused.report.text == "geoplan: fence changed while armed: not uploaded"
    assert refused.report.severity == report.WARNING
    await wait_for(lambda: any("while armed" in t for _, _, t in f.texts), 5)
    sim.flight.land_here()
    assert sim.flight.disarm() == mavlink.MAV_RESULT_ACCEPTED
    await polls_done(service, 8)
    assert len(service.passes) == 2, "refuse replanned by itself"
    assert sim.mission == before


@pytest.mark.parametrize("flight", ["defer", "refuse"], indirect=True)
async def test_vehicle_inside_a_zone_margin_gets_no_upload_and_a_critical_statustext(flight: Flight):
    f = flight
    sim, service = f.sim, f.service
    await wait_for(lambda: sim.current_seq >= 3 and sim.state.up_m > 50 and mid_leg(sim, 120.0), 60)
    assert sim.flight.set_mode(COPTER_LOITER) == mavlink.MAV_RESULT_ACCEPTED  # holds where it is
    await asyncio.sleep(0.5)
    lat, lon, _ = sim.position()
    # a 40 m circle whose edge is 3 m from the vehicle: the vehicle is inside its 5 m margin
    e, n = horizontal_to_enu(lat, lon, sim.home)
    c_lat, c_lon, _ = enu_to_geodetic(float(e) + 43.0, float(n), 0.0, sim.home)
    zone = MissionItem(
        0, 5004, frame=0, params=(40.0, 0, 0, 0), lat_deg=float(c_lat), lon_deg=float(c_lon), mission_type=1
    )
    _, before, _ = await change_fence_in_flight(f, zone)
    await wait_for(lambda: len(service.passes) >= 2)
    held = service.passes[1]
    assert held.report.severity == report.CRITICAL, held.report.log
    assert "circle" in held.report.text.lower() and "no plan uploaded" in held.report.text
    await wait_for(lambda: any(sev == report.CRITICAL for _, sev, _ in f.texts), 5)
    assert sim.mission == before


@pytest.mark.parametrize("flight", [None], indirect=True, ids=["default-config"])
async def test_replan_goes_round_a_new_zone_across_the_current_leg_and_resumes(flight: Flight):
    """With no `[inflight]` configuration, a circle appears on the lane being flown, 240 m or more ahead:
    hold (BRAKE), replan from the held position, upload, set the current item, AUTO again; the track keeps
    the margin and reaches the lane's end (the operator's item 5)."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0

    def on_lane_one() -> bool:
        return abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0

    await wait_for(on_lane_one, 90)
    sim.flight.time_scale = 1.0  # real time while the service reacts: 10 m/s
    zone = circle_between(operator_item(plan, 3), operator_item(plan, 5))  # x 800 m on the lane
    e, n = horizontal_to_enu(zone.lat_deg, zone.lon_deg, plan.home)
    ahead = float(e) - sim.state.east_m
    t_sim0 = sim.state.t_s
    t0, before, seq0 = await change_fence_in_flight(f, zone)
    await wait_for(lambda: len(service.passes) >= 2, 60)
    t_done = time.monotonic()
    done = service.passes[1]
    assert done.status is PassStatus.UPLOADED, done.report.log
    assert "replanned in flight, resuming at item" in done.report.text
    resume = int(done.report.text.rsplit(" ", 1)[1])
    assert sim.current_seq == resume and sim.flight.in_auto and sim.flight.armed
    restarts = [(t, s) for t, s in sim.flight.restarts if t >= t_sim0]
    assert restarts and restarts[-1][1] == resume
    sim.flight.time_scale = 10.0
    target = operator_item(plan, 5)
    te, tn = horizontal_to_enu(target.lat_deg, target.lon_deg, plan.home)

    def near_target() -> bool:
        return math.dist((sim.state.east_m, sim.state.north_m), (float(te), float(tn))) < 3.0

    await wait_for(near_target, 60)
    circle = Point(float(e), float(n)).buffer(40.0, quad_segs=128)
    after = [p for p in sim.flight.track if p.t_s >= t_sim0]
    xy = [tuple(float(v) for v in horizontal_to_enu(p.lat_deg, p.lon_deg, plan.home)) for p in after]
    closest = min(circle.exterior.distance(Point(q)) for q in xy)
    inside = any(circle.contains(Point(q)) for q in xy)
    at_change = xy[0]
    print(
        f"replan: circle {ahead:.0f} m ahead; fence stored to resumed {t_done - t0:.2f} s wall "
        f"({done.report.log}); closest approach {closest:.1f} m; item {seq0} -> resume {resume}; "
        f"route: from ({at_change[0]:.0f}, {at_change[1]:.0f}) E/N at the change, held, round the circle, "
        "lane end reached"
    )
    assert not inside and closest >= 5.0 - 1.0
    assert service.memory.deferred is None


@pytest.mark.parametrize("flight", ["replan"], indirect=True)
async def test_replan_that_cannot_set_the_current_item_leaves_the_copter_held(flight: Flight):
    """DO_SET_MISSION_CURRENT refused after the upload: BRAKE again, CRITICAL, the new mission not flown."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0
    await wait_for(lambda: abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0, 90)
    sim.flight.time_scale = 1.0
    sim.flight.deny.add(mavlink.MAV_CMD_DO_SET_MISSION_CURRENT)
    await change_fence_in_flight(f, circle_between(operator_item(plan, 3), operator_item(plan, 5)))
    await wait_for(lambda: len(service.passes) >= 2, 60)
    failed = service.passes[1]
    assert failed.status is PassStatus.FAILED, failed.report.log
    assert failed.report.severity == report.CRITICAL
    assert failed.report.text == "geoplan: IN-FLIGHT REPLAN FAILED: holding (BRAKE)"
    await wait_for(lambda: any(sev == report.CRITICAL for _, sev, _ in f.texts), 5)
    held = (sim.state.east_m, sim.state.north_m)
    await asyncio.sleep(1.5)
    assert sim.flight.custom_mode == 17 and sim.flight.armed and not sim.auto  # BRAKE, still in the air
    assert (sim.state.east_m, sim.state.north_m) == held


@pytest.mark.parametrize("flight", ["replan"], indirect=True)
async def test_replan_under_twenty_percent_loss_flies_the_old_route_or_the_new_never_a_mixture(
    flight: Flight,
):
    """20 % of the messages lost each way from the fence change on: either the replan lands (the vehicle flies
    the new plan, whole, round the circle) or it fails and the copter stays held in BRAKE; never AUTO on a
    mission that is neither the old plan nor the new one."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0
    await wait_for(lambda: abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0, 90)
    sim.flight.time_scale = 1.0
    zone = circle_between(operator_item(plan, 3), operator_item(plan, 5))
    t_sim0 = sim.state.t_s
    _, before, _ = await change_fence_in_flight(f, zone)
    sim.faults.drop_in = sim.faults.drop_out = 0.2
    await wait_for(lambda: len(service.passes) >= 2, 90)
    sim.faults.clear()
    done = service.passes[1]
    print(f"replan under 20 % loss: {done.status.value}: {done.report.log}")
    if done.status is PassStatus.UPLOADED:
        assert sim.flight.in_auto and plans_equal(service.memory.ours, sim.mission, MissionType.MISSION, None)
        sim.flight.time_scale = 10.0
        target = operator_item(plan, 5)
        te, tn = horizontal_to_enu(target.lat_deg, target.lon_deg, plan.home)
        await wait_for(
            lambda: math.dist((sim.state.east_m, sim.state.north_m), (float(te), float(tn))) < 3.0, 60
        )
        e, n = horizontal_to_enu(zone.lat_deg, zone.lon_deg, plan.home)
        circle = Point(float(e), float(n)).buffer(40.0, quad_segs=128)
        xy = [horizontal_to_enu(p.lat_deg, p.lon_deg, plan.home) for p in sim.flight.track if p.t_s >= t_sim0]
        pts = [Point(float(x), float(y)) for x, y in xy]
        assert not any(circle.contains(p) for p in pts)
        assert min(circle.exterior.distance(p) for p in pts) >= 5.0 - 1.0
    else:
        assert done.status is PassStatus.FAILED and done.report.severity == report.CRITICAL, done.report.log
        await asyncio.sleep(1.0)
        assert sim.flight.custom_mode == 17 and not sim.auto, "a failed replan must leave the copter held"
        assert sim.mission == before or plans_equal(
            service.memory.ours, sim.mission, MissionType.MISSION, None
        )


@pytest.mark.parametrize("flight", ["replan"], indirect=True)
async def test_replan_of_an_armed_copter_not_in_auto_keeps_its_mode_and_sets_the_continuation(flight: Flight):
    """The copter hovers in LOITER on a lane when a circle appears ahead: the mission is replanned from where it
    is without a mode change; the current item is the waypoint there, so that AUTO goes round the circle."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0
    await wait_for(lambda: abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0, 90)
    sim.flight.time_scale = 1.0
    assert sim.flight.set_mode(COPTER_LOITER) == mavlink.MAV_RESULT_ACCEPTED
    zone = circle_between(operator_item(plan, 3), operator_item(plan, 5))
    t_sim0 = sim.state.t_s
    await change_fence_in_flight(f, zone)
    await wait_for(lambda: len(service.passes) >= 2, 60)
    done = service.passes[1]
    assert done.status is PassStatus.UPLOADED, done.report.log
    resume = int(done.report.text.rsplit(" ", 1)[1])
    assert sim.flight.custom_mode == COPTER_LOITER and not sim.auto, "the mode was changed"
    assert sim.current_seq == resume
    assert sim.flight.set_mode(3) == mavlink.MAV_RESULT_ACCEPTED  # the operator: AUTO
    sim.flight.time_scale = 10.0
    target = operator_item(plan, 5)
    te, tn = horizontal_to_enu(target.lat_deg, target.lon_deg, plan.home)
    await wait_for(lambda: math.dist((sim.state.east_m, sim.state.north_m), (float(te), float(tn))) < 3.0, 60)
    e, n = horizontal_to_enu(zone.lat_deg, zone.lon_deg, plan.home)
    circle = Point(float(e), float(n)).buffer(40.0, quad_segs=128)
    pts = [
        Point(*map(float, horizontal_to_enu(p.lat_deg, p.lon_deg, plan.home)))
        for p in sim.flight.track
        if p.t_s >= t_sim0
    ]
    print(
        f"replan in LOITER: {done.report.log}; closest approach {min(circle.exterior.distance(p) for p in pts):.1f} m"
    )
    assert not any(circle.contains(p) for p in pts)
    assert min(circle.exterior.distance(p) for p in pts) >= 5.0 - 1.0


def circle_at(home, east_m: float, north_m: float, radius_m: float) -> MissionItem:
    lat, lon, _ = enu_to_geodetic(east_m, north_m, 0.0, home)
    return MissionItem(
        0, 5004, frame=0, params=(radius_m, 0, 0, 0), lat_deg=float(lat), lon_deg=float(lon), mission_type=1
    )


@pytest.mark.parametrize("loss", [0.0, 0.2], ids=["no-loss", "loss20"])
@pytest.mark.parametrize("flight", ["replan"], indirect=True)
async def test_fence_change_clear_of_the_route_ahead_keeps_the_mission_and_the_current_item(
    flight: Flight, loss: float
):
    """A circle beside the climb-out already flown (with 20 % of the messages lost each way, or none): no
    hold, no upload, AUTO throughout, the current item goes on in order, a NOTICE says the mission was kept."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0
    await wait_for(lambda: abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0, 90)
    sim.flight.time_scale = 1.0
    seq0 = sim.current_seq
    _, before, _ = await change_fence_in_flight(f, circle_at(plan.home, 130.0, 40.0, 15.0))
    sim.faults.drop_in = sim.faults.drop_out = loss
    await wait_for(lambda: len(service.passes) >= 2, 60)
    sim.faults.clear()
    kept = service.passes[1]
    print(f"fence change clear of the route ({loss:.0%} loss): {kept.report.log}")
    assert kept.status is PassStatus.DEFERRED and "new fence clear of route: mission kept" in kept.report.text
    assert kept.report.severity == report.NOTICE
    assert sim.mission == before and sim.flight.in_auto and sim.flight.custom_mode == 3
    assert sim.current_seq >= seq0


@pytest.mark.parametrize("flight", ["replan"], indirect=True)
async def test_zone_round_the_vehicle_under_loss_gets_no_upload_and_a_critical(flight: Flight):
    """A 150 m circle round the copter in AUTO, 20 % of the messages lost each way: nothing uploaded, no
    hold, a CRITICAL naming the zone."""
    f, plan = flight, demo_plan()
    sim, service = f.sim, f.service
    sim.flight.time_scale = 10.0
    await wait_for(lambda: abs(sim.state.north_m - 200.0) < 5.0 and 450.0 < sim.state.east_m < 560.0, 90)
    sim.flight.time_scale = 1.0
    here = (sim.state.east_m, sim.state.north_m)
    # 150 m round a point 60 m ahead: the copter (10 m/s) stays inside while the ground station uploads
    _, before, _ = await change_fence_in_flight(f, circle_at(plan.home, here[0] + 60.0, here[1], 150.0))
    sim.faults.drop_in = sim.faults.drop_out = 0.2
    await wait_for(lambda: len(service.passes) >= 2, 60)
    sim.faults.clear()
    held = service.passes[1]
    print(f"zone round the vehicle (20 % loss): {held.report.log}")
    assert held.report.severity == report.CRITICAL and "circle" in held.report.text.lower(), held.report.log
    assert sim.mission == before and sim.flight.in_auto
