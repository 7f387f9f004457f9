"""Our client against the simulated vehicle over real loopback sockets."""

from __future__ import annotations

import asyncio

import plans_fixtures as pf
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.heartbeat import Flavour
from companion.mavlink.mission import MissionError, MissionResult, MissionType
from companion.mavlink.params import ParamError, ParamResult
from companion.mavlink.telemetry import Telemetry
from companion.sim import MissionServerConfig, SimConfig


async def test_finds_the_autopilot_from_its_heartbeat(vehicle):
    ap = vehicle.autopilot
    assert (ap.system_id, ap.component_id) == (1, 1)
    assert ap.flavour is Flavour.ARDUPILOT
    assert ap.vehicle_type == mavlink.MAV_TYPE_FIXED_WING
    assert vehicle.heartbeat.alive


async def test_lost_heartbeat_is_noticed(sim, connect_to):
    conn = await connect_to(sim)
    conn.heartbeat.lost_after_s = 0.5
    sim.faults.go_silent(5.0)
    await asyncio.wait_for(conn.heartbeat.lost.wait(), 4.0)
    assert not conn.heartbeat.alive


@pytest.mark.parametrize(
    "profile,name,value",
    [
        ("plane", "ROLL_LIMIT_DEG", 45.0),
        ("plane", "AIRSPEED_CRUISE", 22.0),
        ("plane", "FENCE_TYPE", 7),
        ("plane-legacy", "LIM_ROLL_CD", 4500),
        ("plane-legacy", "TRIM_ARSPD_CM", 2200),
        ("copter", "WPNAV_SPEED", 1000.0),
        ("copter", "WPNAV_RADIUS", 200.0),
    ],
)
@pytest.mark.parametrize("identity", ["ardupilot", "px4"])
async def test_param_read_decodes_both_encodings(start_sim, connect_to, profile, name, value, identity):
    sim = await start_sim(SimConfig(profile=profile, identity=identity))
    conn = await connect_to(sim)
    assert conn.autopilot.flavour is (Flavour.PX4 if identity == "px4" else Flavour.ARDUPILOT)
    param = await conn.params.get(name)
    assert param.value == value
    assert isinstance(param.value, type(value))


async def test_px4_integer_is_not_the_cast_float(start_sim, connect_to):
    """Byte-wise encoding puts the integer's bytes in the float: a cast decode would be wrong."""
    sim = await start_sim(SimConfig(profile="plane-legacy", identity="px4"))
    conn = await connect_to(sim)
    with conn.link.subscribe("PARAM_VALUE") as sub:
        assert (await conn.params.get("LIM_ROLL_CD")).value == 4500
        raw = await sub.get(1.0)
    assert raw.param_value != 4500.0


async def test_read_all_reports_progress(vehicle, sim):
    seen = []
    params = await vehicle.params.get_all(lambda got, total: seen.append((got, total)))
    assert set(params) == {n for n, _, _ in sim.profile.params}
    assert seen[-1] == (len(params), len(params))
    assert params["FENCE_ALT_MAX"].value == 120.0


async def test_read_all_survives_loss(start_sim, connect_to):
    sim = await start_sim(SimConfig(seed=3))
    conn = await connect_to(sim)
    sim.faults.drop_out = 0.3
    params = await conn.params.get_all()
    assert len(params) == len(sim.profile.params)


@pytest.mark.parametrize("identity", ["ardupilot", "px4"])
async def test_param_set(start_sim, connect_to, identity):
    sim = await start_sim(SimConfig(profile="copter", identity=identity))
    conn = await connect_to(sim)
    echo = await conn.params.set("FENCE_ENABLE", 1)
    assert echo.value == 1 and sim.param("FENCE_ENABLE") == 1
    await conn.params.set("WPNAV_SPEED", 1250.5)
    assert sim.param("WPNAV_SPEED") == 1250.5
    with pytest.raises(ParamError) as err:
        await conn.params.set("FENCE_TYPE", 2.5)
    assert err.value.result is ParamResult.WRONG_TYPE


async def test_unknown_param_is_not_found(vehicle):
    with pytest.raises(ParamError) as err:
        await vehicle.params.get("NO_SUCH_PARAM")
    assert err.value.result is ParamResult.NOT_FOUND


async def test_home_and_position_streamed(vehicle, sim):
    home = await vehicle.telemetry.home()
    assert home.lat_deg == pytest.approx(sim.home.lat_deg, abs=1e-7)
    assert home.alt_msl_m == pytest.approx(sim.home.alt_m, abs=1e-3)
    pos = await vehicle.telemetry.position(fresh=True)
    assert pos.lon_deg == pytest.approx(sim.home.lon_deg, abs=1e-7)
    assert pos.rel_alt_m == pytest.approx(0.0, abs=1e-3)


async def test_home_requested_when_not_streamed(start_sim, connect_to):
    sim = await start_sim(SimConfig(stream_home=False))
    conn = await connect_to(sim)
    with conn.link.subscribe("COMMAND_ACK") as acks:
        home = await conn.telemetry.home(timeout_s=3.0)
        ack = await acks.get(1.0)
    assert ack.command == mavlink.MAV_CMD_REQUEST_MESSAGE
    assert home.lon_deg == pytest.approx(sim.home.lon_deg, abs=1e-7)


async def test_mission_current_ids_change_with_the_plan(vehicle, sim):
    before = await vehicle.telemetry.mission_current(fresh=True)
    assert before.mission_id != 0 and before.fence_id != 0
    opaque = await vehicle.mission.upload(pf.fence(sim.home), MissionType.FENCE)
    after = await vehicle.telemetry.mission_current(fresh=True)
    assert after.fence_id != before.fence_id and after.fence_id == opaque
    assert after.mission_id == before.mission_id
    download = await vehicle.mission.download_with_id(MissionType.FENCE)
    assert download.opaque_id == opaque


async def test_statustext_both_ways(vehicle, sim):
    texts = vehicle.telemetry.statustexts()
    first = asyncio.ensure_future(texts.__anext__())
    await asyncio.sleep(0)  # the iterator subscribes on its first step
    sim.send_statustext("Fence breached")
    got = await asyncio.wait_for(first, 2.0)
    assert got.text == "Fence breached" and got.system_id == 1
    await texts.aclose()
    long_text = "geoplan: replanned 3 legs around 2 zones, 14 items uploaded and verified"
    with sim.link.subscribe("STATUSTEXT") as sub:
        vehicle.telemetry.send_statustext(long_text, mavlink.MAV_SEVERITY_NOTICE)
        chunks = [await sub.get(1.0), await sub.get(1.0)]
    assert chunks[0].get_srcComponent() == 191
    assert "".join(c.text for c in chunks) == long_text
    sim_side = Telemetry(sim.link, vehicle.heartbeat.autopilot)  # type: ignore[arg-type]
    sim_side.close()


@pytest.mark.parametrize("request_int", [False, True])
async def test_mission_round_trip(start_sim, connect_to, request_int):
    sim = await start_sim(SimConfig(missions=MissionServerConfig(request_int=request_int)))
    conn = await connect_to(sim)
    items = pf.mission(sim.home, 30)
    await conn.mission.upload(items)
    assert pf.same_items(items, sim.mission)
    got = await conn.mission.download()
    assert [i.seq for i in got] == list(range(30))
    assert pf.same_items(items, got)


async def test_fence_and_rally_round_trip_and_clear(vehicle, sim):
    fence, rally = pf.fence(sim.home), pf.rally(sim.home)
    await vehicle.mission.upload(fence, MissionType.FENCE)
    await vehicle.mission.upload(rally, MissionType.RALLY)
    assert pf.same_items(fence, await vehicle.mission.download(MissionType.FENCE))
    assert pf.same_items(rally, await vehicle.mission.download(MissionType.RALLY))
    assert pf.same_items(fence, sim.fence) and pf.same_items(rally, sim.rally)
    await vehicle.mission.clear(MissionType.FENCE)
    assert sim.fence == [] and len(sim.rally) == 3
    assert await vehicle.mission.download(MissionType.FENCE) == []


async def test_mission_clear_keeps_home(vehicle, sim):
    await vehicle.mission.upload(pf.mission(sim.home, 8))
    await vehicle.mission.clear(MissionType.MISSION)
    got = await vehicle.mission.download()
    assert len(got) == 1 and got[0].lat_deg == pytest.approx(sim.home.lat_deg, abs=1e-7)


async def test_no_space_is_reported(start_sim, connect_to):
    sim = await start_sim(SimConfig(missions=MissionServerConfig(max_items={0: 10, 1: 5, 2: 2})))
    conn = await connect_to(sim)
    before = sim.fence
    with pytest.raises(MissionError) as err:
        await conn.mission.upload(pf.fence(sim.home), MissionType.FENCE)
    assert err.value.result is MissionResult.NO_SPACE
    assert sim.fence == before
    sim.config.missions.refuse_uploads = True
    with pytest.raises(MissionError) as err:
        await conn.mission.upload(pf.mission(sim.home, 3))
    assert err.value.result is MissionResult.NO_SPACE


async def test_tcp_link(start_sim, connect_to):
    import socket

    from conftest import free_port

    port = free_port(socket.SOCK_STREAM)
    sim = await start_sim(url=f"tcpin:127.0.0.1:{port}")
    conn = await connect_to(sim, url=f"tcp:127.0.0.1:{port}")
    assert (await conn.params.get("ROLL_LIMIT_DEG")).value == 45.0
    items = pf.mission(sim.home, 12)
    await conn.mission.upload(items)
    assert pf.same_items(items, await conn.mission.download())


async def test_sim_answers_legacy_request_with_mission_item(vehicle, sim):
    await vehicle.mission.upload(pf.mission(sim.home, 5))
    link = vehicle.link
    with link.subscribe("MISSION_ITEM") as sub:
        link.send(link.mav.mission_request_encode(1, 1, 2, 0))
        item = await sub.get(1.0)
    assert item.seq == 2 and item.x == pytest.approx(sim.mission[2].lat_deg, abs=1e-5)


async def test_a_mode_change_in_the_heartbeat_wakes_the_watch_before_its_poll(sim, connect_to):
    """The RTL watch need not wait for its poll: the next autopilot heartbeat with another custom_mode
    wakes it ("mode"); with no change the poll runs out ("poll"); a stop wins ("stop")."""
    from companion.service.return_watch import wake

    conn = await connect_to(sim)
    stop = asyncio.Event()
    assert await wake(stop, conn.heartbeat, 1.5) == "poll"
    waiting = asyncio.ensure_future(wake(stop, conn.heartbeat, 30.0))
    await asyncio.sleep(0)
    sim.flight.set_mode(sim.profile.custom_mode_rtl)
    assert await asyncio.wait_for(waiting, 5.0) == "mode"
    assert conn.heartbeat.custom_mode == sim.profile.custom_mode_rtl
    stop.set()
    assert await wake(stop, conn.heartbeat, 30.0) == "stop"
