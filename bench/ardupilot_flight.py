"""Plan the survey with the service, fly it on real ArduPilot SITL, and compare the plan with the flown track.

For each vehicle (ArduCopter, ArduPlane): start SITL, upload the survey's
fence and mission (companion/sitl/survey.py), run `companion plan-once`,
fly the uploaded mission in AUTO at the speedup, then print the planned and
flown closest approach to every exclusion zone, R1 from the parameters
against the tightest turn flown at cruise speed, the flight's simulated and
wall time.

    python bench/ardupilot_flight.py [--vehicle copter|plane|both] [--speedup N]

Needs the SITL binaries (GEOPLAN_ARDUPILOT_SITL, default ../shared/ardupilot-sitl).
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sitl_tests"))

from ardupilot_fixtures import MARGIN_M, SPEEDUP, clearance_of, companion, start_sitl, write_survey  # noqa: E402

from companion.files.plans import load_plan  # noqa: E402
from companion.geo.fence_world import fence_to_world  # noqa: E402
from companion.geo.track import track_clearance  # noqa: E402
from companion.sim.nav import mission_targets  # noqa: E402
from companion.sitl import survey  # noqa: E402
from companion.sitl.ardupilot import missing_reason  # noqa: E402
from companion.sitl.flight import Flight, fly_mission  # noqa: E402


def planned_clearance(plan_path: Path) -> float:
    """The planned mission's polyline (sampled every metre) against the exclusion zones."""
    points = np.array([p for _, p in mission_targets(load_plan(plan_path).mission, survey.HOME)])
    dense = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(np.linalg.norm(b[:2] - a[:2])))
        dense.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
    world = fence_to_world(survey.fence_items(), survey.HOME, None, 0.0)
    return track_clearance(world, np.array(dense)).least_exclusion_m


def tightest_turn(flight: Flight, cruise_fraction: float = 0.8) -> tuple[float, int | None]:
    """The smallest radius speed / heading rate held over 2 s at cruise speed (the R1 the autopilot flies),
    and the row of `flight.track` (above 5 m) where that turn starts (None when no turn was held)."""
    rows = np.flatnonzero(flight.track[:, 3] > 5.0)
    tr = flight.track[rows]
    speed = np.hypot(tr[:, 4], tr[:, 5])
    cruise = np.median(speed) if len(tr) else 0.0
    heading = np.unwrap(np.arctan2(tr[:, 5], tr[:, 4]))
    t = tr[:, 0]
    best: tuple[float, int | None] = (float("inf"), None)
    for i in range(len(tr)):
        j = np.searchsorted(t, t[i] + 2.0)
        if j >= len(tr) or speed[i:j].min() < cruise_fraction * cruise:
            continue
        rate = abs(heading[j] - heading[i]) / (t[j] - t[i])
        if rate > 1e-3:
            best = min(best, (float(speed[i:j].mean() / rate), int(rows[i])), key=lambda b: b[0])
    return best


def tightest_turn_m(flight: Flight, cruise_fraction: float = 0.8) -> float:
    """The radius of `tightest_turn`."""
    return tightest_turn(flight, cruise_fraction)[0]


def fly(vehicle: str, speedup: float | None, save: Path | None = None) -> None:
    reason = missing_reason(vehicle)
    if reason:
        print(f"{vehicle}: skipped: {reason}")
        return
    if speedup:
        SPEEDUP[vehicle] = speedup
    with tempfile.TemporaryDirectory() as tmp:
        tmp_path = Path(tmp)
        sitl = start_sitl(vehicle)
        try:
            url = sitl.serial1
            source = write_survey(tmp_path, vehicle)
            for kind in ("fence", "mission"):
                companion(kind, "upload", "--connect", url, str(source), cwd=tmp_path)
            out = tmp_path / "planned.plan"
            got = companion(
                "plan-once",
                "--connect",
                url,
                "--margin",
                str(MARGIN_M[vehicle]),
                "--backup-dir",
                str(tmp_path / "backups"),
                "--out",
                str(out),
                cwd=tmp_path,
            )
            limits = re.search(r"limits: R1 ([\d.]+) m", got.stdout + got.stderr)
            if got.returncode != 0:
                print(f"{vehicle}: plan-once failed ({got.returncode}): {(got.stdout + got.stderr)[-400:]}")
                return
            planned = load_plan(out)
            t0 = time.monotonic()
            flight = fly_mission(
                sitl, last_seq=len(planned.mission) - 1, lands=True, sim_budget_s=3000, wall_budget_s=600
            )
            wall = time.monotonic() - t0
            if save is not None:
                save.mkdir(parents=True, exist_ok=True)
                np.save(save / f"track-{vehicle}.npy", flight.track)
                (save / f"planned-{vehicle}.plan").write_text(out.read_text())
            planned_m = planned_clearance(out)
        finally:
            sitl.stop()
    flown = clearance_of(flight)
    print(f"{vehicle} (margin {MARGIN_M[vehicle]:g} m, speedup {SPEEDUP[vehicle]:g}):")
    print(f"  planned closest approach {planned_m:6.1f} m")
    print(f"  flown closest approach   {flown.least_exclusion_m:6.1f} m   ({flown.describe()})")
    print(
        f"  R1 from parameters {limits.group(1) if limits else '?'} m, tightest turn flown at cruise "
        f"{tightest_turn_m(flight):.1f} m"
    )
    print(
        f"  mission completed: {flight.completed}; {flight.sim_s:.0f} s simulated in {wall:.0f} s wall "
        f"({flight.sim_s / max(wall, 1e-9):.1f} x)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicle", choices=["copter", "plane", "both"], default="both")
    parser.add_argument("--speedup", type=float, default=None, help="SITL speedup (default: the tests')")
    parser.add_argument(
        "--save",
        type=Path,
        default=None,
        metavar="DIR",
        help="write each flight's track (.npy: t, lat, lon, rel alt, vn, ve) and planned .plan here",
    )
    args = parser.parse_args()
    for vehicle in ["copter", "plane"] if args.vehicle == "both" else [args.vehicle]:
        fly(vehicle, args.speedup, args.save)


if __name__ == "__main__":
    main()
