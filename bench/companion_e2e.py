"""End-to-end time of one service pass on loopback, connect excluded: read + plan + upload + read back.

Two cases: the bundled demo (survey mission and fence), and a 20-item mission
around 10 fence zones. Each runs the simulated vehicle and the service in one
process over real UDP sockets on 127.0.0.1; the figure is the service's own
`total` (from after the connection is up to the verified read-back).

    python bench/companion_e2e.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import socket
import statistics
import sys
from dataclasses import replace
from pathlib import Path
from tempfile import TemporaryDirectory

import numpy as np

from companion.files.plans import with_home
from companion.geo.geodesy import GeoPoint, enu_to_horizontal
from companion.mavlink.connection import connect
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionType
from companion.service.config import ConnectionConfig, ServiceConfig
from companion.service.demo import bundled_plan
from companion.service.service import Service, connect_config
from companion.sim import SimConfig, SimVehicle

HOME = GeoPoint(-35.363262, 149.165237, 584.0)


def _port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def twenty_items_ten_zones() -> tuple[list[MissionItem], list[MissionItem]]:
    """A 20-item mission (home, takeoff, 17 waypoints, RTL) zig-zagging through 10 zones (6 polygons, 4 circles)."""
    rng = np.random.default_rng(3)

    def geo(x, y):
        lat, lon = enu_to_horizontal(x, y, HOME)
        return float(lat), float(lon)

    fence: list[MissionItem] = []
    lat, lon = enu_to_horizontal([-300, 2300, 2300, -300], [-300, -300, 1500, 1500], HOME)
    fence += [
        MissionItem(
            0, 5001, frame=0, params=(4.0, 0, 0, 0), lat_deg=float(a), lon_deg=float(b), mission_type=1
        )
        for a, b in zip(lat, lon)
    ]
    for k in range(10):
        cx, cy = 200 + 200 * k, 600 + (150 if k % 2 else -150)
        if k % 5 in (1, 3):  # circles
            la, lo = geo(cx, cy)
            fence.append(
                MissionItem(0, 5004, frame=0, params=(60.0, 0, 0, 0), lat_deg=la, lon_deg=lo, mission_type=1)
            )
            continue
        w, h = 50 + 30 * rng.random(), 60 + 40 * rng.random()
        lat, lon = enu_to_horizontal(
            [cx - w, cx + w, cx + w * 0.6, cx - w * 0.8], [cy - h, cy - h, cy + h, cy + h], HOME
        )
        fence += [
            MissionItem(
                0, 5002, frame=0, params=(4.0, 0, 0, 0), lat_deg=float(a), lon_deg=float(b), mission_type=1
            )
            for a, b in zip(lat, lon)
        ]
    fence = [it.with_seq(i) for i, it in enumerate(fence)]
    items = [MissionItem(0, 22, frame=3, params=(15.0, 0, 0, 0), alt_m=60.0)]
    for k in range(17):
        la, lo = geo(100 + 110 * k, 600 + (330 if k % 2 else -330))
        items.append(MissionItem(0, 16, frame=3, lat_deg=la, lon_deg=lo, alt_m=80.0))
    items.append(MissionItem(0, 20, frame=2))
    return with_home(HOME, items), fence


async def one(mission: list[MissionItem], fence: list[MissionItem], home: GeoPoint, backup_dir: Path) -> dict:
    sim = SimVehicle(SimConfig(profile="copter", home=home))
    sim.set_param("FENCE_TYPE", 5)
    sim.set_plan(MissionType.FENCE, fence)
    sim.set_plan(MissionType.MISSION, mission)
    await sim.start(f"udpin:127.0.0.1:{_port()}")
    try:
        cfg = ServiceConfig(connection=ConnectionConfig(url=f"udpout:127.0.0.1:{sim.address[1]}"))
        cfg = replace(cfg, backup=replace(cfg.backup, dir=str(backup_dir)))
        conn = await connect(cfg.connection.url, connect_config(cfg))
        try:
            result = await Service(cfg).one_pass(conn)
        finally:
            await conn.close()
    finally:
        await sim.stop()
    if not result.ok:
        raise SystemExit(f"pass failed: {result.report.log}")
    return {
        **result.timings_s,
        "inserted": result.planned.summary.inserted,
        "zones": len(result.planned.world.zones),
        "items": len(result.planned.mission.items),
    }


async def main(repeat: int) -> None:
    plan = bundled_plan()
    cases = [
        ("demo survey + fence", plan.mission, plan.fence, plan.home),
        ("20 items, 10 zones", *twenty_items_ten_zones(), HOME),
    ]
    print(
        f"{'case':<22} {'items in->out':>13} {'zones':>5} {'read ms':>8} {'plan ms':>8} {'upload ms':>9} "
        f"{'total ms':>9}  (median of {repeat}, connect excluded)"
    )
    with TemporaryDirectory() as tmp:
        for name, mission, fence, home in cases:
            runs = [await one(mission, fence, home, Path(tmp)) for _ in range(repeat)]
            med = {k: statistics.median(r[k] for r in runs) for k in ("read", "plan", "upload", "total")}
            print(
                f"{name:<22} {len(mission):>6}->{runs[0]['items']:<6} {runs[0]['zones']:>5} "
                f"{med['read'] * 1e3:>8.0f} {med['plan'] * 1e3:>8.0f} {med['upload'] * 1e3:>9.0f} "
                f"{med['total'] * 1e3:>9.0f}"
            )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR, stream=sys.stderr)
    asyncio.run(main(args.repeat))
