"""Transfers over a bad link: loss, duplicates, reordering, silence, cancellation, odd request orders."""

from __future__ import annotations

import asyncio
import contextlib
import time

import plans_fixtures as pf
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.connection import ConnectConfig
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.link import Link
from companion.mavlink.mission import MissionClient, MissionError, MissionResult, MissionType, TransferConfig
from companion.mavlink.params import ParamConfig
from companion.sim import MissionServerConfig, SimConfig

LOSSY = ConnectConfig(
    heartbeat_timeout_s=5.0,
    transfer=TransferConfig(timeout_s=0.2, retries=5),
    params=ParamConfig(timeout_s=0.2, retries=5),
)
BAD_LINK = dict(drop_in=0.2, drop_out=0.2, duplicate=0.1, reorder=0.1, reorder_delay_s=0.02)


def _sim_config(seed: int, abandon_s: float = 3.0, **missions) -> SimConfig:
    return SimConfig(
        seed=seed, missions=MissionServerConfig(rerequest_s=0.15, abandon_s=abandon_s, **missions)
    )


async def _attempt(coro) -> MissionError | None:
    """None on success; the MissionError otherwise, which over a lossy link must be TIMEOUT."""
    try:
        await coro
    except MissionError as exc:
        assert exc.result is MissionResult.TIMEOUT, exc
        return exc
    return None


async def test_50_item_mission_over_a_bad_link(start_sim, connect_to):
    sim = await start_sim(_sim_config(1))
    conn = await connect_to(sim, LOSSY)
    sim.faults.__dict__.update(BAD_LINK)
    items = pf.mission(sim.home, 50)
    if await _attempt(conn.mission.upload(items)) is not None:
        # ArduPilot writes a mission in place: a failed upload may leave a mix of old and new
        # items. It is reported as TIMEOUT, never as success; `safe_upload` restores the old plan.
        return
    assert pf.same_items(items, sim.mission)
    download = conn.mission.download()
    got = await download
    assert pf.same_items(items, got)


async def test_fence_over_a_bad_link_is_replaced_whole_or_not_at_all(start_sim, connect_to):
    sim = await start_sim(_sim_config(5, max_items={0: 700, 1: 100, 2: 20}))
    old = pf.fence(sim.home)
    sim.set_plan(MissionType.FENCE, old)
    conn = await connect_to(sim, LOSSY)
    new = (pf.fence(sim.home, shift_deg=0.0003) * 6)[:50]
    new = [it.with_seq(i) for i, it in enumerate(new)]
    sim.faults.__dict__.update(BAD_LINK)
    failed = await _attempt(conn.mission.upload(new, MissionType.FENCE))
    stored = sim.fence
    if failed is None:
        assert pf.same_items(new, stored)
    else:
        assert pf.same_items(old, stored) or pf.same_items(new, stored)
    got: list = []

    async def download():
        got.extend(await conn.mission.download(MissionType.FENCE))

    if await _attempt(download()) is None:
        assert pf.same_items(stored, got)


async def test_buffered_fence_keeps_the_old_one_when_the_upload_dies(start_sim, connect_to):
    sim = await start_sim(_sim_config(6, abandon_s=1.0))
    old = pf.fence(sim.home)
    sim.set_plan(MissionType.FENCE, old)
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=0.2, retries=2)))

    def on_request(msg):
        if msg.get_type() == "MISSION_REQUEST" and msg.seq == 4:
            sim.faults.drop_in = 1.0

    conn.link.add_listener(on_request)
    with pytest.raises(MissionError):
        await conn.mission.upload(pf.fence(sim.home, shift_deg=0.001), MissionType.FENCE)
    assert pf.same_items(old, sim.fence)


async def test_in_place_mission_is_a_mix_after_a_failed_upload(start_sim, connect_to):
    """ArduPilot's habit, simulated: the first items are new, the rest still old."""
    sim = await start_sim(_sim_config(6, abandon_s=1.0))
    old = pf.mission(sim.home, 12, alt_m=30.0)
    sim.set_plan(MissionType.MISSION, old)
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=0.2, retries=2)))

    def on_request(msg):
        if msg.get_type() == "MISSION_REQUEST" and msg.seq == 5:
            sim.faults.drop_in = 1.0

    conn.link.add_listener(on_request)
    new = pf.mission(sim.home, 12, alt_m=80.0)
    with pytest.raises(MissionError):
        await conn.mission.upload(new)
    stored = sim.mission
    assert pf.same_items(new[:5], stored[:5], skip_home=True)
    assert pf.same_items(old[5:], stored[5:])


async def test_all_or_nothing_mission_option(start_sim, connect_to):
    sim = await start_sim(_sim_config(6, abandon_s=1.0, mission_in_place=False))
    old = pf.mission(sim.home, 12, alt_m=30.0)
    sim.set_plan(MissionType.MISSION, old)
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=0.2, retries=2)))

    def on_request(msg):
        if msg.get_type() == "MISSION_REQUEST" and msg.seq == 5:
            sim.faults.drop_in = 1.0

    conn.link.add_listener(on_request)
    with pytest.raises(MissionError):
        await conn.mission.upload(pf.mission(sim.home, 12, alt_m=80.0))
    assert pf.same_items(old, sim.mission)


async def test_silent_link_mid_upload_times_out_in_the_configured_time(start_sim, connect_to):
    sim = await start_sim(_sim_config(7))
    config = ConnectConfig(transfer=TransferConfig(timeout_s=0.2, retries=5, verify_lost_ack=False))
    conn = await connect_to(sim, config)
    started = {}

    def on_request(msg):
        if msg.get_type() == "MISSION_REQUEST" and msg.seq == 10 and "t" not in started:
            started["t"] = time.monotonic()
            sim.faults.go_silent(30.0)

    conn.link.add_listener(on_request)
    t0 = time.monotonic()
    with pytest.raises(MissionError) as err:
        await conn.mission.upload(pf.mission(sim.home, 50))
    elapsed = time.monotonic() - started["t"]
    assert err.value.result is MissionResult.TIMEOUT
    assert 1.0 <= elapsed < 1.2 + 2.0  # (retries + 1) * timeout_s, with generous slack
    assert time.monotonic() - t0 < 10


async def test_silent_link_mid_download_times_out(start_sim, connect_to):
    sim = await start_sim(_sim_config(8))
    sim.set_plan(MissionType.MISSION, pf.mission(sim.home, 50))
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=0.2, retries=5)))

    def on_item(msg):
        if msg.get_type() == "MISSION_ITEM_INT" and msg.seq == 20:
            sim.faults.go_silent(30.0)

    conn.link.add_listener(on_item)
    t0 = time.monotonic()
    with pytest.raises(MissionError) as err:
        await conn.mission.download()
    assert err.value.result is MissionResult.TIMEOUT
    assert time.monotonic() - t0 < 5.0


async def test_cancelled_upload_leaves_nothing_running(start_sim, connect_to):
    sim = await start_sim(_sim_config(9))
    conn = await connect_to(sim)
    sim.faults.go_silent(30.0)  # let the count reach nobody, then cancel mid-retry
    before = set(asyncio.all_tasks())
    task = asyncio.create_task(conn.mission.upload(pf.mission(sim.home, 20)))
    await asyncio.sleep(0.2)
    task.cancel()
    with pytest.raises(asyncio.CancelledError):
        await task
    assert set(asyncio.all_tasks()) - before == set()
    assert not conn.link._subscriptions - {s for s in conn.link._subscriptions if s.types == frozenset()}
    sim.faults.speak()
    # the link works again and a new transfer goes through
    items = pf.mission(sim.home, 6)
    await conn.mission.upload(items)
    assert pf.same_items(items, sim.mission)


async def test_vehicle_cancel_is_reported(start_sim, connect_to):
    sim = await start_sim(_sim_config(10))
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=2.0, retries=5)))
    sim.config.missions.abandon_s = 0.5  # the vehicle gives up on a transfer gone silent

    def on_request(msg):
        if msg.get_type() == "MISSION_REQUEST" and msg.seq == 3:
            sim.faults.drop_in = 1.0

    conn.link.add_listener(on_request)
    with pytest.raises(MissionError) as err:
        await conn.mission.upload(pf.mission(sim.home, 10))
    assert err.value.result is MissionResult.CANCELLED
    assert ("upload_abandoned", 0, 3) in sim.missions.events


async def test_out_of_order_and_duplicate_requests_are_answered(udp_port):
    """A hand-driven vehicle asks for items out of order, twice, and in legacy and INT form."""
    vehicle = await Link.connect(f"udpin:127.0.0.1:{udp_port}", system_id=1, component_id=1)
    client_link = await Link.connect(f"udpout:127.0.0.1:{udp_port}")
    try:
        client = MissionClient(
            client_link,
            Autopilot(1, 1, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_TYPE_QUADROTOR),
            TransferConfig(timeout_s=1.0),
        )
        from companion.sim import DEFAULT_HOME

        items = pf.fence(DEFAULT_HOME)[:5]
        got: dict[int, object] = {}
        with vehicle.subscribe("MISSION_COUNT", "MISSION_ITEM_INT") as sub:
            upload = asyncio.create_task(client.upload(items, MissionType.FENCE))
            count = await sub.get(2.0)
            assert count.count == 5 and count.mission_type == MissionType.FENCE
            for seq, legacy in [
                (2, False),
                (0, True),
                (0, False),
                (4, True),
                (1, False),
                (3, True),
                (2, True),
            ]:
                encode = (
                    vehicle.mav.mission_request_encode if legacy else vehicle.mav.mission_request_int_encode
                )
                vehicle.send(encode(1, 191, seq, MissionType.FENCE))
                msg = await sub.get(2.0)
                assert msg.get_type() == "MISSION_ITEM_INT" and msg.seq == seq
                got[seq] = msg
            # a stray INVALID_SEQUENCE ack (ArduPilot's answer to a repeat) does not end the upload
            vehicle.send(vehicle.mav.mission_ack_encode(1, 191, mavlink.MAV_MISSION_INVALID_SEQUENCE, 1))
            await asyncio.sleep(0.1)
            assert not upload.done()
            vehicle.send(vehicle.mav.mission_ack_encode(1, 191, mavlink.MAV_MISSION_ACCEPTED, 1))
            await asyncio.wait_for(upload, 2.0)
        from companion.mavlink.items import MissionItem

        assert all(MissionItem.from_msg(got[i]).same_as(items[i]) for i in range(5))
    finally:
        await client_link.close()
        await vehicle.close()


async def test_nack_maps_to_result(udp_port):
    vehicle = await Link.connect(f"udpin:127.0.0.1:{udp_port}", system_id=1, component_id=1)
    client_link = await Link.connect(f"udpout:127.0.0.1:{udp_port}")
    try:
        client = MissionClient(client_link, Autopilot(1, 1, 3, 2), TransferConfig(timeout_s=1.0))
        with vehicle.subscribe("MISSION_COUNT") as sub:
            for code, result in [
                (mavlink.MAV_MISSION_DENIED, MissionResult.DENIED),
                (mavlink.MAV_MISSION_INVALID_PARAM3, MissionResult.INVALID_PARAM),
                (mavlink.MAV_MISSION_UNSUPPORTED_FRAME, MissionResult.UNSUPPORTED_FRAME),
            ]:
                upload = asyncio.create_task(client.upload(pf.rally(_home()), MissionType.RALLY))
                await sub.get(2.0)
                vehicle.send(vehicle.mav.mission_ack_encode(1, 191, code, MissionType.RALLY))
                with pytest.raises(MissionError) as err:
                    await asyncio.wait_for(upload, 2.0)
                assert err.value.result is result
    finally:
        await client_link.close()
        await vehicle.close()


def _home():
    from companion.sim import DEFAULT_HOME

    return DEFAULT_HOME


@contextlib.asynccontextmanager
async def _hand_driven(udp_port, autopilot: int, config: TransferConfig, alive: bool = False):
    """A vehicle link the test drives (system 1, component 1) and a MissionClient talking to it."""
    vehicle = await Link.connect(f"udpin:127.0.0.1:{udp_port}", system_id=1, component_id=1)
    client_link = await Link.connect(f"udpout:127.0.0.1:{udp_port}")
    try:
        ap = Autopilot(1, 1, autopilot, mavlink.MAV_TYPE_QUADROTOR)
        yield vehicle, MissionClient(client_link, ap, config, alive=lambda: alive)
    finally:
        await client_link.close()
        await vehicle.close()


async def _while_serving(vehicle_side, transfer):
    """`transfer` awaited while the test's vehicle side runs; that side is cancelled after."""
    server = asyncio.create_task(vehicle_side)
    try:
        return await transfer
    finally:
        server.cancel()


async def _download_with_silent_item(udp_port, *, patience_s: float, alive: bool, unanswered: int):
    """A hand-driven vehicle with a 3-item fence leaves `unanswered` requests of item 1 unanswered; the
    client gives up after 2 retries of 0.05 s, then asks on for `patience_s` while `alive`."""
    from companion.mavlink.items import MissionItem

    items = pf.fence(_home())[:3]
    async with _hand_driven(
        udp_port,
        mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
        TransferConfig(timeout_s=0.05, retries=2, patience_s=patience_s),
        alive=alive,
    ) as (vehicle, client):
        asked = {"item 1": 0}

        async def answer():
            with vehicle.subscribe("MISSION_REQUEST_LIST", "MISSION_REQUEST_INT", "MISSION_ACK") as sub:
                while True:
                    msg = await sub.get(5.0)
                    if msg.get_type() == "MISSION_REQUEST_LIST":
                        vehicle.send(vehicle.mav.mission_count_encode(1, 191, 3, MissionType.FENCE))
                    elif msg.get_type() == "MISSION_REQUEST_INT":
                        if msg.seq == 1 and asked["item 1"] < unanswered:
                            asked["item 1"] += 1
                            continue
                        item = MissionItem.from_msg(items[msg.seq].to_msg(1, 191))
                        vehicle.send(item.to_msg(1, 191))

        got = await _while_serving(answer(), client.download(MissionType.FENCE))
    return got, asked["item 1"]


async def test_patience_carries_a_download_past_its_retries_while_the_heartbeat_comes(udp_port):
    got, asked = await _download_with_silent_item(udp_port, patience_s=5.0, alive=True, unanswered=8)
    assert len(got) == 3 and asked == 8  # 8 requests unanswered, where 3 tries would have failed it


@pytest.mark.parametrize(("patience_s", "alive"), [(0.0, True), (5.0, False)], ids=["no-patience", "dead"])
async def test_without_patience_or_heartbeat_the_retries_end_a_download(udp_port, patience_s, alive):
    with pytest.raises(MissionError) as err:
        await _download_with_silent_item(udp_port, patience_s=patience_s, alive=alive, unanswered=8)
    assert err.value.result is MissionResult.TIMEOUT and "no item 1 of 3 after 3 tries" in str(err.value)


async def _upload_to_hand_driven_vehicle(
    udp_port, *, final_ack: int | None, store_other: bool = False, late_ack: int = mavlink.MAV_MISSION_ERROR
):
    """A hand-driven vehicle takes a 3-item fence, then ends with `final_ack` (None: the ack is lost) and
    answers any later item with `late_ack` (ArduPilot: MAV_MISSION_ERROR once its transfer has ended;
    PX4: ACCEPTED again for a repeat of the last item); a download returns what it stored
    (`store_other`: not what was sent). Returns (upload result, items sent after the last request,
    downloads asked for)."""
    from companion.mavlink.items import MissionItem

    items = pf.fence(_home())[:3]
    stored: list[MissionItem] = []
    late = {"items": 0, "downloads": 0}
    async with _hand_driven(
        udp_port, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, TransferConfig(timeout_s=0.05, retries=2)
    ) as (vehicle, client):

        async def vehicle_side():
            fence = MissionType.FENCE
            with vehicle.subscribe(
                "MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_REQUEST_LIST", "MISSION_REQUEST_INT"
            ) as sub:
                await sub.get(2.0)  # the count
                for seq in range(3):
                    vehicle.send(vehicle.mav.mission_request_int_encode(1, 191, seq, fence))
                    stored.append(MissionItem.from_msg(await sub.get(2.0)))
                if store_other:
                    stored[1] = items[2].with_seq(1)
                if final_ack is not None:
                    vehicle.send(vehicle.mav.mission_ack_encode(1, 191, final_ack, fence))
                while True:
                    msg = await sub.get(10.0)
                    kind = msg.get_type()
                    if kind == "MISSION_ITEM_INT":
                        late["items"] += 1
                        vehicle.send(vehicle.mav.mission_ack_encode(1, 191, late_ack, fence))
                    elif kind == "MISSION_REQUEST_LIST":
                        late["downloads"] += 1
                        vehicle.send(vehicle.mav.mission_count_encode(1, 191, 3, fence))
                    elif kind == "MISSION_REQUEST_INT":
                        vehicle.send(stored[msg.seq].to_msg(1, 191))

        got = await _while_serving(vehicle_side(), client.upload(items, MissionType.FENCE))
    return got, late["items"], late["downloads"]


async def test_a_lost_final_ack_on_ardupilot_is_settled_by_the_read_back(udp_port):
    result, late, downloads = await _upload_to_hand_driven_vehicle(udp_port, final_ack=None)
    assert result == 0 and late == 1 and downloads == 1  # the last item again: ERROR; read back, equal


async def test_a_lost_final_ack_on_px4_is_drawn_again_by_the_last_item(udp_port):
    result, late, downloads = await _upload_to_hand_driven_vehicle(
        udp_port, final_ack=None, late_ack=mavlink.MAV_MISSION_ACCEPTED
    )
    assert result == 0 and late == 1 and downloads == 0  # the repeat's ACCEPTED ends it: no read-back


async def test_an_error_ack_after_the_last_item_is_settled_by_the_read_back(udp_port):
    result, late, downloads = await _upload_to_hand_driven_vehicle(
        udp_port, final_ack=mavlink.MAV_MISSION_ERROR
    )
    assert result == 0 and late == 0 and downloads == 1


async def test_an_error_ack_with_another_plan_stored_fails_the_upload(udp_port):
    with pytest.raises(MissionError) as err:
        await _upload_to_hand_driven_vehicle(udp_port, final_ack=mavlink.MAV_MISSION_ERROR, store_other=True)
    assert err.value.result is MissionResult.TIMEOUT
    assert "an ERROR ack after the last item and the vehicle holds another plan" in str(err.value)


async def _download_from_vehicle_that_drops_the_transfer(udp_port, *, patience_s: float):
    """A hand-driven vehicle as PX4 is after its protocol timeout: it sends item 0 of a 3-item fence,
    then ignores item requests without a word until a new MISSION_REQUEST_LIST, after which it answers
    only requests in order from 0. Returns (items, list requests seen)."""
    from companion.mavlink.items import MissionItem

    items = pf.fence(_home())[:3]
    lists = {"n": 0}
    async with _hand_driven(
        udp_port,
        mavlink.MAV_AUTOPILOT_PX4,
        TransferConfig(timeout_s=0.05, retries=2, patience_s=patience_s),
        alive=True,
    ) as (vehicle, client):

        async def answer():
            expected: int | None = None  # the next seq the vehicle's side of the download takes
            with vehicle.subscribe("MISSION_REQUEST_LIST", "MISSION_REQUEST_INT") as sub:
                while True:
                    msg = await sub.get(5.0)
                    if msg.get_type() == "MISSION_REQUEST_LIST":
                        lists["n"] += 1
                        expected = 0
                        vehicle.send(vehicle.mav.mission_count_encode(1, 191, 3, MissionType.FENCE))
                    elif expected is not None and msg.seq in (expected, expected - 1):
                        vehicle.send(MissionItem.from_msg(items[msg.seq].to_msg(1, 191)).to_msg(1, 191))
                        expected = max(expected, msg.seq + 1)
                        if lists["n"] == 1 and msg.seq == 0:
                            expected = None  # its side of the transfer ends here, unannounced

        got = await _while_serving(answer(), client.download(MissionType.FENCE))
    return got, lists["n"]


async def test_a_download_the_vehicle_dropped_is_started_again_while_patience_lasts(udp_port):
    got, lists = await _download_from_vehicle_that_drops_the_transfer(udp_port, patience_s=5.0)
    assert [i.seq for i in got] == [0, 1, 2] and lists == 2


async def test_a_dropped_download_without_patience_fails_with_the_item_it_waited_for(udp_port):
    with pytest.raises(MissionError) as err:
        await _download_from_vehicle_that_drops_the_transfer(udp_port, patience_s=0.0)
    assert err.value.result is MissionResult.TIMEOUT and "no item 1 of 3 after 3 tries" in str(err.value)


async def test_a_repeated_count_draws_a_lost_item_request_again(udp_port):
    """PX4 repeats MISSION_COUNT until the first item is asked for, and after its protocol timeout (1 s
    here) ignores the download. The first request lost, the client asks again on the repeat: without
    patience or a retry, its 2 s step timeout would have failed the download."""
    from companion.mavlink.items import MissionItem

    items = pf.fence(_home())[:3]
    seen = {"lists": 0, "requests of 0": 0}
    async with _hand_driven(
        udp_port, mavlink.MAV_AUTOPILOT_PX4, TransferConfig(timeout_s=2.0, retries=0)
    ) as (vehicle, client):

        async def answer():
            count = vehicle.mav.mission_count_encode(1, 191, 3, MissionType.FENCE)
            with vehicle.subscribe("MISSION_REQUEST_LIST", "MISSION_REQUEST_INT") as sub:
                asked, listed_at = False, 0.0
                while True:
                    try:
                        msg = await sub.get(0.05)
                    except TimeoutError:
                        if seen["lists"] and not asked and time.monotonic() - listed_at < 1.0:
                            vehicle.send(count)  # its count again, until item 0 is asked for
                        continue
                    if msg.get_type() == "MISSION_REQUEST_LIST":
                        seen["lists"] += 1
                        listed_at = time.monotonic()
                        vehicle.send(count)
                        continue
                    if not asked and time.monotonic() - listed_at >= 1.0:
                        continue  # its side of the download timed out: ignored without a word
                    if msg.seq == 0:
                        seen["requests of 0"] += 1
                        if seen["requests of 0"] == 1:
                            continue  # lost
                    asked = True
                    vehicle.send(MissionItem.from_msg(items[msg.seq].to_msg(1, 191)).to_msg(1, 191))

        got = await _while_serving(answer(), client.download(MissionType.FENCE))
    assert [i.seq for i in got] == [0, 1, 2] and seen == {"lists": 1, "requests of 0": 2}


@pytest.mark.parametrize("autopilot", [mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink.MAV_AUTOPILOT_PX4])
async def test_invalid_sequence_after_a_repeat_draws_the_next_item_at_once_on_ardupilot(udp_port, autopilot):
    """The request for item 3 is lost: the client repeats item 2 after its step timeout and ArduPilot
    answers INVALID_SEQUENCE (it holds 2 and waits for 3). The client then sends item 3 unasked, which
    ArduPilot takes, instead of waiting a second or more for ArduPilot's own re-request. Not on PX4."""
    from companion.mavlink.items import MissionItem

    items = pf.fence(_home())[:5]
    fence = MissionType.FENCE
    async with _hand_driven(udp_port, autopilot, TransferConfig(timeout_s=0.05, retries=20)) as (
        vehicle,
        client,
    ):
        got: list[int] = []

        async def vehicle_side():
            with vehicle.subscribe("MISSION_COUNT", "MISSION_ITEM_INT") as sub:
                await sub.get(2.0)  # the count
                expected = 0
                for seq in range(3):
                    vehicle.send(vehicle.mav.mission_request_int_encode(1, 191, seq, fence))
                    got.append((await sub.get(2.0)).seq)
                expected = 3  # the request for 3 was "lost": nothing asked
                while expected < 5:
                    msg = await sub.get(3.0)
                    if msg.seq != expected:  # ArduPilot's answer to an item it does not expect
                        vehicle.send(
                            vehicle.mav.mission_ack_encode(
                                1, 191, mavlink.MAV_MISSION_INVALID_SEQUENCE, fence
                            )
                        )
                        if autopilot == mavlink.MAV_AUTOPILOT_PX4 and len(got) < 8:
                            got.append(-msg.seq)  # PX4 client: only repeats, never the next unasked
                            continue
                        if autopilot == mavlink.MAV_AUTOPILOT_PX4:
                            vehicle.send(vehicle.mav.mission_request_int_encode(1, 191, expected, fence))
                        continue
                    assert MissionItem.from_msg(msg).same_as(items[expected])
                    got.append(msg.seq)
                    expected += 1
                    if expected < 5:
                        vehicle.send(vehicle.mav.mission_request_int_encode(1, 191, expected, fence))
                vehicle.send(vehicle.mav.mission_ack_encode(1, 191, mavlink.MAV_MISSION_ACCEPTED, fence))
                await asyncio.sleep(10)

        await asyncio.wait_for(_while_serving(vehicle_side(), client.upload(items, fence)), 10)
    if autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
        assert got == [0, 1, 2, 3, 4] and client.sent_unasked == 1
    else:
        assert client.sent_unasked == 0 and got[-2:] == [3, 4] and -2 in got
