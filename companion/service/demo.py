"""`companion demo`: the whole product on one machine in a few seconds.

Starts the simulated vehicle with the bundled fence (an inclusion polygon,
exclusion polygons, one of them non-convex, two exclusion circles) and the
bundled survey mission, runs one pass of the service against it over
loopback UDP exactly as it runs against a real autopilot, lets the
simulated vehicle fly the uploaded mission (simulated time, as fast as the
CPU allows), and writes a picture of fence, original mission, planned
mission and flown track, plus the planned `.plan`, into the output folder.
"""

from __future__ import annotations

import logging
import math
import socket
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

import numpy as np

from companion.errors import InputError
from companion.files.plans import Plan, load_plan
from companion.geo.fence_world import FenceWorld
from companion.geo.track import track_clearance
from companion.mavlink.connection import connect
from companion.mavlink.mission import MissionType
from companion.service.config import ConnectionConfig, ServiceConfig, WatchConfig
from companion.service.service import PassResult, Service, connect_config

log = logging.getLogger("geoplan.demo")

DEMO_PLAN = "demo_survey.plan"


@dataclass(frozen=True)
class DemoResult:
    result: PassResult
    plan_path: Path | None
    picture_path: Path | None
    track_points: int
    track_min_zone_distance_m: float  # least distance of the flown track to an exclusion zone (< 0: entered)
    track_outside_inclusion: int  # track points outside the inclusion fence
    flown_s: float  # simulated flight time
    vehicle: str = "simulated ArduPilot vehicle"  # what flew it


def bundled_plan() -> Plan:
    with resources.as_file(resources.files("companion.data") / DEMO_PLAN) as path:
        return load_plan(path)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def run_demo(out_dir: str | Path = ".", profile: str = "copter", picture: bool = True) -> DemoResult:
    """Sim up, one service pass, fly, draw; see the module docstring."""
    from companion.sim import SimConfig, SimVehicle
    from companion.sim.nav import mission_targets

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    plan = bundled_plan()
    home = plan.home
    if home is None:
        raise InputError(f"{DEMO_PLAN}: the demo plan has no home position")
    sim = SimVehicle(SimConfig(profile=profile, home=home))
    sim.set_plan(MissionType.FENCE, plan.fence)
    sim.set_plan(MissionType.MISSION, plan.mission)
    # The bundled fence's inclusion polygon is the operator's boundary; the circle around home
    # (FENCE_TYPE bit 2, FENCE_RADIUS) would be a second, smaller one: leave it off.
    sim.set_param("FENCE_TYPE", 5)
    await sim.start(f"udpin:127.0.0.1:{_free_port()}")
    try:
        address = sim.address
        assert address is not None, "a started udpin endpoint is bound"
        config = ServiceConfig(
            connection=ConnectionConfig(url=f"udpout:127.0.0.1:{address[1]}", heartbeat_timeout_s=5.0),
            watch=WatchConfig(),
        )
        config = replace(config, backup=replace(config.backup, dir=str(out / "backups")))
        service = Service(config)
        conn = await connect(config.connection.url, connect_config(config))
        try:
            result = await service.one_pass(conn, out_plan=out / "planned.plan")
        finally:
            await conn.close()
        flown = sim.mission if result.ok else plan.mission
        track = await sim.fly_mission(dt=0.2, time_scale=0.0)
    finally:
        await sim.stop()

    from companion.geo.geodesy import to_enu

    track_enu = (
        to_enu(np.array([(p.lat_deg, p.lon_deg, p.alt_m) for p in track]), home)
        if track
        else np.zeros((0, 3))
    )
    least, outside = (math.inf, 0)
    picture_path = None
    if result.planned is not None and len(track_enu):
        approach = track_clearance(result.planned.world, track_enu)
        least, outside = approach.least_exclusion_m, approach.outside_inclusion
    if picture and result.planned is not None:
        original = [p for _, p in mission_targets(plan.mission, home)]
        planned = [p for _, p in mission_targets(flown, home)]
        picture_path = out / "geoplan-demo.png"
        draw(picture_path, result.planned.world, original, planned, track_enu, result.report.text)
    return DemoResult(
        result, result.plan_path, picture_path, len(track), least, outside, track[-1].t_s if track else 0.0
    )


def draw(
    path: Path,
    world: FenceWorld,
    original: list,
    planned: list,
    track_enu: np.ndarray,
    title: str,
    track_label: str = "flown track (simulated)",
) -> None:
    """Fence, original mission, planned mission and flown track, east/north metres around home."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    fig, ax = plt.subplots(figsize=(10, 9), dpi=110)
    for zone in world.zones:
        if zone.kind == "circle" and not zone.inclusion:
            center, radius = zone.circle
            ax.add_patch(Circle(center, radius, color="tab:red", alpha=0.35, lw=0))
            ax.add_patch(Circle(center, radius + world.clearance_m, fill=False, ec="tab:red", ls=":", lw=0.8))
        elif zone.inclusion:
            ax.add_patch(Polygon(zone.vertices_m, closed=True, fill=False, ec="tab:green", lw=2))
        else:
            ax.add_patch(Polygon(zone.vertices_m, closed=True, color="tab:red", alpha=0.35, lw=0))
    o, p = np.asarray(original), np.asarray(planned)
    ax.plot(o[:, 0], o[:, 1], "--", color="0.5", lw=1, label="original mission")
    ax.plot(p[:, 0], p[:, 1], "-o", color="tab:blue", lw=1.2, ms=3, label="planned mission")
    if len(track_enu):
        ax.plot(track_enu[:, 0], track_enu[:, 1], "-", color="tab:orange", lw=1, label=track_label)
    ax.plot([0], [0], "k^", ms=8, label="home")
    ax.set_aspect("equal")
    ax.set_xlabel("east of home [m]")
    ax.set_ylabel("north of home [m]")
    ax.set_title(title)
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def describe(demo: DemoResult, elapsed_s: float) -> list[str]:
    """What the demo did, for the terminal."""
    r = demo.result
    lines = [
        f"demo: {demo.vehicle} with the bundled fence and survey mission ({DEMO_PLAN})",
        f"demo: service pass: {r.status.value}: {r.report.log}",
    ]
    if r.timings_s:
        lines.append(
            "demo: end to end (connect excluded): "
            + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in r.timings_s.items())
        )
    if r.upload is not None and r.upload.backup_path is not None:
        lines.append(f"demo: the vehicle's original mission was backed up to {r.upload.backup_path}")
    lines.append(f"demo: STATUSTEXT to the ground station: {r.report.text!r}")
    if demo.track_points:
        entered = "entered a zone" if demo.track_min_zone_distance_m < 0 else "never entered a zone"
        lines.append(
            f"demo: flew the mission in simulated time ({demo.flown_s:.0f} s of flight, "
            f"{demo.track_points} track points): {entered} (closest {demo.track_min_zone_distance_m:.1f} m)"
            + (
                f", {demo.track_outside_inclusion} points outside the inclusion fence"
                if demo.track_outside_inclusion
                else ", stayed inside the inclusion fence"
            )
        )
    if demo.plan_path:
        lines.append(f"demo: planned mission written to {demo.plan_path}")
    if demo.picture_path:
        lines.append(f"demo: picture written to {demo.picture_path}")
    lines.append(f"demo: done in {elapsed_s:.1f} s")
    return lines
