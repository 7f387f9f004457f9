"""The way home on the survey: an RTL from three points of the planned route, straight against planned.

For the simulated ArduCopter and ArduPlane (companion/sim, calibrated
against ArduPilot 4.7 SITL) the service plans the survey
(companion/sitl/survey.py) as it does on a vehicle. The vehicle flies the
planned mission; at the first lane, the middle of the route and the far
waypoint it is switched to RTL:

- straight: the autopilot's own RTL, straight home at its return altitude
  (what ArduPilot does);
- planned: the way home planned from that point with the same leg planner
  and corner buffer as the mission (waypoints, then the RTL), flown from
  the same state.

Per vehicle and RTL point it prints the closest approach to any exclusion
zone on the way home (metres, negative inside), the distance flown and the
planned return's extra distance.

    python bench/return_home.py [--markdown]
"""

from __future__ import annotations

import argparse
import asyncio
import socket
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.geo.geodesy import enu_to_horizontal  # noqa: E402
from companion.geo.track import track_clearance  # noqa: E402
from companion.mavlink.command_ids import CMD_RTL, CMD_WAYPOINT  # noqa: E402
from companion.mavlink.items import FENCE, MISSION, MissionItem  # noqa: E402
from companion.planning.corner_cut import corner_buffer_m  # noqa: E402
from companion.planning.leg_planner import LegPlanner  # noqa: E402
from companion.planning.mission import LegFailure  # noqa: E402
from companion.service.config import ConnectionConfig, ServiceConfig  # noqa: E402
from companion.service.service import PassStatus, plan_once  # noqa: E402
from companion.sim import SimConfig, SimVehicle, kinematics, nav  # noqa: E402
from companion.sitl import survey  # noqa: E402

VEHICLES = {"copter": survey.COPTER, "plane": survey.PLANE}
DT_S = 0.2
# where the RTL is switched on: half way along the first lane, half way along the third, the far corner
RTL_POINTS = {"first lane": (500.0, 150.0), "middle": (500.0, 750.0), "far waypoint": (1000.0, 1050.0)}


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _planned_survey(vehicle: str):
    """The simulated vehicle with the survey planned and uploaded by one service pass."""
    sim = SimVehicle(SimConfig(profile=vehicle, home=survey.HOME))
    sim.set_param("FENCE_TYPE", 5)
    sim.set_plan(FENCE, survey.fence_items())
    sim.set_plan(MISSION, survey.mission_items(VEHICLES[vehicle]))
    await sim.start(f"udpin:127.0.0.1:{_free_port()}")
    try:
        config = ServiceConfig(connection=ConnectionConfig(url=f"udpout:127.0.0.1:{sim.address[1]}"))
        with tempfile.TemporaryDirectory() as backups:
            config = replace(config, backup=replace(config.backup, dir=backups))
            result = await plan_once(config)
    finally:
        await sim.stop()
    if result.status is not PassStatus.UPLOADED:
        raise SystemExit(f"{vehicle}: the survey was not planned: {result.report.log}")
    return sim, result.planned


def _length(track: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1).sum()) if len(track) > 1 else 0.0


def _enu(states) -> np.ndarray:
    return np.array([(s.east_m, s.north_m, s.up_m) for s, _ in states])


def _return_mission(sim: SimVehicle, points) -> list[MissionItem]:
    home = sim.mission[0]
    items = [home]
    for x, y, z in points:
        lat, lon = enu_to_horizontal(x, y, sim.home)
        rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT
        items.append(MissionItem(len(items), CMD_WAYPOINT, rel, (0, 0, 0, 0), float(lat), float(lon), z))
    items.append(MissionItem(len(items), CMD_RTL, mavlink.MAV_FRAME_MISSION, (0, 0, 0, 0)))
    return items


def measure(vehicle: str) -> list[dict]:
    sim, planned = asyncio.run(_planned_survey(vehicle))
    world, limits = planned.world, sim.limits()
    params = dict(sim.params.values()) if sim.params is not None else {n: v for n, v, _ in sim.profile.params}
    cut = corner_buffer_m(planned.limits.kind, params, planned.limits.speed_ms)
    leg_planner = LegPlanner(world, planned.limits.r1_m, planned.limits.r2_m, "subgoal", cut)
    states = nav.fly_states(sim.mission, sim.home, limits, DT_S)
    xy = _enu(states)[:, :2]
    rows = []
    for name, point in RTL_POINTS.items():
        k = int(
            np.argmin(np.linalg.norm(xy - np.asarray(point), axis=1))
        )  # where the route passes it closest
        start, seq = states[k]
        straight = nav.rtl_home(-1, start.up_m, limits)
        straight_track = _enu(kinematics.fly_nav(straight, limits, DT_S, start))
        here = (start.east_m, start.north_m, start.up_m)
        mid = leg_planner(np.array(here), np.array((0.0, 0.0, limits.rtl_up_m(start.up_m))))
        if isinstance(mid, LegFailure):
            rows.append({"vehicle": vehicle, "point": name, "seq": seq, "failed": mid.reason})
            continue
        planned_track = _enu(nav.fly_states(_return_mission(sim, mid), sim.home, limits, DT_S, start))
        s_len, p_len = _length(straight_track), _length(planned_track)
        rows.append(
            {
                "vehicle": vehicle,
                "point": name,
                "seq": seq,
                "straight_m": track_clearance(world, straight_track).least_exclusion_m,
                "planned_m": track_clearance(world, planned_track).least_exclusion_m,
                "straight_len_m": s_len,
                "extra_m": p_len - s_len,
                "waypoints": len(mid),
            }
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print a markdown table")
    args = ap.parse_args(argv)
    rows = [row for vehicle in VEHICLES for row in measure(vehicle)]
    head = "| vehicle | RTL at | straight: closest | planned: closest | straight length | extra | waypoints |"
    if args.markdown:
        print(head)
        print("| --- | --- | --- | --- | --- | --- | --- |")
    for r in rows:
        if "failed" in r:
            print(
                f"{r['vehicle']} {r['point']} (seq {r['seq']}): the way home was not planned: {r['failed']}"
            )
            continue
        cells = (
            r["vehicle"],
            f"{r['point']} (seq {r['seq']})",
            f"{r['straight_m']:.1f} m",
            f"{r['planned_m']:.1f} m",
            f"{r['straight_len_m']:.0f} m",
            f"{r['extra_m']:+.0f} m",
            str(r["waypoints"]),
        )
        print("| " + " | ".join(cells) + " |" if args.markdown else "  ".join(cells))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
