"""The simulated vehicle (companion/sim/kinematics.py) against tracks flown on real ArduPilot SITL.

Two comparisons, each skipped when its recorded real flight is absent:

1. Corners of known turn angles (15 to 135 degrees; the geometry of the
   recording script, legs of 160 m for the copter at 40 m, 450 m for the
   plane at 80 m, every waypoint with param2 = 0): per corner the inward
   cut, the outward overshoot, the closest approach to the waypoint and the
   slowest speed, real against sim.
2. The service's planned survey (companion/sitl/survey.py) as uploaded to
   and flown on SITL (`planned-<vehicle>.plan`, `track-<vehicle>.npy` in
   each run directory): the closest approach to every zone of the survey's
   fence, real against the sim flying the same uploaded mission.

The sim flies with the parameters of ArduPilot's SITL defaults files
(copter.parm, plane.parm), which is what the real flights used.

    python bench/sim_calibration.py [--real DIR] [--runs b1,b3] [--markdown]

Real tracks are numpy arrays of rows (t_s, lat_deg, lon_deg, rel_alt_m,
vn_ms, ve_ms), GLOBAL_POSITION_INT at 10 Hz: DIR/calib-<vehicle>-default.npy
and DIR/<run>/track-<vehicle>.npy.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.files.plans import load_plan  # noqa: E402
from companion.geo.fence_world import fence_to_world  # noqa: E402
from companion.geo.geodesy import GeoPoint, to_enu, to_geodetic  # noqa: E402
from companion.geo.track import track_clearance  # noqa: E402
from companion.mavlink.items import MissionItem  # noqa: E402
from companion.sim import kinematics, nav  # noqa: E402
from companion.sim.profiles import COPTER, PLANE  # noqa: E402
from companion.sitl import survey  # noqa: E402

HOME = GeoPoint(-35.3632621, 149.1652374, 584.0)
TURNS_DEG = [15, -30, 45, -60, 90, -120, 135, -90, 60]
LEG_M = {"copter": 160.0, "plane": 450.0}
ALT_M = {"copter": 40.0, "plane": 80.0}
FIRST_NORTH_M = {"copter": 120.0, "plane": 400.0}

# The parameters the real flights had (ArduPilot's SITL defaults files) where they differ from the sim's
# defaults (ArduPilot's own): the plane's plane.parm.
SITL_PARAMS = {
    "copter": {},
    "plane": {
        "AIRSPEED_CRUISE": 22.0,
        "ROLL_LIMIT_DEG": 65.0,
        "WP_RADIUS": 50,
        "WP_LOITER_RAD": 80,
        "NAVL1_PERIOD": 15.0,
    },
}
PROFILES = {"copter": COPTER, "plane": PLANE}
TOLERANCE_M, TOLERANCE_FRACTION = 3.0, 0.3  # the calibration's target: 30 % or 3 m, whichever is larger


def sim_limits(vehicle: str) -> kinematics.Limits:
    profile = PROFILES[vehicle]
    values = {n: v for n, v, _ in profile.params}
    values.update(SITL_PARAMS[vehicle])
    return profile.limits(values)


# ---------------------------------------------------------------- the corner geometry


def corner_points(vehicle: str) -> np.ndarray:
    """The calibration path's waypoints, east/north metres of home."""
    pts = [np.array([0.0, FIRST_NORTH_M[vehicle]])]
    heading = math.pi / 2
    for a in [0, *TURNS_DEG]:
        heading += math.radians(a)
        pts.append(pts[-1] + LEG_M[vehicle] * np.array([math.cos(heading), math.sin(heading)]))
    return np.array(pts)


def corner_mission(vehicle: str) -> list[MissionItem]:
    """Home, takeoff, the waypoints (param2 = 0), RTL: what the recorded flight uploaded.

    The recording script gave its waypoints the altitude above sea level
    (home 584 m + 40 or 80 m) in the frame relative to home, so the real
    vehicles flew the corners 624 m (copter, level) and 664 m (plane,
    climbing at its maximum rate through most of them) above home; the sim
    flies the same items.
    """
    alt = ALT_M[vehicle]
    pts = corner_points(vehicle)
    lla = to_geodetic(np.c_[pts, np.full(len(pts), alt)], HOME)
    rel = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
    items = [MissionItem(0, mavlink.MAV_CMD_NAV_WAYPOINT, 0, (0, 0, 0, 0), HOME.lat_deg, HOME.lon_deg, 0.0)]
    pitch = 0.0 if vehicle == "copter" else 15.0
    items.append(
        MissionItem(1, mavlink.MAV_CMD_NAV_TAKEOFF, rel, (pitch, 0, 0, 0), HOME.lat_deg, HOME.lon_deg, alt)
    )
    for lat, lon, amsl in lla:
        items.append(MissionItem(len(items), mavlink.MAV_CMD_NAV_WAYPOINT, rel, (0, 0, 0, 0), lat, lon, amsl))
    items.append(
        MissionItem(len(items), mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH, 2, (0, 0, 0, 0), 0.0, 0.0, 0.0)
    )
    return items


@dataclass(frozen=True)
class Corner:
    turn_deg: float
    cut_m: float  # furthest inside both legs' lines
    overshoot_m: float  # furthest outside the outgoing line, after the waypoint
    closest_m: float  # to the waypoint
    slowest_ms: float


def track_rows(track: np.ndarray, home: GeoPoint = HOME) -> np.ndarray:
    """Real rows (t, lat, lon, rel_alt, vn, ve) as (t, east, north, up, speed)."""
    enu = to_enu(np.c_[track[:, 1], track[:, 2], track[:, 3] + home.alt_m], home)
    return np.c_[track[:, 0], enu, np.hypot(track[:, 4], track[:, 5])]


def sim_rows(states: list[tuple[kinematics.State, int]]) -> np.ndarray:
    return np.array([(s.t_s, s.east_m, s.north_m, s.up_m, s.speed_mps) for s, _ in states])


def corners(rows: np.ndarray, pts: np.ndarray, alt_m: float) -> list[Corner]:
    """Per inner waypoint of `pts`, how the track (rows of t, e, n, u, speed) flew its corner.

    The track is cut into windows in time order, from its closest approach to
    the middle of the incoming leg to that of the outgoing leg, so that other
    legs passing nearby do not count.
    """
    air = rows[rows[:, 3] > 0.5 * alt_m]
    xy = air[:, 1:3]
    mids = (pts[:-1] + pts[1:]) / 2
    marks, start = [], 0
    for m in mids:
        d = np.linalg.norm(xy[start:] - m, axis=1)
        start += int(np.argmin(d))
        marks.append(start)
    out = []
    for k in range(1, len(pts) - 1):
        a, w, b = pts[k - 1], pts[k], pts[k + 1]
        seg = slice(marks[k - 1], marks[k] + 1)
        p = xy[seg] - w
        u = (w - a) / np.linalg.norm(w - a)
        v = (b - w) / np.linalg.norm(b - w)
        turn = math.degrees(math.acos(float(np.clip(u @ v, -1, 1))))
        s = np.sign(u[0] * v[1] - u[1] * v[0])
        nu, nv = s * np.array([-u[1], u[0]]), s * np.array([-v[1], v[0]])  # inward normals
        a_in, a_out = p @ nu, p @ nv
        wedge = (a_in > 0) & (a_out > 0)
        cut = float(np.minimum(a_in, a_out)[wedge].max()) if wedge.any() else 0.0
        after = p @ v > 0
        over = float(max(0.0, (-a_out[after]).max())) if after.any() else 0.0
        out.append(Corner(turn, cut, over, float(np.linalg.norm(p, axis=1).min()), float(air[seg, 4].min())))
    return out


def corner_table(vehicle: str, real_dir: Path) -> list[str]:
    path = real_dir / f"calib-{vehicle}-default.npy"
    limits = sim_limits(vehicle)
    pts = corner_points(vehicle)
    sim = corners(
        sim_rows(nav.fly_states(corner_mission(vehicle), HOME, limits, dt=0.1)), pts, ALT_M[vehicle]
    )
    lines = [f"### {vehicle}: corners of known turn angle ({path.name})", ""]
    if not path.exists():
        return [*lines, f"(no real flight at {path}: skipped)", ""]
    real = corners(track_rows(np.load(path)), pts, ALT_M[vehicle])
    lines += [
        "| turn | cut real / sim | overshoot real / sim | closest to WP real / sim | slowest real / sim |",
        "|---:|---:|---:|---:|---:|",
    ]
    for r, m in zip(real, sim):
        lines.append(
            f"| {r.turn_deg:.0f} deg | {r.cut_m:.1f} / {m.cut_m:.1f} m | {r.overshoot_m:.1f} / {m.overshoot_m:.1f} m"
            f" | {r.closest_m:.1f} / {m.closest_m:.1f} m | {r.slowest_ms:.1f} / {m.slowest_ms:.1f} m/s |"
        )
    worst_cut = max(abs(r.cut_m - m.cut_m) for r, m in zip(real, sim))
    worst_over = max(abs(r.overshoot_m - m.overshoot_m) for r, m in zip(real, sim))
    worst = max(
        abs(a - b) / max(TOLERANCE_M, TOLERANCE_FRACTION * a)
        for r, m in zip(real, sim)
        for a, b in ((r.cut_m, m.cut_m), (r.overshoot_m, m.overshoot_m))
    )
    lines += [
        "",
        f"largest difference: cut {worst_cut:.1f} m, overshoot {worst_over:.1f} m; every corner within "
        f"{TOLERANCE_FRACTION:.0%} or {TOLERANCE_M:.0f} m: {'yes' if worst <= 1 else 'NO'} "
        f"(worst {worst:.2f} of the tolerance)",
        "",
    ]
    return lines


# ---------------------------------------------------------------- the planned survey


def zone_names() -> list[str]:
    return ["inclusion", "L-shape", "quadrilateral", "triangle", "circle W", "circle E"]


def survey_table(vehicle: str, run: Path) -> list[str]:
    plan_path, track_path = run / f"planned-{vehicle}.plan", run / f"track-{vehicle}.npy"
    lines = [f"### {vehicle}: the planned survey, run {run.name}", ""]
    if not (plan_path.exists() and track_path.exists()):
        return [*lines, f"(no {plan_path.name} and {track_path.name} in {run}: skipped)", ""]
    world = fence_to_world(survey.fence_items(), survey.HOME, None, 0.0)
    real = np.load(track_path)
    real = real[real[:, 3] > 2.0]
    real_enu = to_enu(np.c_[real[:, 1], real[:, 2], real[:, 3] + survey.HOME.alt_m], survey.HOME)
    mission = load_plan(plan_path).mission
    states = nav.fly_states(mission, survey.HOME, sim_limits(vehicle), dt=0.1)
    sim_enu = np.array([(s.east_m, s.north_m) for s, _ in states if s.up_m > 2.0])
    got_real, got_sim = track_clearance(world, real_enu), track_clearance(world, sim_enu)
    names = zone_names()
    lines += ["| zone | real | sim | sim - real |", "|---|---:|---:|---:|"]
    for zr, zs in zip(got_real.zones, got_sim.zones):
        name = names[zr.index] if zr.index < len(names) else str(zr.index)
        lines.append(
            f"| {name} | {zr.closest_m:.1f} m | {zs.closest_m:.1f} m | {zs.closest_m - zr.closest_m:+.1f} m |"
        )
    least_r, least_s = got_real.least_exclusion_m, got_sim.least_exclusion_m
    lines += [
        f"| **least exclusion** | **{least_r:.1f} m** | **{least_s:.1f} m** | **{least_s - least_r:+.1f} m** |",
        "",
    ]
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--real", type=Path, default=Path("/tmp/apx"), help="directory of the recorded real flights"
    )
    ap.add_argument("--runs", default="b1,b3", help="run subdirectories with planned-*.plan and track-*.npy")
    args = ap.parse_args(argv)
    lines: list[str] = []
    for vehicle in ("copter", "plane"):
        lines += corner_table(vehicle, args.real)
    for run in args.runs.split(","):
        for vehicle in ("copter", "plane"):
            lines += survey_table(vehicle, args.real / run)
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
