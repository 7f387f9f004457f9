"""Fixtures: free loopback ports, a running simulated vehicle, our client connected to it."""

from __future__ import annotations

import asyncio
import socket
import sys
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path

import pytest

from companion.mavlink.connection import ConnectConfig, Connection, connect
from companion.mavlink.mission import TransferConfig
from companion.mavlink.params import ParamConfig
from companion.sim import Faults, SimConfig, SimVehicle

sys.path.insert(0, str(Path(__file__).parent))  # plans_fixtures, free_port for the test modules


def free_port(kind: int = socket.SOCK_DGRAM) -> int:
    """A port nothing listens on now (bound and released by the OS)."""
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def udp_port() -> int:
    return free_port()


FAST = ConnectConfig(
    heartbeat_timeout_s=5.0,
    transfer=TransferConfig(timeout_s=0.5, retries=5),
    params=ParamConfig(timeout_s=0.5, retries=3),
)

StartSim = Callable[..., Awaitable[SimVehicle]]
Connect = Callable[..., Awaitable[Connection]]


@pytest.fixture
async def start_sim() -> AsyncIterator[StartSim]:
    """start_sim(config=None, faults=None, url=None) -> a running SimVehicle (udpin on a free port)."""
    sims: list[SimVehicle] = []

    async def start(config: SimConfig | None = None, faults: Faults | None = None, url: str | None = None):
        sim = SimVehicle(config or SimConfig(), faults)
        await sim.start(url or f"udpin:127.0.0.1:{free_port()}")
        sims.append(sim)
        return sim

    yield start
    for sim in sims:
        await sim.stop()


@pytest.fixture
async def connect_to() -> AsyncIterator[Connect]:
    """connect_to(sim, config=FAST) -> our client connected to the sim."""
    conns: list[Connection] = []

    async def open_(sim: SimVehicle, config: ConnectConfig = FAST, url: str | None = None) -> Connection:
        assert sim.address is not None
        conn = await connect(url or f"udpout:127.0.0.1:{sim.address[1]}", config)
        conns.append(conn)
        return conn

    yield open_
    for conn in conns:
        await conn.close()


@pytest.fixture
async def sim(start_sim) -> SimVehicle:
    return await start_sim()


@pytest.fixture
async def vehicle(sim, connect_to) -> Connection:
    return await connect_to(sim)


@pytest.fixture
async def mission_raw(start_sim):
    """MAVSDK's MissionRaw plugin connected to the simulated copter (its QGC importer needs a system)."""
    pytest.importorskip("mavsdk")
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync

    try:
        sdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    except Exception as exc:  # the bundled native library cannot load here
        pytest.skip(f"MAVSDK's native library cannot start: {exc}")
    try:
        port = free_port()
        await asyncio.wait_for(sdk.add_any_connection(f"udpin://127.0.0.1:{port}"), 10)
        await start_sim(SimConfig(profile="copter"), url=f"udpout:127.0.0.1:{port}")
        system = await asyncio.wait_for(sdk.first_autopilot(timeout_s=10.0), 15)
        assert system is not None, "MAVSDK did not discover the simulated vehicle"
        yield MissionRawAsync(system)
    finally:
        sdk.destroy()
