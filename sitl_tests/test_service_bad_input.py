"""Bad input: nothing is uploaded, the vehicle's mission is untouched, and the reason is reported
to the ground station (STATUSTEXT) and to the log."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from dataclasses import replace

import pytest
from service_fixtures import demo_plan, fast_config, free_udp_port

from companion.geo.geodesy import enu_to_horizontal
from companion.mavlink.items import MISSION, MissionItem
from companion.mavlink.mission import MissionType
from companion.service.service import PassStatus, plan_once
from companion.sim import SimConfig, SimVehicle

PLAN = demo_plan()
FENCE = PLAN.fence  # 0-5 inclusion, 6-11 L (non-convex), 12-15 quad, 16-18 triangle, 19-20 circles, 21 return


def moved(item: MissionItem, like: MissionItem) -> MissionItem:
    return replace(item, lat_deg=like.lat_deg, lon_deg=like.lon_deg)


def with_count(items, count):
    return [replace(it, params=(float(count), *it.params[1:])) for it in items]


def far_inclusion() -> list[MissionItem]:
    lat, lon = enu_to_horizontal([20000.0, 20100.0, 20000.0], [0.0, 0.0, 100.0], PLAN.home)
    return [
        MissionItem(
            0, 5001, frame=0, params=(3.0, 0, 0, 0), lat_deg=float(a), lon_deg=float(b), mission_type=1
        )
        for a, b in zip(lat, lon)
    ]


def ring_around(x: float, y: float) -> list[MissionItem]:
    """Four overlapping exclusion rectangles boxing in the point (x, y) ENU: no way in."""
    out = []
    for x0, y0, x1, y1 in (
        (x - 30, y - 30, x + 30, y - 20),
        (x - 30, y + 20, x + 30, y + 30),
        (x - 30, y - 30, x - 20, y + 30),
        (x + 20, y - 30, x + 30, y + 30),
    ):
        lat, lon = enu_to_horizontal([x0, x1, x1, x0], [y0, y0, y1, y1], PLAN.home)
        out += [
            MissionItem(
                0, 5002, frame=0, params=(4.0, 0, 0, 0), lat_deg=float(a), lon_deg=float(b), mission_type=1
            )
            for a, b in zip(lat, lon)
        ]
    return out


CASES = {
    "self-intersecting": (
        FENCE[:13] + [moved(FENCE[13], FENCE[14]), moved(FENCE[14], FENCE[13])] + FENCE[15:],
        None,
        None,
        "self-intersecting",
    ),
    "fewer-than-3": (
        FENCE[:16] + with_count(FENCE[16:18], 2) + FENCE[19:],
        None,
        None,
        "fewer than 3 vertices",
    ),
    "count-mismatch": (
        FENCE[:12] + with_count(FENCE[12:16], 5) + FENCE[16:],
        None,
        None,
        "vertex count does not match",
    ),
    "radius": (
        FENCE[:19] + [replace(FENCE[19], params=(0.0, 0, 0, 0))] + FENCE[20:],
        None,
        None,
        "radius 0.0 must be positive",
    ),
    "repeated-vertex": (
        FENCE[:14] + [moved(FENCE[14], FENCE[12])] + FENCE[15:],
        None,
        None,
        "repeats the vertex",
    ),
    "lat-range": (FENCE[:20] + [replace(FENCE[20], lat_deg=95.0)] + FENCE[21:], None, None, "out of range"),
    "unknown-command": (FENCE + [replace(FENCE[19], command=5010)], None, None, "unknown fence command"),
    "no-overlap": (FENCE + far_inclusion(), None, None, "do not overlap"),
    "altitude-room": (
        FENCE,
        None,
        {"FENCE_TYPE": 13, "FENCE_ALT_MAX": 8.0, "FENCE_ALT_MIN": 0.0},
        "leave no room",
    ),
    "unreachable-leg": (FENCE + ring_around(200.0, 200.0), None, None, "leg from seq 1 to seq 3"),
    "no-position-items": (FENCE, [PLAN.mission[0], PLAN.mission[2]], None, "no position items"),
}


@pytest.mark.parametrize("case", list(CASES))
async def test_refused_nothing_uploaded_reason_reported(case, tmp_path, caplog):
    fence, mission, params, why = CASES[case]
    mission = mission or PLAN.mission
    sim = SimVehicle(SimConfig(profile="copter", home=PLAN.home))
    sim.set_param("FENCE_TYPE", 5)
    for name, value in (params or {}).items():
        sim.set_param(name, value)
    sim.set_plan(MissionType.FENCE, [it.with_seq(i) for i, it in enumerate(fence)])
    sim.set_plan(MissionType.MISSION, [it.with_seq(i) for i, it in enumerate(mission)])
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    texts: list[str] = []
    sim.link.add_listener(
        lambda m: (
            texts.append(m.text if isinstance(m.text, str) else m.text.decode())
            if m.get_type() == "STATUSTEXT"
            else None
        )
    )
    before = sim.mission
    try:
        with caplog.at_level(logging.INFO, logger="geoplan"):
            result = await plan_once(fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "b"))

        def statustext() -> str:
            return "".join(t.rstrip("\x00") for t in texts)

        with contextlib.suppress(TimeoutError):  # until the sim has read the chunk that names the rule
            async with asyncio.timeout(5.0):
                while why not in statustext():
                    await asyncio.sleep(0.02)
    finally:
        await sim.stop()
    assert result.status is PassStatus.REFUSED, result.report.log
    assert result.status.exit_code == 2
    assert why in result.report.log
    assert not [e for e in sim.missions.events if e[0] == "upload_started" and e[1] == MISSION]
    assert len(sim.mission) == len(before) and all(a.same_as(b) for a, b in zip(before, sim.mission))
    assert statustext().startswith("geoplan: not planned:"), statustext()
    assert why in statustext(), statustext()
    assert any(why in r.getMessage() and r.levelno == logging.WARNING for r in caplog.records)
