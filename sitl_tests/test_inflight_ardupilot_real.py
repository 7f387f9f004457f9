"""In flight on real ArduPilot SITL: the service and a fence changed while the vehicle flies its mission in AUTO.

The vehicle flies the service's planned survey (companion/sitl/survey.py);
the ground station (pymavlink on SERIAL0) uploads a new fence mid-flight;
the service is `companion run` on SERIAL1 with the `[inflight] policy` under
test. Around the fence change the simulation runs at 2x (SIM_SPEEDUP), so
that the service's reaction, in wall seconds, is a few tens of metres of
flight; before and after it runs at the fixture's speed. Skipped without the
SITL binaries (`GEOPLAN_ARDUPILOT_SITL`, default ../shared/ardupilot-sitl).
"""

from __future__ import annotations

import math
import re
import time

import pytest
from ardupilot_fixtures import MARGIN_M, SPEEDUP, start_sitl, write_survey
from ardupilot_fixtures import companion as run_companion
from inflight_real import (
    Record,
    ServiceProcess,
    along_route_m,
    clearance,
    lane_end_m,
    pump,
    set_speedup,
    upload_fence,
)
from pymavlink import mavutil

from companion.files.plans import Plan, load_plan, save_plan
from companion.sitl.flight import arm
from companion.sitl.lossy import LossyRelay
from companion.sitl.survey import exclusion_circle

pytestmark = pytest.mark.sitl
M = mavutil.mavlink
REACTION_SPEEDUP = 2.0
LOSSY_TRANSFER_TIMEOUT_S = 0.3


def fly_planned_survey(
    tmp_path,
    vehicle: str,
    policy: str | None,
    relay: LossyRelay | None = None,
    inflight: str = "",
    plan: Plan | None = None,
):
    """SITL started, the operator's survey (or `plan`) uploaded, the service planned it (`inflight`: more
    lines of its `[inflight]` section), the vehicle armed in AUTO. With `relay`, the service's link goes
    through it (its loss off until the test turns it on)."""
    sitl = start_sitl(vehicle)
    service = None
    try:
        url = sitl.serial1
        if relay is not None:
            relay.upstream = ("127.0.0.1", int(sitl.serial1.rsplit(":", 1)[1]))
            url = relay.start().url
        source = write_survey(tmp_path, vehicle)
        if plan is not None:
            save_plan(plan, source)
        for kind in ("fence", "mission"):
            up = run_companion(kind, "upload", "--connect", sitl.serial1, str(source), cwd=tmp_path)
            assert up.returncode == 0, up.stdout + up.stderr
        # Over a lossy link the mission protocol's per-step timeout sets the reaction time: SITL answers
        # within milliseconds, so a short one (docs/deploy.md, "In flight") is what a direct link can use.
        fast = f"transfer_timeout_s = {LOSSY_TRANSFER_TIMEOUT_S}\n" if relay is not None else ""
        service = ServiceProcess(tmp_path, url, MARGIN_M[vehicle], policy, fast, inflight)
        assert service.wait_for("uploaded and verified"), "".join(service.lines())
        sitl.request_streams(10.0)
        sitl.gcs.set_mode("AUTO")
        time.sleep(0.3)
        assert arm(sitl)
        if vehicle == "copter":
            sitl.command(M.MAV_CMD_MISSION_START, 0, 0)
    except BaseException:
        if service is not None:
            service.stop()
        sitl.stop()
        raise
    return sitl, service, load_plan(source)


def test_fence_change_in_auto_is_deferred_on_real_arducopter(tmp_path):
    sitl, service, plan = fly_planned_survey(tmp_path, "copter", "defer")
    try:
        gcs, rec = sitl.gcs, Record()
        # on the second lane (north 450 m), airborne in AUTO
        assert pump(gcs, rec, lambda: rec.east_north[1] > 400 and rec.alt_m > 30, 60), rec.seqs
        seqs_before = [s for _, s in rec.seqs]
        circle = exclusion_circle(500.0, 750.0, 40.0)  # on the third lane, still to be flown
        t_upload = time.monotonic()
        assert upload_fence(gcs, rec, list(plan.fence) + [circle])
        t_fence = time.monotonic()
        said = pump(gcs, rec, lambda: rec.said("geoplan", t_fence) is not None, 20)
        t_said = rec.said("in flight", t_fence) or math.nan
        # the circle lies on the route ahead: a CRITICAL names it with the distance along the route
        ahead = pump(gcs, rec, lambda: rec.said("ZONE AHEAD", t_fence) is not None, 10)
        pump(gcs, rec, lambda: False, 3.0)  # a few more polls, still flying
        k = next((i for i, (t, _, x) in enumerate(rec.texts) if "ZONE AHEAD" in x and t >= t_fence), None)
        assert ahead and k is not None, [x for _, _, x in rec.texts][-8:] + service.lines()[-5:]
        warned = re.fullmatch(r"geoplan: ZONE AHEAD circle seq (\d+): (\d+) m, (\d+) s", rec.texts[k][2])
        assert warned and rec.texts[k][1] == M.MAV_SEVERITY_CRITICAL, rec.texts[k]
        expected = along_route_m(plan.mission, rec.where[k], (500.0, 750.0), 40.0 + MARGIN_M["copter"])
        print(
            f"real ArduCopter defer: ZONE AHEAD {warned[2]} m, {warned[3]} s after the fence was stored "
            f"{rec.texts[k][0] - t_fence:.1f} s; along the operator's route {expected:.0f} m"
        )
        assert int(warned[1]) == len(plan.fence)
        assert abs(int(warned[2]) - expected) < 60.0  # the planned detours round the other zones
        seqs = [s for _, s in rec.seqs]
        print(
            f"real ArduCopter defer: fence upload {t_fence - t_upload:.1f} s, fence stored to the "
            f"GCS seeing the STATUSTEXT {t_said - t_fence:.1f} s; MISSION_CURRENT {seqs_before} -> {seqs}"
        )
        assert said, [x for _, _, x in rec.texts][-8:] + service.lines()[-5:]
        assert service.count("uploaded and verified") == 1, "uploaded in flight:\n" + "".join(service.lines())
        assert service.count("replan deferred") or service.count("while the vehicle flies"), "".join(
            service.log
        )
        assert seqs == sorted(seqs), f"the mission index went back: {seqs}"
        assert rec.alt_m > 30, "the copter is still flying its mission"
    finally:
        service.stop()
        sitl.stop()


def finished(rec: Record, vehicle: str, last_seq: int) -> bool:
    """The copter landed and disarmed after its RTL; the plane (which circles home after RTL) is back home."""
    if vehicle == "copter":
        return rec.disarmed_after_flight
    return bool(rec.seqs) and rec.seqs[-1][1] >= last_seq and math.hypot(*rec.east_north) < 150.0


@pytest.mark.parametrize(
    ("vehicle", "loss"),
    [
        ("copter", 0.0),
        ("plane", 0.0),
        ("copter", 0.2),
        ("plane", 0.2),
    ],
    ids=["copter", "plane", "copter-loss20", "plane-loss20"],
)
def test_replan_goes_round_a_new_circle_across_the_current_leg(tmp_path, vehicle, loss):
    """With the default configuration (no `[inflight]` section), a 40 m circle appears on the lane being
    flown, 350 m or more ahead: the vehicle is held (copter BRAKE,
    plane LOITER), replanned from there, resumes, keeps the margin from every zone, reaches the lane's end
    and finishes its mission. With 20 % of the service's frames lost each way from the fence change until
    the outcome, the replan either lands as without loss, or fails and the vehicle stays held: it flies
    the old route or the new one, never a mixture."""
    margin = MARGIN_M[vehicle]
    relay = LossyRelay(("127.0.0.1", 0), seed=11) if loss else None
    sitl, service, plan = fly_planned_survey(tmp_path, vehicle, None, relay)  # the default: replan
    try:
        gcs, rec = sitl.gcs, Record()
        on_lane3 = (
            (lambda: rec.east_north[1] > 740 and rec.east_north[0] > 20)
            if vehicle == "copter"
            else (lambda: rec.east_north[1] > (500 if loss else 700) and rec.east_north[0] > 0)
        )  # the plane under loss: earlier, on its way to the lane (it reacts slower and needs room to loiter)
        assert pump(gcs, rec, lambda: rec.east_north[1] > 600 and rec.alt_m > 30, 120), rec.east_north
        # on the way to the third lane (north 750 m, flown eastward); real time under loss, where every
        # lost request costs a timeout
        reaction_speedup = 1.0 if loss else REACTION_SPEEDUP
        set_speedup(gcs, reaction_speedup, rec)
        assert pump(gcs, rec, on_lane3, 60), rec.east_north
        here = rec.east_north
        centre = (450.0, 750.0)
        fence = list(plan.fence) + [exclusion_circle(*centre, 40.0)]
        assert upload_fence(gcs, rec, fence)
        t_fence = time.monotonic()
        if relay is not None:
            relay.drop = loss

        # the service's log is the judge: under loss its STATUSTEXT (sent once) may never reach the GCS
        def replanned() -> bool:
            return bool(service.count("replanned in flight from the held position"))

        def failed_held() -> bool:
            return bool(service.count("in-flight replan failed"))

        def cannot_hold() -> bool:
            return bool(service.count("a new fence zone lies on the route ahead, but"))

        done = pump(gcs, rec, lambda: replanned() or failed_held() or cannot_hold(), 150 if loss else 60)
        if relay is not None:
            relay.drop = 0.0
        pump(gcs, rec, lambda: False, 1.0)  # the STATUSTEXT, if it came through
        texts = [x for _, _, x in rec.texts if "geoplan" in x]
        if loss and done and failed_held():  # failed under loss: held, never flying on
            hold = 17 if vehicle == "copter" else 12
            pump(gcs, rec, lambda: False, 3.0)
            print(
                f"real Ardu{vehicle} replan under {loss:.0%} loss failed, held: {texts}; modes {rec.modes[-3:]}"
            )
            print("".join(x for x in service.lines() if "CRITICAL" in x or "ERROR" in x))
            assert rec.modes[-1][1] == hold, rec.modes[-4:]
            return
        if not (done and replanned()):
            print(f"vehicle at {here[0]:.0f} E, {here[1]:.0f} N at the fence change")
            print("".join(service.lines()[-40:]))
        assert done and replanned(), texts
        assert loss or rec.said("replanned in flight", t_fence), f"no STATUSTEXT on a loss-free link: {texts}"
        modes = [t for t, _ in rec.modes if t > t_fence]  # held, then AUTO again
        t_hold, t_resumed = (modes + [math.nan, math.nan])[:2]
        set_speedup(gcs, SPEEDUP[vehicle], rec)
        flown = pump(
            gcs,
            rec,
            lambda: finished(rec, vehicle, rec.seqs[-1][1] if rec.said("RTL", t_fence) else 10**6),
            300,
        )
        clr = clearance(rec, fence)
        lane_end = lane_end_m(rec)
        print(
            f"real Ardu{vehicle.capitalize()} replan ({loss:.0%} loss, {relay.dropped if relay else 0} frames "
            f"dropped): circle at {centre} r 40, the vehicle at ({here[0]:.0f} E, "
            f"{here[1]:.0f} N); fence stored to hold {t_hold - t_fence:.1f} s, to AUTO at the new current item "
            f"{t_resumed - t_fence:.1f} s wall (x{reaction_speedup:g}); items {[s for _, s in rec.seqs]}; closest "
            f"approach {clr.least_exclusion_m:.1f} m (margin {margin:g}): {clr.describe()}; lane end passed at "
            f"{lane_end:.1f} m; finished {flown}; {texts}"
        )
        assert clr.least_exclusion_m >= margin - 1.0, clr.describe()
        assert clr.outside_inclusion == 0
        assert lane_end < 30.0, "the vehicle never reached the lane's end"
        assert flown, "the mission did not finish"
        assert service.count("uploaded and verified") + service.count("replanned in flight") >= 2
    finally:
        service.stop()
        sitl.stop()
        if relay is not None:
            relay.stop()


AUTO = {"copter": 3, "plane": 10}


def rtl_rerouted(gcs, rec: Record, service: ServiceProcess, fence, vehicle: str) -> None:
    """RTL switched on by the ground station on the last lane, near the far corner, where the straight way
    home crosses the L-shaped zone: the service (`[inflight] return_route`, the default) holds the vehicle,
    plans the way home and resumes in AUTO; the flown return keeps the margin and ends at home."""
    margin = MARGIN_M[vehicle]
    assert pump(gcs, rec, lambda: rec.east_north[0] > 900 and rec.east_north[1] > 760, 120), rec.east_north
    set_speedup(gcs, REACTION_SPEEDUP, rec)  # before the switch: the service reacts in wall time
    # flown westward along north 1050 m, from x 560 m to the corner the straight way home crosses the L
    assert pump(gcs, rec, lambda: rec.east_north[1] > 1000 and rec.east_north[0] < 850, 60), rec.east_north
    here, row, t_rtl = rec.east_north, len(rec.rows), time.monotonic()
    gcs.set_mode("RTL")

    def outcome() -> bool:
        return bool(service.count("RTL: the straight way home crossed") or service.count("RTL not rerouted"))

    decided = pump(gcs, rec, outcome, 30)
    rerouted = service.count("RTL: the straight way home crossed")
    modes = [(round(t - t_rtl, 1), m) for t, m in rec.modes if t >= t_rtl]
    set_speedup(gcs, SPEEDUP[vehicle], rec)
    home = pump(gcs, rec, lambda: finished(rec, vehicle, 0) and len(rec.rows) > row + 50, 300)
    clr = clearance(rec, fence, row)
    print(
        f"real Ardu{vehicle.capitalize()} RTL at ({here[0]:.0f} E, {here[1]:.0f} N): modes after the switch "
        f"{modes[:4]} (wall s, x{REACTION_SPEEDUP:g}); closest approach on the way home "
        f"{clr.least_exclusion_m:.1f} m (margin {margin:g}): {clr.describe()}; home {home}"
    )
    assert decided and rerouted, "".join(service.lines()[-30:])
    assert clr.least_exclusion_m >= margin - 1.0, clr.describe()
    assert clr.outside_inclusion == 0
    assert home, f"not home: {rec.east_north}"


@pytest.mark.parametrize("vehicle", ["copter", "plane"])
def test_fence_change_clear_of_the_route_ahead_keeps_the_current_item_on_real_ardupilot(tmp_path, vehicle):
    """A circle on a lane already flown changes the operator's plan but not the route ahead: no hold, no
    upload, MISSION_CURRENT goes on in order, a NOTICE says the mission was kept. The same flight then
    returns by an RTL the service reroutes round the zones (`rtl_rerouted`)."""
    sitl, service, plan = fly_planned_survey(tmp_path, vehicle, "replan")
    try:
        gcs, rec = sitl.gcs, Record()
        assert pump(gcs, rec, lambda: rec.east_north[1] > 600 and rec.alt_m > 30, 120), rec.east_north
        uploads = service.count("uploaded and verified")
        modes_before = len(rec.modes)
        fence = list(plan.fence) + [exclusion_circle(500.0, 150.0, 30.0)]
        assert upload_fence(gcs, rec, fence)
        t_fence = time.monotonic()
        said = pump(gcs, rec, lambda: rec.said("geoplan", t_fence) is not None, 20)
        pump(gcs, rec, lambda: False, 3.0)
        texts = [x for t, _, x in rec.texts if "geoplan" in x and t >= t_fence]
        seqs = [s for _, s in rec.seqs]
        print(
            f"real Ardu{vehicle.capitalize()}, fence change behind the vehicle: {texts}; MISSION_CURRENT {seqs}; "
            f"STATUSTEXT {rec.said('geoplan', t_fence) - t_fence:.1f} s after the fence was stored"
        )
        assert said and any("new fence clear of route: mission kept" in x for x in texts), (
            texts + service.lines()[-6:]
        )
        assert service.count("uploaded and verified") == uploads, "uploaded in flight"
        assert all(m == AUTO[vehicle] for _, m in rec.modes[modes_before:]), (
            f"the mode changed: {rec.modes[modes_before:]}"
        )
        assert seqs == sorted(seqs), f"the mission index went back: {seqs}"
        rtl_rerouted(gcs, rec, service, fence, vehicle)
    finally:
        service.stop()
        sitl.stop()


@pytest.mark.parametrize(
    ("vehicle", "radius_m"), [("copter", 60.0), ("plane", 120.0)], ids=["copter", "plane"]
)
def test_zone_round_the_vehicle_gets_no_upload_and_a_critical_statustext_on_real_ardupilot(
    tmp_path, vehicle, radius_m
):
    """A circle appears round the flying vehicle (60 m round a copter, 120 m round a plane): nothing is
    uploaded, the mission index goes on, the ground station gets a CRITICAL STATUSTEXT naming the zone
    (ArduPilot's own fence action stays in charge)."""
    sitl, service, plan = fly_planned_survey(tmp_path, vehicle, "replan")
    try:
        gcs, rec = sitl.gcs, Record()
        assert pump(gcs, rec, lambda: rec.east_north[1] > 400 and rec.alt_m > 30, 120), rec.east_north
        set_speedup(gcs, REACTION_SPEEDUP, rec)
        uploads = service.count("uploaded and verified")
        here = rec.east_north
        assert upload_fence(gcs, rec, list(plan.fence) + [exclusion_circle(here[0], here[1], radius_m)])
        t_fence = time.monotonic()
        said = pump(gcs, rec, lambda: rec.said("geoplan", t_fence) is not None, 20)
        pump(gcs, rec, lambda: False, 2.0)
        texts = [(sev, x) for t, sev, x in rec.texts if "geoplan" in x and t >= t_fence]
        seqs = [s for _, s in rec.seqs]
        print(
            f"real Ardu{vehicle.capitalize()}, zone round the vehicle at ({here[0]:.0f} E, {here[1]:.0f} N): {texts}; "
            f"STATUSTEXT {rec.said('geoplan', t_fence) - t_fence:.1f} s after the fence was stored"
        )
        assert said and texts[0][0] == M.MAV_SEVERITY_CRITICAL and "VEHICLE" in texts[0][1], texts
        assert service.count("uploaded and verified") == uploads, "uploaded with the vehicle inside a zone"
        assert seqs == sorted(seqs), f"the mission index went back: {seqs}"
    finally:
        service.stop()
        sitl.stop()


def test_armed_in_loiter_is_replanned_without_a_mode_change_on_real_arducopter(tmp_path):
    """The pilot has switched the copter to LOITER on the lane when a circle appears ahead: the mission is
    replanned from where it is, the mode stays LOITER, the current item is set to the waypoint there; back
    in AUTO it flies round the circle, keeps the margin and finishes."""
    sitl, service, plan = fly_planned_survey(tmp_path, "copter", "replan")
    try:
        gcs, rec = sitl.gcs, Record()
        assert pump(gcs, rec, lambda: rec.east_north[1] > 600 and rec.alt_m > 30, 120), rec.east_north
        set_speedup(gcs, REACTION_SPEEDUP, rec)
        assert pump(gcs, rec, lambda: rec.east_north[1] > 740 and rec.east_north[0] > 20, 60), rec.east_north
        gcs.set_mode("LOITER")
        assert pump(gcs, rec, lambda: bool(rec.modes) and rec.modes[-1][1] == 5, 10), rec.modes[-3:]
        fence = list(plan.fence) + [exclusion_circle(450.0, 750.0, 40.0)]
        assert upload_fence(gcs, rec, fence)
        t_fence = time.monotonic()
        done = pump(gcs, rec, lambda: bool(service.count("replanned in flight from the held position")), 60)
        pump(gcs, rec, lambda: False, 1.0)
        modes_after = [m for t, m in rec.modes if t > t_fence]
        line = next(x for x in service.lines() if "replanned in flight from the held position" in x)
        resume = int(line.split("resuming at item ", 1)[1].split()[0])
        current = rec.seqs[-1][1]
        t_said = (rec.said("replanned in flight", t_fence) or math.nan) - t_fence
        assert done and not modes_after, f"the mode changed: {modes_after}"
        assert current == resume, f"MISSION_CURRENT {current}, the service set {resume}"
        gcs.set_mode("AUTO")
        set_speedup(gcs, SPEEDUP["copter"], rec)
        flown = pump(gcs, rec, lambda: rec.disarmed_after_flight, 300)
        clr = clearance(rec, fence)
        lane_end = lane_end_m(rec)
        print(
            f"real ArduCopter in LOITER: replanned {t_said:.1f} s after the fence was stored (x{REACTION_SPEEDUP:g}),"
            f" mode kept, MISSION_CURRENT {current}; closest approach {clr.least_exclusion_m:.1f} m "
            f"(margin {MARGIN_M['copter']:g}); lane end passed at {lane_end:.1f} m; finished {flown}"
        )
        assert clr.least_exclusion_m >= MARGIN_M["copter"] - 1.0, clr.describe()
        assert lane_end < 30.0 and flown
    finally:
        service.stop()
        sitl.stop()
