"""The way home on the simulated vehicle: the mission's own RTL is planned, and the pass says where the
autopilot's straight return (the operator's RTL switch, a failsafe) would cross a zone.

The survey is the one the real-autopilot tests fly (companion/sitl/survey.py), cut after the far
waypoint of its last lane and ended there with an RTL: the straight way home from (1000, 1050) crosses
the L-shaped zone. The simulated vehicle flies RTL as ArduPilot does (straight home at the return
altitude; companion/sim/kinematics.py).
"""

from __future__ import annotations

import asyncio

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from service_fixtures import fast_config

from companion.geo.geodesy import horizontal_to_enu, to_enu
from companion.geo.track import segments_break, track_clearance
from companion.mavlink.commands import command_long
from companion.mavlink.items import FENCE, MISSION, MissionItem
from companion.service.service import PassStatus, Service, plan_once
from companion.sim import SimConfig, SimVehicle
from companion.sitl import survey

RTL = mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH
PROFILES = {"copter": survey.COPTER, "plane": survey.PLANE}


def lanes_then_rtl(profile: str) -> list[MissionItem]:
    """The survey up to the far end of its last lane, then RTL."""
    items = survey.mission_items(PROFILES[profile])
    far = max(
        i for i, it in enumerate(items) if it.command == mavlink.MAV_CMD_NAV_WAYPOINT and it.lat_deg != 0
    )
    lanes = [it for it in items[: far + 1]]
    last_lane_end = next(
        i
        for i, it in enumerate(lanes)
        if it.is_position
        and np.allclose(horizontal_to_enu(it.lat_deg, it.lon_deg, survey.HOME), (1000, 1050), atol=1)
    )
    cut = lanes[: last_lane_end + 1]
    return cut + [MissionItem(len(cut), RTL, mavlink.MAV_FRAME_MISSION, (0, 0, 0, 0))]


def enu_of(track) -> np.ndarray:
    return to_enu(np.array([(p.lat_deg, p.lon_deg, p.alt_m) for p in track]), survey.HOME)


@pytest.fixture
async def vehicle(request, start_sim):
    sim = await start_sim(SimConfig(profile=request.param, home=survey.HOME))
    sim.set_param("FENCE_TYPE", 5)  # the survey's inclusion polygon is the boundary
    sim.set_plan(FENCE, survey.fence_items())
    return sim


async def planned(sim: SimVehicle, mission: list[MissionItem], tmp_path):
    sim.set_plan(MISSION, mission)
    result = await plan_once(fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups"))
    assert result.status is PassStatus.UPLOADED, result.report.log
    return result


@pytest.mark.parametrize("vehicle", ["copter", "plane"], indirect=True)
async def test_the_missions_own_rtl_goes_round_the_zones_on_the_way_home(vehicle: SimVehicle, tmp_path):
    operators = lanes_then_rtl(vehicle.profile.name)
    vehicle.set_plan(MISSION, operators)
    straight = enu_of(vehicle.fly_now())  # the operator's mission as the autopilot would fly it
    result = await planned(vehicle, operators, tmp_path)
    world = result.planned.world
    rtl_seq = next(it.seq for it in vehicle.mission if it.command == RTL)
    flown = vehicle.fly_now()
    home_leg = [p for p in flown if p.target_seq == rtl_seq]
    margin = world.clearance_m
    straight_home = track_clearance(world, straight[-len(home_leg) :]).least_exclusion_m
    planned_home = track_clearance(world, enu_of(home_leg)).least_exclusion_m
    whole = track_clearance(world, enu_of(flown))
    print(
        f"{vehicle.profile.name}: the way home straight {straight_home:.1f} m, planned {planned_home:.1f} m"
    )
    assert straight_home < 0  # flown as the operator wrote it, RTL crosses the L-shaped zone
    assert planned_home >= margin - 1.0
    assert whole.least_exclusion_m >= margin - 1.0 and whole.outside_inclusion == 0
    end = enu_of(flown[-1:])[0]
    if vehicle.profile.name == "copter":  # landed at home
        assert np.hypot(*end[:2]) < 1.0 and end[2] < 0.5
    # the waypoints before the RTL take it round: the last one sees home in a straight line
    before_rtl = [it for it in vehicle.mission[:rtl_seq] if it.is_position][-1]
    last = horizontal_to_enu(before_rtl.lat_deg, before_rtl.lon_deg, survey.HOME)
    assert not segments_break(world, np.array([last]), np.zeros((1, 2)), margin - 0.5).any()


async def test_a_straight_rtl_switch_crosses_where_the_pass_warned(start_sim, tmp_path, connect_to):
    """RTL switched on at the first lane, the middle and the far waypoint of the planned survey: the flown
    return crosses a zone exactly where the pass's check said a straight return would."""
    sim = await start_sim(SimConfig(profile="copter", home=survey.HOME))
    sim.set_param("FENCE_TYPE", 5)
    sim.set_plan(FENCE, survey.fence_items())
    result = await planned(sim, survey.mission_items(survey.COPTER), tmp_path)
    check = result.planned.returns
    assert check is not None and check.crossed_zones, check
    world = result.planned.world
    conn = await connect_to(sim)
    target = (conn.autopilot.system_id, conn.autopilot.component_id)
    position_seqs = [it.seq for it in sim.mission[1:] if it.is_position]
    figures = []
    for at_seq in (position_seqs[2], position_seqs[len(position_seqs) // 2], position_seqs[-4]):
        sim.state = type(sim.state)()  # on the ground at home again
        sim.flight.time_scale = 0.0
        sim.current_seq = 1
        assert sim.flight.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert sim.flight.mission_start() == mavlink.MAV_RESULT_ACCEPTED
        async with asyncio.timeout(30):
            while sim.current_seq < at_seq:
                await asyncio.sleep(0)
        sim.flight.time_scale = 1.0  # real time while the ground station's RTL command arrives
        await command_long(
            conn.link,
            target,
            mavlink.MAV_CMD_DO_SET_MODE,
            (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, sim.profile.custom_mode_rtl),
            timeout_s=1.0,
            retries=3,
        )
        assert sim.flight.in_rtl
        here = np.array([[sim.state.east_m, sim.state.north_m]])
        start = len(sim.flight.track)
        sim.flight.time_scale = 0.0
        async with asyncio.timeout(30):
            while sim.flight.armed:
                await asyncio.sleep(0.01)
        home_track = enu_of(sim.flight.track[start:])
        closest = track_clearance(world, home_track).least_exclusion_m
        predicted = bool(segments_break(world, here, np.zeros((1, 2)), world.clearance_m - 0.5).any())
        figures.append((at_seq, closest, predicted))
        assert np.hypot(*home_track[-1][:2]) < 1.0  # straight home, landed there
        assert (closest < world.clearance_m - 0.5) == predicted, figures
    print("RTL switched at seq, closest approach on the way home, predicted to cross:", figures)
    assert any(pred for _, _, pred in figures)


async def test_the_service_reroutes_an_rtl_switched_on_at_the_far_corner(start_sim, tmp_path, connect_to):
    """The service (default configuration) watching the copter that flies its survey: the ground station
    switches to RTL at the far corner; the service holds, plans the way home round the L-shaped zone,
    uploads it and resumes; the copter lands at home keeping the margin all the way."""
    sim = await start_sim(SimConfig(profile="copter", home=survey.HOME))
    sim.set_param("FENCE_TYPE", 5)
    sim.set_plan(FENCE, survey.fence_items())
    sim.set_plan(MISSION, survey.mission_items(survey.COPTER))
    sim.flight.time_scale = 20.0
    service = Service(fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups"))
    stop = asyncio.Event()
    task = asyncio.create_task(service.run(stop))
    try:
        async with asyncio.timeout(30):
            while len(service.passes) < 1:
                await asyncio.sleep(0.05)
        assert service.passes[0].status is PassStatus.UPLOADED
        world = service.passes[0].planned.world
        assert sim.flight.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert sim.flight.mission_start() == mavlink.MAV_RESULT_ACCEPTED
        async with asyncio.timeout(60):
            while np.hypot(sim.state.east_m - 1000.0, sim.state.north_m - 1050.0) > 30.0:
                await asyncio.sleep(0.01)
        conn = await connect_to(sim)
        start = len(sim.flight.track)
        await command_long(
            conn.link,
            (conn.autopilot.system_id, conn.autopilot.component_id),
            mavlink.MAV_CMD_DO_SET_MODE,
            (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, sim.profile.custom_mode_rtl),
            timeout_s=1.0,
            retries=3,
        )
        async with asyncio.timeout(120):
            while sim.flight.armed:
                await asyncio.sleep(0.05)
    finally:
        stop.set()
        await asyncio.wait_for(task, 10)
    home_track = enu_of(sim.flight.track[start:])
    got = track_clearance(world, home_track)
    rerouted = [p for p in service.passes if "RTL rerouted" in p.report.text]
    print(f"RTL at the far corner, rerouted by the service: closest {got.least_exclusion_m:.1f} m")
    assert rerouted and rerouted[-1].status is PassStatus.UPLOADED, [p.report.log for p in service.passes]
    assert got.least_exclusion_m >= world.clearance_m - 1.0 and got.outside_inclusion == 0
    assert np.hypot(*home_track[-1][:2]) < 1.0 and sim.flight.landed_seq == sim.mission[-1].seq
