"""In flight on real PX4 SITL (SIH quad and airplane): a fence changed while the vehicle flies its mission.

The vehicle flies the service's plan of one survey lane (`px4_survey.lane_mission`: takeoff, the lane
north 750 m flown eastward across the quadrilateral, RTL or the landing); the ground station (pymavlink
on PX4's GCS link) uploads a new fence with a circle across the lane ahead; the service (`companion
run`, the default `[inflight]` policy, "replan", unless a test names another) is on the onboard link. PX4 runs at speed factor 5 here (its
speed cannot change at run time), so that the service's reaction in wall seconds is a realistic
distance of flight. Skipped without the build (`GEOPLAN_PX4_SITL`, default ../shared/px4-sitl).
"""

from __future__ import annotations

import math
import os
import time

import pytest
from inflight_real import Record, ServiceProcess, clearance, lane_end_m, pump, upload_fence
from px4_fixtures import MARGIN_M, PARAMS, TRANSFER_TIMEOUT_S
from px4_fixtures import companion as run_companion
from pymavlink import mavutil

from companion.files.plans import Plan, save_plan
from companion.service.replan import PX4_AUTO_LOITER, PX4_AUTO_MISSION
from companion.sitl import px4_survey, survey
from companion.sitl.flight import arm
from companion.sitl.lossy import LossyUdpRelay
from companion.sitl.px4 import Px4Sitl, missing_reason
from companion.sitl.px4_flight import mode_name
from companion.sitl.survey import exclusion_circle

pytestmark = pytest.mark.sitl
M = mavutil.mavlink
SPEED_FACTOR = 5.0


def fly_planned_lane(
    tmp_path,
    vehicle: str,
    policy: str | None,
    relay: bool = False,
    speed_factor: float = SPEED_FACTOR,
    mission=None,
    inflight: str = "",
    params: dict[str, float] | None = None,
):
    """PX4 started, the lane mission (or `mission`) and the survey fence uploaded, planned by the service
    (`inflight`: more lines of its `[inflight]` section; `params`: PX4's beside PARAMS), armed, started. With `relay`, the service's
    onboard link goes through a LossyUdpRelay (its loss off until the test turns it on): `sitl.relay`."""
    reason = missing_reason()
    if reason:
        pytest.skip(reason)
    home = survey.HOME
    sitl = Px4Sitl(
        vehicle,
        speed_factor=speed_factor,
        home=(home.lat_deg, home.lon_deg, home.alt_m),
        params={**PARAMS, **(params or {})},
    )
    sitl.start()
    service = None
    try:
        items = mission if mission is not None else px4_survey.lane_mission(vehicle)
        plan = Plan(home=home, mission=items, fence=survey.fence_items())
        source = tmp_path / f"lane-{vehicle}.plan"
        save_plan(plan, source)
        for kind in ("fence", "mission"):
            up = run_companion(kind, "upload", "--connect", sitl.onboard_url, str(source), cwd=tmp_path)
            assert up.returncode == 0, up.stdout + up.stderr
        url = sitl.onboard_url
        sitl.relay = None
        if relay:  # on PX4's onboard port, once the uploads above have let it go
            sitl.relay = LossyUdpRelay(
                int(url.rsplit(":", 1)[1]),
                seed=int(os.environ.get("GEOPLAN_LOSS_SEED", "11")),
                trace=os.environ.get("GEOPLAN_RELAY_TRACE"),  # a file to record every frame in
            ).start()
            url = sitl.relay.url
        service = ServiceProcess(
            tmp_path,
            url,
            MARGIN_M[vehicle],
            policy,
            f"transfer_timeout_s = {TRANSFER_TIMEOUT_S}\n",
            inflight,
        )
        assert service.wait_for("uploaded and verified"), "".join(service.lines())
        sitl.request_streams(10.0)
        assert take_off(sitl), "the vehicle never left the ground"
    except BaseException:
        if service is not None:
            service.stop()
        stop(sitl)
        raise
    return sitl, service, plan


def take_off(sitl: Px4Sitl, attempts: int = 3, wall_s: float = 30.0) -> bool:
    """Arm and MISSION_START until the vehicle climbs past 2 m. Just after start-up SIH sometimes arms,
    reports "Landing detected" and disarms at once (preflight: no compass data yet): then again."""
    gcs = sitl.gcs
    assert gcs is not None
    for _ in range(attempts):
        if not arm(sitl, wall_timeout_s=30.0, pause_s=0.3):
            continue
        if sitl.command(M.MAV_CMD_MISSION_START, 0, 0) != M.MAV_RESULT_ACCEPTED:
            continue
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            msg = gcs.recv(["GLOBAL_POSITION_INT"], 1.0)
            if msg is not None and msg.relative_alt > 2000:
                return True
    return False


def stop(sitl: Px4Sitl) -> None:
    sitl.stop()
    if getattr(sitl, "relay", None) is not None:
        sitl.relay.stop()


LOSS_SPEED_FACTOR = 2.0  # under loss the reaction takes seconds of wall time more: less flight per second


@pytest.mark.parametrize(
    ("vehicle", "loss"),
    [("quad", 0.0), ("plane", 0.0), ("quad", 0.2), ("plane", 0.2)],
    ids=["quad", "plane", "quad-loss20", "plane-loss20"],
)
def test_replan_goes_round_a_new_circle_across_the_current_leg_on_real_px4(tmp_path, vehicle, loss):
    """With the default configuration, a 40 m circle appears on the lane being flown, 380 m or more ahead:
    PX4 is held (AUTO.LOITER), replanned from there, resumes in AUTO.MISSION, keeps the margin from every
    zone, reaches the lane's end and finishes (landed, disarmed). With 20 % of the service's frames lost each way from the fence
    change until the outcome: the same, or the vehicle stays held with a CRITICAL."""
    margin = MARGIN_M[vehicle]
    factor = LOSS_SPEED_FACTOR if loss else SPEED_FACTOR
    sitl, service, plan = fly_planned_lane(tmp_path, vehicle, None, relay=bool(loss), speed_factor=factor)
    try:
        gcs, rec = sitl.gcs, Record()
        assert gcs is not None
        on_lane = lambda: rec.east_north[1] > 700 and rec.east_north[0] > (20 if vehicle == "quad" else 0)  # noqa: E731
        assert pump(gcs, rec, lambda: on_lane() and rec.alt_m > 20, 180 * SPEED_FACTOR / factor), (
            rec.east_north,
            rec.texts[-5:],
        )
        here = rec.east_north
        centre = (450.0, 750.0)
        fence = list(plan.fence) + [exclusion_circle(*centre, 40.0)]
        assert upload_fence(gcs, rec, fence)
        t_fence = time.monotonic()
        if sitl.relay is not None:
            sitl.relay.drop = loss

        def outcome() -> str | None:  # the service's log: under loss its STATUSTEXT may not reach the GCS
            for line in service.lines():
                for key in (  # a failure's line can name the item it was resuming at
                    "in-flight replan failed",
                    "a new fence zone lies on the route",
                    "resuming at item",
                ):
                    if key in line:
                        return line
            return None

        done = pump(gcs, rec, lambda: outcome() is not None, 150 if loss else 60)
        if sitl.relay is not None:
            sitl.relay.drop = 0.0
        pump(gcs, rec, lambda: False, 1.0)
        texts = [x for _, _, x in rec.texts if "geoplan" in x]
        line = outcome() or ""
        if loss and "in-flight replan failed" in line:  # failed under loss: held, never flying on
            print(f"real PX4 {vehicle} replan under {loss:.0%} loss failed, held: {line}")
            assert rec.modes[-1][1] == PX4_AUTO_LOITER, rec.modes[-4:]
            return
        assert done and "resuming at item" in line, (texts, service.lines()[-30:])
        assert loss or rec.said("replanned in flight", t_fence), f"no STATUSTEXT on a loss-free link: {texts}"
        resume = int(line.split("resuming at item ", 1)[1].split()[0])
        t_hold = next((t for t, m in rec.modes if t > t_fence and m == PX4_AUTO_LOITER), math.nan)
        t_resumed = next((t for t, s in rec.seqs if t > t_fence and s == resume), math.nan)
        flown = pump(gcs, rec, lambda: rec.disarmed_after_flight, 300 * SPEED_FACTOR / factor)
        clr = clearance(rec, fence)
        lane_end = lane_end_m(rec)
        dropped = sitl.relay.dropped if sitl.relay is not None else 0
        print(
            f"real PX4 {vehicle} replan ({loss:.0%} loss, {dropped} frames dropped): circle at {centre} r 40, the "
            f"vehicle at ({here[0]:.0f} E, {here[1]:.0f} N); "
            f"fence stored to AUTO.LOITER {t_hold - t_fence:.1f} s, to MISSION_CURRENT on the new item "
            f"{t_resumed - t_fence:.1f} s wall (x{factor:g}); items {[s for _, s in rec.seqs]}; closest "
            f"approach {clr.least_exclusion_m:.1f} m (margin {margin:g}): {clr.describe()}; lane end passed at "
            f"{lane_end:.1f} m; finished {flown}; {texts}; modes {[(round(t - t_fence, 1), mode_name(m)) for t, m in rec.modes]}"
        )
        assert clr.least_exclusion_m >= margin - 1.0, clr.describe()
        assert clr.outside_inclusion == 0
        assert lane_end < 30.0, "the vehicle never reached the lane's end"
        assert flown, "the mission did not finish (landed and disarmed)"
    finally:
        service.stop()
        stop(sitl)


def test_fence_changes_behind_and_round_the_vehicle_on_real_px4(tmp_path):
    """On the SIH quad: a circle beside the climb-out, already flown, changes the operator's plan but not the
    route ahead (no hold, no upload, a NOTICE); then a 60 m circle round the quad: nothing uploaded, a
    CRITICAL naming the zone; AUTO.MISSION throughout, MISSION_CURRENT in order."""
    sitl, service, plan = fly_planned_lane(tmp_path, "quad", "replan")
    try:
        gcs, rec = sitl.gcs, Record()
        assert gcs is not None
        assert pump(gcs, rec, lambda: rec.east_north[1] > 300 and rec.alt_m > 20, 180), rec.east_north
        uploads = service.count("uploaded and verified")
        behind = list(plan.fence) + [exclusion_circle(60.0, 100.0, 30.0)]  # 30 m beside the flown climb-out
        assert upload_fence(gcs, rec, behind)
        t1 = time.monotonic()
        kept = pump(gcs, rec, lambda: rec.said("geoplan", t1) is not None, 20)
        here = rec.east_north
        assert upload_fence(gcs, rec, behind + [exclusion_circle(here[0], here[1] + 30.0, 60.0)])
        t2 = time.monotonic()
        held = pump(gcs, rec, lambda: rec.said("geoplan", t2) is not None, 20)
        pump(gcs, rec, lambda: False, 2.0)
        texts = [(round(t - t1, 1), sev, x) for t, sev, x in rec.texts if "geoplan" in x and t >= t1]
        seqs = [s for _, s in rec.seqs]
        modes = [mode_name(m) for t, m in rec.modes if t >= t1]  # mode changes after the first fence change
        print(
            f"real PX4 quad, fence changes behind and round the vehicle: {texts}; MISSION_CURRENT {seqs}; modes {modes}"
        )
        assert kept and "new fence clear of route: mission kept" in texts[0][2], texts
        assert held and texts[1][1] == M.MAV_SEVERITY_CRITICAL and "VEHICLE" in texts[1][2], texts
        assert service.count("uploaded and verified") == uploads, "uploaded in flight"
        assert not modes and mode_name(rec.modes[-1][1]) == "AUTO.MISSION", modes
        assert seqs == sorted(seqs), f"the mission index went back: {seqs}"
    finally:
        service.stop()
        stop(sitl)


def test_held_by_the_operator_is_replanned_without_a_mode_change_on_real_px4(tmp_path):
    """The operator has put the SIH quad in AUTO.LOITER on the lane when a circle appears ahead: the mission
    is replanned from where it is, the mode stays AUTO.LOITER, the current item is set to the waypoint
    there; back in AUTO.MISSION it flies round the circle, keeps the margin and finishes."""
    sitl, service, plan = fly_planned_lane(tmp_path, "quad", "replan")
    try:
        gcs, rec = sitl.gcs, Record()
        assert gcs is not None
        assert pump(gcs, rec, lambda: rec.east_north[1] > 700 and rec.east_north[0] > 20, 180), rec.east_north
        main, sub = (PX4_AUTO_LOITER >> 16) & 0xFF, (PX4_AUTO_LOITER >> 24) & 0xFF
        sitl.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, wait=False)
        assert pump(gcs, rec, lambda: bool(rec.modes) and rec.modes[-1][1] == PX4_AUTO_LOITER, 10), rec.modes[
            -3:
        ]
        fence = list(plan.fence) + [exclusion_circle(450.0, 750.0, 40.0)]
        assert upload_fence(gcs, rec, fence)
        t_fence = time.monotonic()
        done = pump(gcs, rec, lambda: bool(service.count("replanned in flight from the held position")), 60)
        pump(gcs, rec, lambda: False, 2.0)
        modes_after = [mode_name(m) for t, m in rec.modes if t > t_fence]
        line = next((x for x in service.lines() if "replanned in flight from the held position" in x), "")
        assert done and line, service.lines()[-20:]
        resume = int(line.split("resuming at item ", 1)[1].split()[0])
        current = rec.seqs[-1][1]
        t_said = (rec.said("replanned in flight", t_fence) or math.nan) - t_fence
        assert not modes_after, f"the mode changed: {modes_after}"
        assert current == resume, f"MISSION_CURRENT {current}, the service set {resume}"
        main, sub = (PX4_AUTO_MISSION >> 16) & 0xFF, (PX4_AUTO_MISSION >> 24) & 0xFF
        sitl.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, wait=False)
        flown = pump(gcs, rec, lambda: rec.disarmed_after_flight, 300)
        clr = clearance(rec, fence)
        lane_end = lane_end_m(rec)
        print(
            f"real PX4 quad in AUTO.LOITER: replanned {t_said:.1f} s after the fence was stored (x{SPEED_FACTOR:g}),"
            f" mode kept, MISSION_CURRENT {current}; closest approach {clr.least_exclusion_m:.1f} m "
            f"(margin {MARGIN_M['quad']:g}): {clr.describe()}; lane end passed at {lane_end:.1f} m; finished {flown}"
        )
        assert clr.least_exclusion_m >= MARGIN_M["quad"] - 1.0, clr.describe()
        assert clr.outside_inclusion == 0
        assert lane_end < 30.0 and flown
    finally:
        service.stop()
        stop(sitl)


PX4_AUTO_RTL = (4 << 16) | (5 << 24)


@pytest.mark.parametrize("rtl_type", [0, 2], ids=["straight-rerouted", "mission-path"])
def test_rtl_on_the_lane_keeps_the_margin_on_real_px4(tmp_path, rtl_type):
    """The ground station switches the SIH quad to RTL (AUTO.RTL) half way along the lane, where PX4's
    straight return (RTL_TYPE 0) crosses the L-shaped zone: the service (`[inflight] return_route`, the
    default) holds it in AUTO.LOITER, plans the way home, uploads it verified and resumes in
    AUTO.MISSION. With RTL_TYPE 2 PX4 returns along the mission path by itself and the service leaves it
    alone (its pass warned of nothing). Either way the flown return keeps the margin and lands at home."""
    sitl, service, plan = fly_planned_lane(tmp_path, "quad", None, params={"RTL_TYPE": rtl_type})
    try:
        gcs, rec = sitl.gcs, Record()
        assert gcs is not None
        assert pump(gcs, rec, lambda: rec.east_north[1] > 700 and rec.east_north[0] > 480, 240), (
            rec.east_north
        )
        here, row, t_rtl = rec.east_north, len(rec.rows), time.monotonic()
        main, sub = (PX4_AUTO_RTL >> 16) & 0xFF, (PX4_AUTO_RTL >> 24) & 0xFF
        sitl.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub, wait=False)

        def decided() -> bool:
            return any(
                service.count(key)
                for key in ("RTL: the straight way home crossed", "RTL not rerouted", "left to the autopilot")
            )

        assert pump(gcs, rec, decided, 30), service.lines()[-20:]
        landed = pump(gcs, rec, lambda: rec.disarmed_after_flight, 300)
        modes = [(round(t - t_rtl, 1), mode_name(m)) for t, m in rec.modes if t >= t_rtl]
        clr = clearance(rec, list(plan.fence), row)
        home_m = math.hypot(*rec.east_north)
        length = rec.flown_m(row)
        print(
            f"real PX4 quad RTL_TYPE {rtl_type}, RTL at ({here[0]:.0f} E, {here[1]:.0f} N): modes after the "
            f"switch {modes[:4]} (wall s, x{SPEED_FACTOR:g}); closest approach on the way home "
            f"{clr.least_exclusion_m:.1f} m (margin {MARGIN_M['quad']:g}): {clr.describe()}; flown {length:.0f} m; "
            f"landed {landed} {home_m:.1f} m from home"
        )
        if rtl_type == 0:
            assert service.count("RTL: the straight way home crossed"), service.lines()[-20:]
            assert service.count("set RTL_TYPE=2: PX4 then returns"), "the pass did not name RTL_TYPE"
        else:
            assert service.count("left to the autopilot") and not service.count("RTL: the straight way")
            assert not service.count("flies straight across"), "warned of a straight return PX4 does not fly"
        assert clr.least_exclusion_m >= MARGIN_M["quad"] - 1.0, clr.describe()
        assert clr.outside_inclusion == 0
        assert landed and home_m < 15.0, (landed, rec.east_north)
    finally:
        service.stop()
        stop(sitl)
