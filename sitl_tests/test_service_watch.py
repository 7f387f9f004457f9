"""Watching: a fence change from the ground station triggers exactly one replan; the service's own upload none."""

from __future__ import annotations

import asyncio
from dataclasses import replace

import pytest
from service_fixtures import (  # noqa: F401
    demo_plan,
    fast_config,
    free_udp_port,
    ground_station_for,
    polls_done,
    polyline_enu,
)
from shapely.geometry import LineString, Point

from companion.geo.geodesy import horizontal_to_enu
from companion.mavlink.items import MissionItem
from companion.service.service import PassStatus, Service
from companion.sim import SimConfig, SimVehicle


async def wait_for(cond, timeout_s: float = 20.0) -> None:
    async with asyncio.timeout(timeout_s):
        while not cond():
            await asyncio.sleep(0.05)


@pytest.mark.parametrize("use_plan_ids", [True, False], ids=["mission_current_ids", "count_polling"])
async def test_fence_change_replans_once_own_upload_never(use_plan_ids, tmp_path, ground_station_for):
    plan = demo_plan()
    sim = SimVehicle(SimConfig(profile="copter", home=plan.home))
    sim.set_param("FENCE_TYPE", 5)
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    stop = asyncio.Event()
    try:
        gs = await ground_station_for(sim)
        await gs.upload_fence(plan.fence)
        await gs.upload_mission(plan.mission)
        cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")
        cfg = replace(cfg, watch=replace(cfg.watch, use_plan_ids=use_plan_ids, full_check_every=3))
        service = Service(cfg)
        task = asyncio.create_task(service.run(stop))
        await wait_for(lambda: len(service.passes) == 1)
        assert service.passes[0].status is PassStatus.UPLOADED
        await polls_done(service, 8)  # full checks included
        assert len(service.passes) == 1, "the service replanned its own upload"

        # The operator adds a circle on the first survey lane (y = 200 m, x 200..1400 m).
        lat, lon = plan.mission[3].lat_deg, plan.mission[3].lon_deg
        lat5, lon5 = plan.mission[5].lat_deg, plan.mission[5].lon_deg
        circle = MissionItem(
            0,
            5004,
            frame=0,
            params=(40.0, 0, 0, 0),
            lat_deg=(lat + lat5) / 2,
            lon_deg=(lon + lon5) / 2,
            mission_type=1,
        )
        new_fence = list(plan.fence) + [circle]
        await gs.upload_fence(new_fence)
        await wait_for(lambda: len(service.passes) == 2)
        await polls_done(service, 8)
        assert len(service.passes) == 2, [p.report.log for p in service.passes]
        second = service.passes[1]
        assert second.status is PassStatus.UPLOADED, second.report.log
        mission = sim.mission
    finally:
        stop.set()
        await asyncio.wait_for(task, 10)
        await sim.stop()

    # The replan is of the operator's mission, around the new circle too; its other items are all there.
    e, n = horizontal_to_enu(circle.lat_deg, circle.lon_deg, plan.home)
    zone = Point(float(e), float(n)).buffer(40.0, quad_segs=128)
    pts = [p for _, p in polyline_enu(mission, plan.home)]
    for a, b in zip(pts, pts[1:]):
        if a[:2] != b[:2]:
            assert LineString([a[:2], b[:2]]).distance(zone) >= 5.0 - 0.05
    assert sum(1 for it in mission if it.is_position) > sum(1 for it in plan.mission if it.is_position)
    assert sum(1 for it in mission if not it.is_position) == sum(
        1 for it in plan.mission if not it.is_position
    )
