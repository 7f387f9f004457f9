"""The way home on real autopilots: RTL from three points of the survey and the mission's own RTL.

On real ArduCopter and ArduPlane SITL (../shared/ardupilot-sitl, or
GEOPLAN_ARDUPILOT_SITL) and the PX4 SIH quad (../shared/px4-sitl, or
GEOPLAN_PX4_SITL), `companion run` in its default configuration plans the
survey of companion/sitl/survey.py and the vehicle flies it in AUTO. The
ground station switches to RTL half way along the first lane, half way
along the third ("middle") and at the far waypoint, each in its own
flight, twice:

- planned: the service as configured by default (`[inflight] return_route`
  on): it reroutes an RTL whose straight way home meets a zone;
- straight: the same with `return_route = false`: the autopilot's own RTL.

A fourth flight per vehicle ("final") flies the survey cut at the far
waypoint and ending with its RTL item: the service plans that return as a
leg. Its straight counterpart is the far waypoint's straight flight (the
same start, the same autopilot RTL).

Per vehicle and point it prints the closest approach to any exclusion zone
from the switch until landed (copter, quad) or back circling home (plane),
in metres (negative: inside), points outside the inclusion fence, the
distance flown and the planned return's extra distance.

    python bench/return_flights.py [--vehicles copter,plane,quad] [--points first,middle,far,final]
        [--markdown]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sitl_tests"))

from inflight_real import Record, clearance, pump, set_speedup  # noqa: E402
from pymavlink import mavutil  # noqa: E402
from test_inflight_ardupilot_real import REACTION_SPEEDUP, SPEEDUP, finished, fly_planned_survey  # noqa: E402
from test_inflight_px4_real import PX4_AUTO_RTL, fly_planned_lane  # noqa: E402
from test_inflight_px4_real import stop as stop_px4  # noqa: E402

from companion.files.plans import Plan  # noqa: E402
from companion.mavlink.command_ids import CMD_RTL, CMD_WAYPOINT  # noqa: E402
from companion.mavlink.items import MissionItem  # noqa: E402
from companion.sitl import ardupilot, px4, survey  # noqa: E402

M = mavutil.mavlink
POINTS = {"first": (500.0, 150.0), "middle": (500.0, 750.0), "far": (1000.0, 1050.0)}
LABELS = {"first": "first lane", "middle": "middle", "far": "far waypoint", "final": "mission's RTL"}
NEAR_M = {"copter": 25.0, "plane": 60.0, "quad": 25.0}  # the switch: this close to the point
PROFILE = {"copter": survey.COPTER, "plane": survey.PLANE, "quad": survey.COPTER}
MARGIN_M = {"copter": 5.0, "plane": 8.0, "quad": 5.0}


@dataclass
class Outcome:
    vehicle: str
    point: str
    variant: str
    start: tuple[float, float]
    closest_m: float
    outside: int
    flown_m: float
    home: bool
    detail: str


def cut_survey(vehicle: str) -> list[MissionItem]:
    """The survey's mission up to its far waypoint (1000 E, 1050 N), then RTL."""
    items = survey.mission_items(PROFILE[vehicle])
    far = [i for i, it in enumerate(items) if i and it.command == CMD_WAYPOINT][
        6
    ]  # lane 4: east end (0 is home)
    rtl = next(it for it in items if it.command == CMD_RTL)
    return [replace(it, seq=i) for i, it in enumerate([*items[: far + 1], rtl])]


def _near(rec: Record, point: tuple[float, float], within_m: float) -> bool:
    """Within `within_m` of `point`; on a lane (the first and third are flown eastward) the switch comes
    where the route passes the point's east, which a detour round a zone may pass some way off."""
    e, n = rec.east_north
    if rec.alt_m < 20.0:
        return False
    if point != POINTS["far"] and within_m < 100.0:
        return e >= point[0] and abs(n - point[1]) < 80.0
    return math.hypot(e - point[0], n - point[1]) < within_m


def fly_ardupilot(vehicle: str, point: str, variant: str, tmp: Path) -> Outcome:
    inflight = "return_route = false\n" if variant == "straight" else ""
    plan = None
    if point == "final":
        plan = Plan(home=survey.HOME, mission=cut_survey(vehicle), fence=survey.fence_items())
    sitl, service, planned = fly_planned_survey(tmp, vehicle, None, inflight=inflight, plan=plan)
    try:
        gcs, rec = sitl.gcs, Record()
        target = POINTS["far" if point == "final" else point]
        assert pump(gcs, rec, lambda: _near(rec, target, 250.0), 600), rec.east_north
        set_speedup(gcs, REACTION_SPEEDUP, rec)  # the service reacts in wall time
        assert pump(gcs, rec, lambda: _near(rec, target, NEAR_M[vehicle]), 120), rec.east_north
        start, row = rec.east_north, len(rec.rows)
        if point != "final":
            gcs.set_mode("RTL")
        pump(
            gcs,
            rec,
            lambda: bool(service.count("RTL: the straight way home") or service.count("RTL not")),
            15,
        )
        set_speedup(gcs, SPEEDUP[vehicle], rec)
        home = pump(gcs, rec, lambda: finished(rec, vehicle, 0) and len(rec.rows) > row + 50, 400)
        return _outcome(vehicle, point, variant, start, rec, row, list(planned.fence), home, service)
    finally:
        service.stop()
        sitl.stop()


def fly_px4(point: str, variant: str, tmp: Path) -> Outcome:
    inflight = "return_route = false\n" if variant == "straight" else ""
    mission = cut_survey("quad") if point == "final" else survey.mission_items(PROFILE["quad"])
    sitl, service, plan = fly_planned_lane(tmp, "quad", None, mission=mission, inflight=inflight)
    try:
        gcs, rec = sitl.gcs, Record()
        target = POINTS["far" if point == "final" else point]
        assert pump(gcs, rec, lambda: _near(rec, target, NEAR_M["quad"]), 900), rec.east_north
        start, row = rec.east_north, len(rec.rows)
        if point != "final":
            main, sub = (PX4_AUTO_RTL >> 16) & 0xFF, (PX4_AUTO_RTL >> 24) & 0xFF
            sitl.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, wait=False)
        home = pump(gcs, rec, lambda: rec.disarmed_after_flight, 600)
        return _outcome("quad", point, variant, start, rec, row, list(plan.fence), home, service)
    finally:
        service.stop()
        stop_px4(sitl)


def _outcome(vehicle, point, variant, start, rec, row, fence, home, service) -> Outcome:
    clr = clearance(rec, fence, row)
    lines = [x.strip() for x in service.lines() if "RTL" in x and ("rerouted" in x or "straight way" in x)]
    home = home and math.hypot(*rec.east_north) < (150.0 if vehicle == "plane" else 15.0)
    return Outcome(
        vehicle, point, variant, start, clr.least_exclusion_m, clr.outside_inclusion, rec.flown_m(row), home,
        lines[-1][-160:] if lines else "",
    )  # fmt: skip


def run(vehicles: list[str], points: list[str]) -> list[Outcome]:
    out: list[Outcome] = []
    for vehicle in vehicles:
        reason = px4.missing_reason() if vehicle == "quad" else ardupilot.missing_reason(vehicle)
        if reason:
            print(f"{vehicle}: skipped: {reason}", file=sys.stderr)
            continue
        for point in points:
            for variant in ("planned",) if point == "final" else ("straight", "planned"):
                t0 = time.monotonic()
                with tempfile.TemporaryDirectory() as tmp:
                    try:
                        got = (
                            fly_px4(point, variant, Path(tmp))
                            if vehicle == "quad"
                            else fly_ardupilot(vehicle, point, variant, Path(tmp))
                        )
                    except AssertionError as exc:
                        print(f"{vehicle} {point} {variant}: flight failed: {exc}", file=sys.stderr)
                        continue
                out.append(got)
                print(
                    f"{vehicle} {LABELS[point]} {variant}: from ({got.start[0]:.0f} E, {got.start[1]:.0f} N) "
                    f"closest {got.closest_m:.1f} m, {got.outside} outside, flown {got.flown_m:.0f} m, home "
                    f"{got.home} ({time.monotonic() - t0:.0f} s wall) {got.detail}",
                    file=sys.stderr,
                    flush=True,
                )
    return out


def table(results: list[Outcome], markdown: bool) -> str:
    by = {(r.vehicle, r.point, r.variant): r for r in results}
    rows = []
    for vehicle in dict.fromkeys(r.vehicle for r in results):
        for point in LABELS:
            planned = by.get((vehicle, point, "planned"))
            straight = by.get((vehicle, "far" if point == "final" else point, "straight"))
            if planned is None and straight is None:
                continue
            s = f"{straight.closest_m:.1f}" if straight else "-"
            p = f"{planned.closest_m:.1f}" if planned else "-"
            extra = f"{planned.flown_m - straight.flown_m:+.0f}" if planned and straight else "-"
            outside = planned.outside if planned else "-"
            home = planned.home if planned else "-"
            rows.append(
                (vehicle, LABELS[point], s, p, extra, str(outside), str(home), f"{MARGIN_M[vehicle]:g}")
            )
    head = (
        "vehicle",
        "RTL at",
        "straight closest m",
        "planned closest m",
        "extra m",
        "outside",
        "home",
        "margin",
    )
    if markdown:
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
    else:
        lines = ["  ".join(f"{h:>18}" for h in head)] + ["  ".join(f"{c:>18}" for c in r) for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vehicles", default="copter,plane,quad")
    parser.add_argument("--points", default="first,middle,far,final")
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    results = run(args.vehicles.split(","), args.points.split(","))
    print(table(results, args.markdown))


if __name__ == "__main__":
    main()
