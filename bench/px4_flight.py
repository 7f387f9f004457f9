"""The flight benchmark on real PX4 SITL (SIH quad X and airplane): the survey, and corners as flown.

survey (default): start PX4, upload the survey's fence and mission
(companion/sitl/px4_survey.py), run `companion plan-once`, fly the mission,
print the planned and flown closest approach to every exclusion zone, R1
from the parameters against the tightest turn flown, the simulated and wall
time.

corners: fly a zig-zag of straight legs with turns of 15..135 degrees (no
fence) and print, per corner, the inward cut (how far inside the corner's
vertex the track passes, towards the inside of the turn: what a planned
corner next to a zone loses), the outward overshoot past the outgoing line
and the turn radius flown (speed / heading rate, held 1 s).

    python bench/px4_flight.py [survey|corners] [--vehicle quad|plane|both]

Needs the PX4 build (GEOPLAN_PX4_SITL, default ../shared/px4-sitl).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sitl_tests"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from ardupilot_flight import planned_clearance, tightest_turn  # noqa: E402
from px4_fixtures import MARGIN_M, clearance_of, companion, start_sitl, write_survey  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from companion.files.plans import Plan, load_plan, save_plan  # noqa: E402
from companion.geo.geodesy import enu_to_horizontal, to_enu  # noqa: E402
from companion.mavlink.items import MissionItem  # noqa: E402
from companion.planning.leg_planner import vehicle_limits  # noqa: E402
from companion.sitl import survey  # noqa: E402
from companion.sitl.px4 import missing_reason  # noqa: E402
from companion.sitl.px4_flight import fly_mission  # noqa: E402
from companion.sitl.px4_survey import PX4_PLANE, PX4_QUAD  # noqa: E402
from companion.transfer.vehicle_form import for_vehicle  # noqa: E402

M = mavutil.mavlink
ANGLES_DEG = (15, 45, 75, 105, 135)
LEG_M = {"quad": 160.0, "plane": 450.0}
REL = M.MAV_FRAME_GLOBAL_RELATIVE_ALT


def _params(sitl, names):
    return {n: v for n in names if (v := sitl.param(n)) is not None}


def _limits(sitl):
    from companion.mavlink.heartbeat import Autopilot

    vt = M.MAV_TYPE_FIXED_WING if sitl.vehicle == "plane" else M.MAV_TYPE_QUADROTOR
    names = (
        "MPC_XY_CRUISE",
        "MPC_ACC_HOR",
        "MPC_ACC_UP_MAX",
        "MPC_ACC_DOWN_MAX",
        "FW_AIRSPD_TRIM",
        "FW_R_LIM",
        "NAV_LOITER_RAD",
        "FW_T_VERT_ACC",
        "FW_P_LIM_MAX",
        "NAV_ACC_RAD",
    )
    params = _params(sitl, names)
    return vehicle_limits(Autopilot(1, 1, M.MAV_AUTOPILOT_PX4, vt), params), params


def survey_flight(vehicle: str) -> None:
    sitl = start_sitl(vehicle)
    try:
        limits, params = _limits(sitl)
        with tempfile.TemporaryDirectory() as tmp:
            tmp_path = Path(tmp)
            url = sitl.onboard_url
            source = write_survey(tmp_path, vehicle)
            for kind in ("fence", "mission"):
                companion(kind, "upload", "--connect", url, str(source), cwd=tmp_path)
            out = tmp_path / "planned.plan"
            t0 = time.monotonic()
            got = companion(
                "plan-once",
                "--connect",
                url,
                "--margin",
                str(MARGIN_M[vehicle]),
                "--out",
                str(out),
                cwd=tmp_path,
            )
            plan_s = time.monotonic() - t0
            line = next(
                (x for x in (got.stdout + got.stderr).splitlines() if "uploaded and verified" in x), ""
            )
            planned = planned_clearance(out)
            stored = for_vehicle(load_plan(out).mission, sitl_autopilot(vehicle))
            flight = fly_mission(sitl, len(stored) - 1, lands=True, sim_budget_s=2500, wall_budget_s=400)
        c = clearance_of(flight)
        print(f"## PX4 {vehicle} survey (margin {MARGIN_M[vehicle]:g} m, speed factor {sitl.speed_factor:g})")
        print(f"- plan-once: {line.split('geoplan.service: ')[-1]} ({plan_s:.1f} s wall, CLI included)")
        print(f"- limits: {limits.describe()}; acceptance NAV_ACC_RAD {params.get('NAV_ACC_RAD')} m")
        print(f"- planned closest approach {planned:.1f} m; flown: {c.describe()}")
        print(f"- tightest turn flown {_where_turned(flight)} (R1 {limits.r1_m:.1f} m)")
        print(
            f"- completed {flight.completed}; {flight.sim_s:.0f} s simulated in {flight.wall_s:.0f} s wall "
            f"({flight.sim_s / max(flight.wall_s, 1e-9):.1f}x)"
        )
    finally:
        sitl.stop()


def sitl_autopilot(vehicle: str):
    from companion.mavlink.heartbeat import Autopilot

    return Autopilot(
        1, 1, M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_FIXED_WING if vehicle == "plane" else M.MAV_TYPE_QUADROTOR
    )


def zigzag(vehicle: str) -> list[np.ndarray]:
    """Corner vertices (ENU) of legs of LEG_M with the turns of ANGLES_DEG, alternately left and right."""
    pts = [np.array([0.0, 60.0])]
    heading = math.radians(90.0)  # north
    for k, angle in enumerate((0, *ANGLES_DEG)):
        heading += math.radians(angle) * (1 if k % 2 else -1)
        pts.append(pts[-1] + LEG_M[vehicle] * np.array([math.cos(heading), math.sin(heading)]))
    return pts


def corners_plan(vehicle: str) -> tuple[Plan, list[np.ndarray]]:
    profile = PX4_PLANE if vehicle == "plane" else PX4_QUAD
    home = survey.HOME
    pts = zigzag(vehicle)

    def wp(command, east, north, alt, params=(0.0, 0.0, 0.0, 0.0), frame=REL):
        lat, lon = enu_to_horizontal(east, north, home)
        return MissionItem(0, command, frame, params, float(lat), float(lon), alt)

    alt = profile.alt_m
    items = [survey.mission_items(profile)[0]]  # home
    items.append(wp(M.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, alt, (profile.takeoff_pitch_deg, 0, 0, 0)))
    items.append(MissionItem(0, M.MAV_CMD_DO_CHANGE_SPEED, 2, (1, profile.speed_ms, -1, 0)))
    items += [wp(M.MAV_CMD_NAV_WAYPOINT, p[0], p[1], alt) for p in pts]
    if vehicle == "plane":
        d = (pts[-1] - pts[-2]) / np.linalg.norm(pts[-1] - pts[-2])
        approach, touchdown = pts[-1] + 300 * d, pts[-1] + 800 * d
        items.append(MissionItem(0, M.MAV_CMD_DO_LAND_START, 2))
        items.append(wp(M.MAV_CMD_NAV_WAYPOINT, *approach, 40.0))
        items.append(wp(M.MAV_CMD_NAV_LAND, *touchdown, 0.0))
    else:
        items.append(MissionItem(0, M.MAV_CMD_NAV_RETURN_TO_LAUNCH, 2))
    items = [it.with_seq(i) for i, it in enumerate(items)]
    return Plan(home=home, mission=items), pts


def _where_turned(flight) -> str:
    """The tightest turn held 2 s at cruise, with where and when it began (east, north, up from home)."""
    radius, row = tightest_turn(flight)
    if row is None:
        return "none held 2 s at cruise speed"
    t, lat, lon, alt = flight.track[row, :4]
    e, n, _ = to_enu([(lat, lon, alt + survey.HOME.alt_m)], survey.HOME)[0]
    return f"{radius:.1f} m, from ({e:.0f} E, {n:.0f} N) at {alt:.0f} m, {t - flight.track[0, 0]:.0f} s into the flight"


def corner_figures(track_enu: np.ndarray, t: np.ndarray, pts: list[np.ndarray]) -> list[tuple[float, ...]]:
    """(turn angle, inward cut, outward overshoot, turn radius flown) per corner of `pts`."""
    xy = track_enu[:, :2]
    v = np.gradient(xy, t, axis=0)
    speed = np.hypot(v[:, 0], v[:, 1])
    heading = np.unwrap(np.arctan2(v[:, 1], v[:, 0]))
    rate = np.abs(np.gradient(heading, t))
    out = []
    for k in range(1, len(pts) - 1):
        a, c, b = pts[k - 1], pts[k], pts[k + 1]
        u, w = (c - a) / np.linalg.norm(c - a), (b - c) / np.linalg.norm(b - c)
        angle = math.degrees(math.acos(max(-1.0, min(1.0, float(u @ w)))))
        inside = w - u
        inside /= np.linalg.norm(inside)
        near = np.linalg.norm(xy - c, axis=1) < 0.5 * min(np.linalg.norm(c - a), np.linalg.norm(b - c))
        idx = np.flatnonzero(near)
        if not len(idx):
            continue
        j = idx[np.argmin(np.linalg.norm(xy[idx] - c, axis=1))]
        d = xy[j] - c
        cut = float(np.linalg.norm(d)) * (1 if d @ inside > 0 else -1)
        # overshoot: beyond the outgoing line, on the outside of the turn, while near the corner
        normal = np.array([-w[1], w[0]])
        if normal @ inside < 0:
            normal = -normal
        gone = np.flatnonzero(~near[j:])
        after = np.arange(j, j + (int(gone[0]) if len(gone) else len(near) - j))  # until it leaves the corner
        idx = idx[
            (idx >= (np.flatnonzero(~near[:j])[-1] if (~near[:j]).any() else 0)) & (idx < after[-1] + 1)
        ]
        overshoot = max(0.0, float((-(xy[after] - c) @ normal).max())) if len(after) else 0.0
        turning = idx[(rate[idx] > 0.5 * rate[idx].max()) & (speed[idx] > 1.0)]
        radius = float(np.median(speed[turning] / rate[turning])) if len(turning) else math.nan
        out.append((angle, cut, overshoot, radius))
    return out


def corners_flight(vehicle: str) -> None:
    sitl = start_sitl(vehicle)
    try:
        limits, params = _limits(sitl)
        plan, pts = corners_plan(vehicle)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "corners.plan"
            save_plan(plan, path)
            got = companion("mission", "upload", "--connect", sitl.onboard_url, str(path), cwd=Path(tmp))
            assert got.returncode == 0, got.stderr
        last = len(plan.mission) - 2
        flight = fly_mission(sitl, last, lands=True, sim_budget_s=1500, wall_budget_s=300)
    finally:
        sitl.stop()
    tr = flight.track[flight.track[:, 3] > 5.0]
    tr = tr[np.concatenate([[True], np.diff(tr[:, 0]) > 0])]  # one row per time stamp
    home = survey.HOME
    enu = np.asarray(to_enu(list(zip(tr[:, 1], tr[:, 2], tr[:, 3] + home.alt_m)), home))
    profile = PX4_PLANE if vehicle == "plane" else PX4_QUAD
    print(
        f"## PX4 {vehicle} corners at {profile.speed_ms:g} m/s (NAV_ACC_RAD {params.get('NAV_ACC_RAD')} m, "
        f"R1 {limits.r1_m:.1f} m from {', '.join(limits.sources[:3])}); completed {flight.completed}, "
        f"{flight.sim_s:.0f} s simulated in {flight.wall_s:.0f} s"
    )
    print("| turn | inward cut | outward overshoot | turn radius flown |\n|---|---|---|---|")
    for angle, cut, over, radius in corner_figures(enu, tr[:, 0], pts):
        print(f"| {angle:.0f} deg | {cut:.1f} m | {over:.1f} m | {radius:.1f} m |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", nargs="?", choices=("survey", "corners"), default="survey")
    ap.add_argument("--vehicle", choices=("quad", "plane", "both"), default="both")
    args = ap.parse_args()
    reason = missing_reason()
    if reason:
        sys.exit(reason)
    for vehicle in ("quad", "plane") if args.vehicle == "both" else (args.vehicle,):
        (corners_flight if args.what == "corners" else survey_flight)(vehicle)


if __name__ == "__main__":
    main()
