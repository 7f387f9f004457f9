"""MAVLink 2 signing: a signed link works; unsigned or wrongly signed senders are refused."""

from __future__ import annotations

import plans_fixtures as pf
import pytest

from companion.mavlink.connection import ConnectConfig
from companion.mavlink.heartbeat import HeartbeatError
from companion.mavlink.params import ParamConfig, ParamError
from companion.mavlink.signing import SigningConfig, key_from_text
from companion.sim import SimConfig

KEY = key_from_text("geoplan test passphrase")


async def test_signed_link_works(start_sim, connect_to):
    sim = await start_sim(SimConfig(signing_key=KEY))
    conn = await connect_to(sim, ConnectConfig(signing=SigningConfig(KEY), heartbeat_timeout_s=3))
    assert (await conn.params.get("ROLL_LIMIT_DEG")).value == 45.0
    items = pf.mission(sim.home, 10)
    await conn.mission.upload(items)
    assert pf.same_items(items, await conn.mission.download())
    assert sim.link.stats.rejected == 0 and conn.link.stats.rejected == 0


async def test_unsigned_sender_is_refused(start_sim, connect_to):
    sim = await start_sim(SimConfig(signing_key=KEY))
    conn = await connect_to(sim, ConnectConfig(params=ParamConfig(timeout_s=0.2, retries=1)))
    with pytest.raises(ParamError):
        await conn.params.get("ROLL_LIMIT_DEG")
    assert sim.link.stats.rejected > 0


async def test_wrongly_signed_sender_is_refused_both_ways(start_sim, connect_to):
    sim = await start_sim(SimConfig(signing_key=KEY))
    with pytest.raises(HeartbeatError):
        await connect_to(
            sim, ConnectConfig(signing=SigningConfig(key_from_text("wrong")), heartbeat_timeout_s=1.5)
        )
    assert sim.link.stats.rejected > 0


async def test_signing_optional_accepts_unsigned(start_sim, connect_to):
    sim = await start_sim(SimConfig(signing_key=KEY, require_signing=False))
    conn = await connect_to(sim)
    assert (await conn.params.get("FENCE_TYPE")).value == 7


async def test_client_allows_listed_unsigned_messages(start_sim, connect_to):
    """A signing client hears an unsigned vehicle only for the message ids the user allows."""
    sim = await start_sim()
    heartbeat_only = SigningConfig(KEY, allow_unsigned=frozenset({0}))  # HEARTBEAT
    conn = await connect_to(
        sim,
        ConnectConfig(
            signing=heartbeat_only, heartbeat_timeout_s=3, params=ParamConfig(timeout_s=0.2, retries=1)
        ),
    )
    assert conn.autopilot.system_id == 1
    with pytest.raises(ParamError):
        await conn.params.get("FENCE_TYPE")
    assert conn.link.stats.rejected > 0
