"""Fixtures for the service's system tests: a MAVSDK ground station, the demo plan, a fast service config.

MAVSDK (its `mission_raw` plugin) plays the operator's ground station: an
independent implementation of the mission protocol uploads the fence and
the mission to the simulated vehicle and downloads the result, so the
service is checked against a client that is not ours.
"""

from __future__ import annotations

import asyncio
import math
import socket
from collections.abc import AsyncIterator
from dataclasses import replace
from importlib import resources
from pathlib import Path

import pytest

from companion.files.plans import Plan, load_plan
from companion.mavlink.items import MissionItem
from companion.service.config import ConnectionConfig, ServiceConfig, UploadConfig, WatchConfig

mavsdk = pytest.importorskip("mavsdk.asyncio")
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk  # noqa: E402
from mavsdk.asyncio.plugins.mission_raw import MissionRawAsync  # noqa: E402
from mavsdk.plugins.mission_raw import MissionItem as RawItem  # noqa: E402

MAVSDK_TIMEOUT_S = 30.0


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def demo_plan() -> Plan:
    with resources.as_file(resources.files("companion.data") / "demo_survey.plan") as path:
        return load_plan(path)


def fast_config(url: str, backup_dir: Path, **planning) -> ServiceConfig:
    """Short protocol steps (loopback), but a stalled transfer is given up only after 8 s, as ArduPilot does:
    under loss the vehicle's re-requests (every 1 s) are what carries an upload on."""
    cfg = ServiceConfig(
        connection=ConnectionConfig(
            url=url, heartbeat_timeout_s=5.0, transfer_timeout_s=0.4, transfer_retries=20, param_timeout_s=0.4
        ),
        upload=UploadConfig(attempts=2, restore_attempts=6, restore_backoff_s=0.5),
        watch=WatchConfig(poll_interval_s=0.3, backoff_initial_s=0.2, backoff_max_s=1.0),
    )
    cfg = replace(cfg, backup=replace(cfg.backup, dir=str(backup_dir)))
    if planning:
        cfg = replace(cfg, planning=replace(cfg.planning, **planning))
    return cfg


# ---------------------------------------------------------------- MAVSDK as the ground station


def to_raw(item: MissionItem, mission_type: int) -> RawItem:
    """Our typed item as MAVSDK's MISSION_ITEM_INT mirror (x/y in 1e7 degrees for global frames)."""
    msg = item.to_msg(1, 1)
    return RawItem(
        item.seq,
        msg.frame,
        msg.command,
        int(item.current),
        int(item.autocontinue),
        msg.param1,
        msg.param2,
        msg.param3,
        msg.param4,
        msg.x,
        msg.y,
        msg.z,
        mission_type,
    )


def from_raw(raw: RawItem) -> MissionItem:
    global_frame = raw.frame in (0, 3, 5, 6, 10, 11)
    scale = 1e7 if global_frame else 1.0
    return MissionItem(
        seq=raw.seq,
        command=raw.command,
        frame=raw.frame,
        params=(raw.param1, raw.param2, raw.param3, raw.param4),
        lat_deg=raw.x / scale,
        lon_deg=raw.y / scale,
        alt_m=raw.z,
        current=bool(raw.current),
        autocontinue=bool(raw.autocontinue),
        mission_type=raw.mission_type,
    )


class GroundStation:
    """MAVSDK connected to the simulated vehicle, with the calls the tests make."""

    def __init__(self, mavsdk_: Mavsdk, mission_raw: MissionRawAsync) -> None:
        self.mavsdk = mavsdk_
        self.mission_raw = mission_raw

    async def upload_mission(self, items: list[MissionItem]) -> None:
        """Upload a mission; ArduPilot's seq 0 (home) is sent as it is, marked current (MAVSDK wants one)."""
        raws = [to_raw(replace(it, seq=i, current=(i == 0)), 0) for i, it in enumerate(items)]
        await asyncio.wait_for(self.mission_raw.upload_mission(raws), MAVSDK_TIMEOUT_S)

    async def upload_fence(self, items: list[MissionItem]) -> None:
        raws = [to_raw(it.with_seq(i), 1) for i, it in enumerate(items)]
        await asyncio.wait_for(self.mission_raw.upload_geofence(raws), MAVSDK_TIMEOUT_S)

    async def download_mission(self) -> list[MissionItem]:
        return [
            from_raw(r) for r in await asyncio.wait_for(self.mission_raw.download_mission(), MAVSDK_TIMEOUT_S)
        ]


async def open_ground_station(sim_port: int) -> tuple[Mavsdk, GroundStation]:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    m = Mavsdk(cfg)
    await m.add_any_connection(f"udpout://127.0.0.1:{sim_port}")
    system = await m.first_autopilot(timeout_s=10.0)
    if system is None:
        m.destroy()
        raise RuntimeError("MAVSDK found no autopilot on the simulated vehicle")
    return m, GroundStation(m, MissionRawAsync(system))


@pytest.fixture
async def ground_station_for() -> AsyncIterator:
    """ground_station_for(sim) -> a GroundStation (MAVSDK) talking to that simulated vehicle."""
    opened: list[Mavsdk] = []

    async def open_(sim) -> GroundStation:
        m, gs = await open_ground_station(sim.address[1])
        opened.append(m)
        return gs

    yield open_
    for m in opened:
        m.destroy()


# ---------------------------------------------------------------- independent geometry checks


async def polls_done(service, n: int, timeout_s: float = 30.0) -> None:
    """Wait until `n` more watch polls have finished (the counter counts polls begun)."""
    target = service.memory.polls + n + 1
    async with asyncio.timeout(timeout_s):
        while service.memory.polls < target:
            await asyncio.sleep(0.02)


def polyline_enu(items: list[MissionItem], home) -> list[tuple[int, tuple[float, float, float]]]:
    """(seq, ENU point) of every position item, home first, with the sim's own conversion."""
    from companion.sim.nav import mission_targets

    return [(0, (0.0, 0.0, 0.0))] + mission_targets(items, home)


def turn_angle_deg(a, b, c) -> float:
    u = (b[0] - a[0], b[1] - a[1])
    v = (c[0] - b[0], c[1] - b[1])
    nu, nv = math.hypot(*u), math.hypot(*v)
    if nu < 1e-9 or nv < 1e-9:
        return 0.0
    cosang = max(-1.0, min(1.0, (u[0] * v[0] + u[1] * v[1]) / (nu * nv)))
    return math.degrees(math.acos(cosang))
