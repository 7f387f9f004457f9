"""The service against a hostile or failing link: a spoofed MISSION_COUNT during a pass never replaces
the operator's mission in memory, its own upload is recognised by content, a fence change is not lost
after a failed read, and SIGINT/SIGTERM stop `companion run` within 2 s at any moment."""

from __future__ import annotations

import asyncio
import os
import signal
import socket
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from service_fixtures import demo_plan, fast_config, free_udp_port

from companion.mavlink.connection import connect
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.service.service import PassStatus, Service, connect_config
from companion.sim import SimConfig, SimVehicle
from companion.transfer.compare import plans_equal


async def _sim_with_demo() -> SimVehicle:
    plan = demo_plan()
    sim = SimVehicle(SimConfig(profile="copter", home=plan.home))
    sim.set_param("FENCE_TYPE", 5)
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    sim.set_plan(MissionType.FENCE, plan.fence)
    sim.set_plan(MissionType.MISSION, plan.mission)
    return sim


def _client_port(conn) -> int:
    return conn.link.transport._transport.get_extra_info("socket").getsockname()[1]


async def test_spoofed_count_never_replaces_the_operators_mission(tmp_path):
    sim = await _sim_with_demo()
    operator = sim.mission
    cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")
    conn = await connect(cfg.connection.url, connect_config(cfg))
    spoof = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    mav = mavlink.MAVLink(None, srcSystem=conn.autopilot.system_id, srcComponent=conn.autopilot.component_id)
    try:
        service = Service(cfg)
        first = await service.one_pass(conn)
        assert first.status is PassStatus.UPLOADED
        ours = sim.mission
        statuses = []
        for _ in range(4):  # the impostor answers the next mission read with a 3-item count

            def on_list(msg, fired=[]):  # noqa: B006 - once per pass
                if msg.get_type() == "MISSION_REQUEST_LIST" and msg.mission_type == 0 and not fired:
                    fired.append(True)
                    us = (conn.link.system_id, conn.link.component_id)
                    spoof.sendto(
                        mav.mission_count_encode(*us, 3, 0).pack(mav), ("127.0.0.1", _client_port(conn))
                    )

            remove = sim.link.add_listener(on_list)
            statuses.append((await service.one_pass(conn)).status)
            remove()
            mem = service.memory
            assert mem.source is not None and plans_equal(
                mem.source, operator, MissionType.MISSION, conn.autopilot
            )
            assert plans_equal(sim.mission, ours, MissionType.MISSION, conn.autopilot)
        # each pass either failed its read cleanly or recognised our own upload: never replanned on top
        assert all(s in (PassStatus.LINK_ERROR, PassStatus.UPLOADED) for s in statuses), statuses
        # a fresh memory (a restart) recognises nothing, but a known upload is recognised by content
        service.memory.ours = service.memory.source = None
        again = await service.one_pass(conn)
        assert again.status is PassStatus.UPLOADED and again.upload is None  # ours: nothing to upload
        assert plans_equal(sim.mission, ours, MissionType.MISSION, conn.autopilot)
    finally:
        spoof.close()
        await conn.close()
        await sim.stop()


async def test_a_fence_change_is_not_lost_after_a_failed_read(tmp_path):
    sim = await _sim_with_demo()
    cfg = fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")
    conn = await connect(cfg.connection.url, connect_config(cfg))
    try:
        service = Service(cfg)
        assert (await service.one_pass(conn)).status is PassStatus.UPLOADED
        assert await service.changed(conn) is None
        plan = demo_plan()
        m3, m5 = plan.mission[3], plan.mission[5]
        circle = MissionItem(
            0, 5004, frame=0, params=(40.0, 0, 0, 0),
            lat_deg=(m3.lat_deg + m5.lat_deg) / 2, lon_deg=(m3.lon_deg + m5.lon_deg) / 2, mission_type=1,
        )  # fmt: skip
        sim.set_plan(MissionType.FENCE, [*plan.fence, circle])
        assert await service.changed(conn) == "new fence"
        sim.faults.go_silent(30.0)  # the replan's read fails
        failed = await asyncio.wait_for(service.one_pass(conn, why="new fence"), 60)
        assert failed.status is PassStatus.LINK_ERROR
        sim.faults.speak()
        assert await service.changed(conn) == "new fence"  # still seen: not lost
        done = await service.one_pass(conn, why="new fence")
        assert done.status is PassStatus.UPLOADED
        assert await service.changed(conn) is None
    finally:
        await conn.close()
        await sim.stop()


@pytest.mark.parametrize(
    "signum,after_line",
    [
        (signal.SIGINT, "connected on"),
        (signal.SIGTERM, "vehicle: "),
        (signal.SIGINT, "uploaded and verified"),
    ],
)
async def test_companion_run_stops_within_2_s_of_a_signal(tmp_path, signum, after_line):
    """Signalled once its log says it is reading, planning and uploading, or watching."""
    sim = await _sim_with_demo()
    try:
        proc = await asyncio.create_subprocess_exec(
            sys.executable, "-m", "companion", "run", "--connect", f"udpout:127.0.0.1:{sim.address[1]}",
            "--backup-dir", str(tmp_path / "b"), "--timeout", "0.4",
            stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE, cwd=tmp_path,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )  # fmt: skip
        seen = bytearray()
        async with asyncio.timeout(60):
            while after_line.encode() not in seen:
                line = await proc.stderr.readline()
                assert line, seen.decode()[-2000:]  # ended before the phase
                seen.extend(line)
        assert proc.returncode is None
        t0 = time.monotonic()
        proc.send_signal(signum)
        _, rest = await asyncio.wait_for(proc.communicate(), 10)
        err = bytes(seen) + rest
        took = time.monotonic() - t0
        # 0: stopped by the service's handler; 128 + signal: while Python was still loading the
        # modules (companion/__main__.py), before there was anything to stop: a clean stop as well
        assert proc.returncode in (0, 128 + signum), err.decode()[-2000:]
        assert took < 2.0, (took, err.decode()[-1500:])
        assert "Traceback" not in err.decode()
        assert sim.missions.upload is None  # no transfer left open on the vehicle
    finally:
        await sim.stop()
