"""The simulated vehicle's arming, modes, MISSION_START, DO_SET_MISSION_CURRENT and AUTO, over MAVLink."""

from __future__ import annotations

import asyncio
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from service_fixtures import demo_plan

from companion.geo.geodesy import horizontal_to_enu
from companion.mavlink.commands import CommandError, command_long
from companion.mavlink.items import FENCE, MISSION
from companion.service.flight_state import Landed, read_flight_state
from companion.sim import SimConfig, SimVehicle
from companion.sim.flight_modes import FORCE_DISARM


async def wait_for(cond, timeout_s: float = 20.0) -> None:
    async with asyncio.timeout(timeout_s):
        while not cond():
            await asyncio.sleep(0.05)


async def state_when(conn, ok, timeout_s: float = 10.0):
    """The flight state once `ok` holds for it (EXTENDED_SYS_STATE comes at 1 Hz), or the last one read."""
    deadline = asyncio.get_running_loop().time() + timeout_s
    while True:
        state = await read_flight_state(conn)
        if ok(state) or asyncio.get_running_loop().time() > deadline:
            return state
        await asyncio.sleep(0.1)


async def command(conn, cmd: int, *params: float) -> None:
    ap = conn.autopilot
    await command_long(conn.link, (ap.system_id, ap.component_id), cmd, params, timeout_s=0.5, retries=3)


@pytest.fixture
async def copter(start_sim):
    plan = demo_plan()
    sim = await start_sim(SimConfig(profile="copter", home=plan.home))
    sim.set_plan(FENCE, plan.fence)
    sim.set_plan(MISSION, plan.mission)
    sim.flight.time_scale = 40.0
    return sim


async def test_arm_start_set_current_and_disarm(copter: SimVehicle, connect_to):
    conn = await connect_to(copter)
    expected = (False, "STABILIZE", Landed.ON_GROUND)
    state = await state_when(conn, lambda s: (s.armed, s.mode, s.landed) == expected)
    assert (state.armed, state.mode, state.landed) == expected

    await command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    await command(conn, mavlink.MAV_CMD_MISSION_START, 0, 0)
    await wait_for(lambda: copter.current_seq >= 3 and copter.state.up_m > 50)

    def flying(s) -> bool:
        up = s.armed and s.auto and s.mode == "AUTO" and s.airborne and s.landed is Landed.IN_AIR
        return up and s.mission is not None and s.mission.seq >= 3

    state = await state_when(conn, flying)
    assert flying(state), state

    copter.flight.time_scale = 1.0  # item 7 stays current while its MISSION_CURRENT is read
    await command(conn, mavlink.MAV_CMD_DO_SET_MISSION_CURRENT, 7)
    await wait_for(lambda: copter.flight.restarts[-1][1] == 7, 5)
    got = await conn.telemetry.mission_current(fresh=True)
    assert got.seq == 7

    with pytest.raises(CommandError):  # not in the air
        await command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    await command(conn, mavlink.MAV_CMD_DO_SET_MODE, mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5)  # LOITER
    state = await state_when(conn, lambda s: s.mode == "LOITER" and s.armed)
    assert state.mode == "LOITER" and state.armed and not copter.auto
    await command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_DISARM)
    state = await state_when(conn, lambda s: not s.armed and s.landed is Landed.ON_GROUND)
    assert not state.armed and state.landed is Landed.ON_GROUND


async def test_a_mission_changed_in_flight_restarts_the_same_index(copter: SimVehicle, connect_to):
    conn = await connect_to(copter)
    await command(conn, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    await command(conn, mavlink.MAV_CMD_MISSION_START, 0, 0)
    await wait_for(lambda: copter.current_seq == 5)
    copter.flight.time_scale = 1.0  # item 5 stays current while the mission changes
    n = len(copter.flight.restarts)
    mission = copter.mission
    # the operator's mission with one more waypoint before item 5: index 5 is now another place
    extra = mission[3].with_seq(5)
    changed = mission[:5] + [extra] + [it.with_seq(it.seq + 1) for it in mission[5:]]
    copter.set_plan(MISSION, changed)
    await wait_for(lambda: len(copter.flight.restarts) > n, 5)
    assert copter.flight.restarts[-1][1] == 5
    copter.flight.time_scale = 40.0
    await wait_for(lambda: copter.current_seq == 6, 30)
    # after the change it flew to the new item 5 (the copy of item 3, 1.2 km back) before going on
    t_change = copter.flight.restarts[-1][0]
    after = [p for p in copter.flight.track if p.t_s > t_change and p.target_seq == 5]
    closest = min(
        math.dist(
            horizontal_to_enu(p.lat_deg, p.lon_deg, copter.home),
            horizontal_to_enu(extra.lat_deg, extra.lon_deg, copter.home),
        )
        for p in after
    )
    assert closest < 3.0
