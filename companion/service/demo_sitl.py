"""`companion demo --sitl DIR`: the same demo flown by ArduPilot's own SITL instead of the simulated vehicle.

Starts ArduCopter or ArduPlane SITL from DIR (a folder with `arducopter` /
`arduplane` and their `.parm` files, e.g. an ArduPilot `build/sitl/bin`),
uploads the bundled fence and survey through the product's verified
transfer, runs one pass of the service on SITL's SERIAL1 exactly as on a
vehicle, flies the uploaded mission in AUTO at the speedup and writes the
same picture and `.plan` as the simulated demo.
"""

from __future__ import annotations

import asyncio
from dataclasses import replace
from pathlib import Path

from companion.geo.geodesy import to_enu
from companion.geo.track import track_clearance
from companion.mavlink.connection import connect
from companion.mavlink.mission import MissionType
from companion.service.config import ConnectionConfig, ServiceConfig, WatchConfig
from companion.service.demo import DemoResult, bundled_plan, draw
from companion.service.service import Service, connect_config
from companion.sim.nav import mission_targets
from companion.sitl.ardupilot import ArduPilotSitl, missing_reason
from companion.sitl.flight import flight_params, fly_mission
from companion.transfer.verified import upload_verified

MARGIN_M = {"copter": 5.0, "plane": 8.0}
SPEEDUP = {"copter": 20.0, "plane": 10.0}


class SitlUnavailable(RuntimeError):
    """The SITL binaries are not where the user pointed."""


async def run_demo_sitl(out_dir: str | Path, profile: str, sitl_dir: str | Path) -> DemoResult:
    """SITL up, the plan uploaded, one service pass, the flight, the picture; see the module docstring."""
    binaries = Path(sitl_dir).expanduser()
    reason = missing_reason(profile, binaries)
    if reason:
        raise SitlUnavailable(reason)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = bundled_plan()
    home = plan.home
    assert home is not None, "the bundled plan has a home"
    sitl = ArduPilotSitl(
        profile,
        speedup=SPEEDUP[profile],
        home=(home.lat_deg, home.lon_deg, home.alt_m, 0.0),
        params=flight_params(profile, MARGIN_M[profile]),
        binaries=binaries,
    )
    await asyncio.to_thread(sitl.start)
    try:
        config = ServiceConfig(connection=ConnectionConfig(url=sitl.serial1), watch=WatchConfig())
        config = replace(config, backup=replace(config.backup, dir=str(out / "backups")))
        conn = await connect(config.connection.url, connect_config(config))
        try:
            for kind, items in ((MissionType.FENCE, plan.fence), (MissionType.MISSION, plan.mission)):
                await upload_verified(
                    conn.mission, items, backup_dir=out / "backups", mission_type=kind, home=home
                )
            result = await Service(config).one_pass(conn, out_plan=out / "planned.plan")
            flown = (await conn.mission.download_with_id(MissionType.MISSION)).items
        finally:
            await conn.close()
        flight = await asyncio.to_thread(fly_mission, sitl, len(flown) - 1, True, 4000.0, 900.0)
    finally:
        await asyncio.to_thread(sitl.stop)
    air = flight.track[flight.track[:, 3] > 2.0]
    track_enu = to_enu(list(zip(air[:, 1], air[:, 2], air[:, 3] + home.alt_m)), home)
    least, outside = float("inf"), 0
    picture_path = None
    if result.planned is not None and len(track_enu):
        approach = track_clearance(result.planned.world, track_enu)
        least, outside = approach.least_exclusion_m, approach.outside_inclusion
        original = [p for _, p in mission_targets(plan.mission, home)]
        planned = [p for _, p in mission_targets(flown, home)]
        picture_path = out / "geoplan-demo.png"
        draw(
            picture_path,
            result.planned.world,
            original,
            planned,
            track_enu,
            f"{result.report.text} (ArduPilot SITL {profile})",
            track_label=f"flown track (ArduPilot SITL {profile})",
        )
    return DemoResult(
        result,
        result.plan_path,
        picture_path,
        len(flight.track),
        least,
        outside,
        flight.sim_s,
        f"ArduPilot SITL {profile} ({'mission completed' if flight.completed else 'mission NOT completed'})",
    )
