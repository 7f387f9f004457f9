"""MAVSDK (an independent client) against the simulated vehicle: discovery, params, mission_raw."""

from __future__ import annotations

import asyncio

import pytest

mavsdk = pytest.importorskip("mavsdk")

import plans_fixtures as pf  # noqa: E402
from conftest import free_port  # noqa: E402
from mavsdk.asyncio import Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionItem as RawItem  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync
from mavsdk.asyncio.plugins.param import ParamAsync  # noqa: E402
from mavsdk.component_type import ComponentType  # noqa: E402

from companion.mavlink.mission import MissionType  # noqa: E402
from companion.sim import SimConfig  # noqa: E402


def _raw(item, mission_type: int) -> RawItem:
    msg = item.to_msg(1, 1)
    current = 1 if msg.seq == 0 and mission_type == 0 else 0  # MAVSDK wants exactly one current item
    return RawItem(
        msg.seq,
        msg.frame,
        msg.command,
        current,
        msg.autocontinue,
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        msg.x,
        msg.y,
        msg.z,
        mission_type,
    )


@pytest.fixture
async def mavsdk_system(start_sim):
    port = free_port()
    try:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    except Exception as exc:  # the bundled native library cannot load here
        pytest.skip(f"MAVSDK's native library cannot start: {exc}")
    try:
        await asyncio.wait_for(sdk.add_any_connection(f"udpin://127.0.0.1:{port}"), 10)
        sim = await start_sim(SimConfig(profile="copter"), url=f"udpout:127.0.0.1:{port}")
        system = await asyncio.wait_for(sdk.first_autopilot(timeout_s=10.0), 15)
        assert system is not None, "MAVSDK did not discover the simulated vehicle"
        yield sdk, system, sim
    finally:
        sdk.destroy()


async def test_mavsdk_discovers_and_reads_params(mavsdk_system):
    sdk, system, sim = mavsdk_system
    assert await system.get_system_id() == 1
    param = ParamAsync(system)
    assert await asyncio.wait_for(param.get_param_float("WPNAV_SPEED"), 15) == pytest.approx(1000.0)
    assert await asyncio.wait_for(param.get_param_int("FENCE_TYPE"), 15) == 7


async def test_mavsdk_mission_and_geofence_round_trip(mavsdk_system):
    sdk, system, sim = mavsdk_system
    raw = MissionRawAsync(system)
    items = pf.mission(sim.home, 15)
    await asyncio.wait_for(raw.upload_mission([_raw(it, 0) for it in items]), 20)
    assert pf.same_items(items, sim.mission, skip_home=True)
    got = await asyncio.wait_for(raw.download_mission(), 20)
    assert len(got) == len(items)
    assert [(g.command, g.x, g.y) for g in got[1:]] == [
        (it.to_msg(1, 1).command, it.to_msg(1, 1).x, it.to_msg(1, 1).y) for it in items[1:]
    ]
    fence = pf.fence(sim.home)
    await asyncio.wait_for(raw.upload_geofence([_raw(it, MissionType.FENCE) for it in fence]), 20)
    assert pf.same_items(fence, sim.fence)
    got_fence = await asyncio.wait_for(raw.download_geofence(), 20)
    assert [(g.command, g.x, g.y, g.param1) for g in got_fence] == [
        (it.command, it.to_msg(1, 1).x, it.to_msg(1, 1).y, it.params[0]) for it in fence
    ]
