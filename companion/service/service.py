"""The onboard service: read the vehicle, plan every leg around the fence, upload verified, watch, repeat.

One pass (`Service.one_pass`):

1. read parameters, home, fence and mission (`read_vehicle`);
2. plan (`plan_vehicle`, no I/O): fence -> FenceWorld, parameters -> R1/R2, every leg through
   `leg_planner.plan_leg`, `mission.plan_mission` splices the waypoints in (and, for a fixed wing, a
   lead point before every corner: `flyby`); bad input is refused here, before anything is sent;
3. just before uploading, the flight state is read again and the `[inflight]` policy may hold the
   upload back (`inflight.decide`: deferred until the vehicle is disarmed or landed, refused while
   armed, never while inside a zone);
4. back up, upload, read back, retry, restore (`upload.upload_verified`);
5. tell the ground station (STATUSTEXT) and the log (`report`).

Then `run` watches: MISSION_CURRENT's mission and fence ids where the autopilot sends them, a count
check (and a full download every `full_check_every` polls) where it does not; a mode change in the
autopilot's heartbeat wakes the RTL watch at once. A change is confirmed by downloading and comparing
contents, so the service's own upload (whose ids the vehicle also announces) never triggers a replan.
A fence change replans the operator's mission (the one the uploaded plan was made from), not the
planned one. A lost link is reconnected with backoff; no MAVLink, planning or file error ends `run`.
"""

from __future__ import annotations

import asyncio
import logging
import time
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from companion.errors import CompanionError
from companion.files.plans import Plan, save_plan
from companion.geo.fence_items import FenceError
from companion.geo.fence_world import FenceWorld, fence_to_world
from companion.geo.geodesy import GeoPoint
from companion.mavlink.connection import ConnectConfig, Connection, connect
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, HeartbeatError, HeartbeatResult
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionError, MissionResult, MissionType, TransferConfig
from companion.mavlink.mission_count import plan_count
from companion.mavlink.params import ParamConfig
from companion.mavlink.signing import SigningConfig
from companion.mavlink.telemetry import MissionCurrent
from companion.planning import return_home
from companion.planning.corner_cut import corner_buffer_m, with_turn_acceptance
from companion.planning.leg_planner import LegPlanner, vehicle_limits
from companion.planning.limits import LimitsError, VehicleKind, VehicleLimits
from companion.planning.mission import MissionPlanError, PlannedMission, plan_mission
from companion.service import inflight, own_uploads, replan, report, return_watch, zone_ahead
from companion.service.config import ServiceConfig
from companion.service.flight_state import FLIGHT_STREAMS_HZ, read_flight_state
from companion.service.inflight import Verdict
from companion.service.snapshot import Snapshot, read_vehicle
from companion.transfer.compare import plans_equal
from companion.transfer.vehicle_form import for_vehicle, takeoff_without_course
from companion.transfer.verified import UploadOutcome, UploadStatus, upload_verified

log = logging.getLogger("geoplan.service")


class PassStatus(Enum):
    UPLOADED = "uploaded"  # planned mission on the vehicle, verified
    UNCHANGED = "unchanged"  # every leg already clear: nothing to upload
    DRY_RUN = "dry_run"  # planned and written, not uploaded
    REFUSED = "refused"  # bad fence, mission or limits, or an unreachable leg: nothing uploaded
    RESTORED = "restored"  # upload not verified, original back and verified
    FAILED = "failed"  # neither verified: the vehicle's mission is unknown
    LINK_ERROR = "link_error"  # the vehicle could not be read: nothing uploaded
    DEFERRED = "deferred"  # in flight (inflight.policy "defer"): nothing uploaded, replanned once landed

    @property
    def exit_code(self) -> int:
        return {
            PassStatus.UPLOADED: 0,
            PassStatus.UNCHANGED: 0,
            PassStatus.DRY_RUN: 0,
            PassStatus.REFUSED: 2,
            PassStatus.RESTORED: 3,
            PassStatus.FAILED: 4,
            PassStatus.LINK_ERROR: 1,
            PassStatus.DEFERRED: 5,
        }[self]


@dataclass(frozen=True)
class Planned:
    """The result of planning one snapshot."""

    world: FenceWorld
    limits: VehicleLimits
    mission: PlannedMission
    summary: report.PlanSummary
    plan_s: float
    returns: return_home.ReturnCheck | None = (
        None  # where the autopilot's own straight return would cross a zone
    )

    def items_for(self, autopilot: Autopilot) -> list[MissionItem]:
        """The items to upload in the vehicle's numbering (PX4: without the home item mission.py works
        with, DO_JUMP targets one lower, `vehicle_form.for_vehicle`)."""
        return for_vehicle(self.mission.items, autopilot)


class PlanRefused(CompanionError):
    """Planning refused the input; the message is the reason for the operator."""


@dataclass(frozen=True)
class PassResult:
    status: PassStatus
    report: report.Report
    planned: Planned | None = None
    upload: UploadOutcome | None = None
    plan_path: Path | None = None  # the planned mission written as a .plan (dry run, demo)
    timings_s: dict[str, float] = field(default_factory=dict)  # read, plan, upload, total (connect excluded)

    @property
    def ok(self) -> bool:
        return self.status.exit_code == 0


# ---------------------------------------------------------------- planning (no I/O)


def plan_vehicle(snap: Snapshot, config: ServiceConfig, source: list[MissionItem] | None = None) -> Planned:
    """Plan `source` (default: the snapshot's mission) around the snapshot's fence; raises PlanRefused."""
    t0 = time.perf_counter()
    mission = source if source is not None else snap.mission_with_home
    try:
        world = fence_to_world(
            snap.fence,
            snap.home,
            snap.params,
            config.planning.margin_m,
            circle_sagitta_m=config.planning.circle_sagitta_m,
        )
        limits = vehicle_limits(snap.autopilot, snap.params, config.limits)
        # Every autopilot rounds its corners inside the waypoints: the path keeps that much more
        # clearance (companion/planning/corner_cut.py, fitted to flights on the real autopilots).
        cut = corner_buffer_m(limits.kind, snap.params, limits.speed_ms)
        leg_planner = LegPlanner(world, limits.r1_m, limits.r2_m, config.planning.method, cut)
        home_return = return_home.return_settings(limits.kind, snap.params)
        planned = plan_mission(mission, snap.home, leg_planner, home_return.z_from)
        if limits.kind is VehicleKind.ARDUPLANE:
            # ArduPlane honours a waypoint's acceptance radius: the planned corners are turned late
            # rather than early, outwards, away from the zone they go round (corner_cut.py).
            planned = with_turn_acceptance(planned, snap.home, limits.tightest_turn_m)
    except FenceError as exc:
        raise PlanRefused(f"fence: {exc}") from exc
    except LimitsError as exc:
        raise PlanRefused(f"limits: {exc}") from exc
    except MissionPlanError as exc:
        raise PlanRefused(str(exc)) from exc
    summary = report.summarize(planned, world)
    rally_xy, to_home = return_home.rally_enu(snap.rally, snap.home), return_home.includes_home(snap.params)
    returns = return_home.check_returns(world, planned.legs, home_return, rally_xy, to_home)
    return Planned(world, limits, planned, summary, time.perf_counter() - t0, returns)


def planned_plan(snap: Snapshot, planned: Planned) -> Plan:
    """The planned mission with the fence as a QGC .plan document."""
    return Plan(
        home=snap.home,
        mission=planned.mission.items,
        fence=[it.with_seq(i) for i, it in enumerate(snap.fence)],
        firmware_type=snap.autopilot.autopilot,
        vehicle_type=snap.autopilot.vehicle_type,
    )


# ---------------------------------------------------------------- reading the vehicle


def connect_config(config: ServiceConfig) -> ConnectConfig:
    c = config.connection
    key = config.signing_key()
    return ConnectConfig(
        system_id=c.system_id,
        component_id=c.component_id,
        signing=SigningConfig(key) if key is not None else None,
        heartbeat_timeout_s=c.heartbeat_timeout_s,
        target_system=c.target_system or None,
        transfer=TransferConfig(
            timeout_s=c.transfer_timeout_s, retries=c.transfer_retries, patience_s=c.transfer_patience_s
        ),
        params=ParamConfig(timeout_s=c.param_timeout_s),
    )


# ---------------------------------------------------------------- the service


@dataclass
class _Memory:
    """What the service knows across passes and reconnections."""

    ours: list[MissionItem] | None = None  # the mission we last uploaded and verified
    source: list[MissionItem] | None = None  # the operator's mission `ours` was planned from
    seen_mission: list[MissionItem] | None = None  # the mission as last read
    seen_fence: list[MissionItem] | None = None
    mission_id: int = 0  # ids as last confirmed (0: none)
    fence_id: int = 0
    counts: tuple[int, int] | None = None  # (mission, fence) counts as last read
    polls: int = 0
    deferred: str | None = None  # why a replan waits for the vehicle to land or disarm
    seq_map: dict[int, int] | None = None  # operator's seq -> seq in `ours` (in-flight replan)
    new_fence: list[MissionItem] | None = None  # a changed fence as the watch downloaded it
    new_fence_id: int = 0
    home: GeoPoint | None = None  # home and parameters as last read
    params: dict[str, float] | None = None
    unanswered: int = 0  # watch polls in a row without a MISSION_COUNT
    uploads: list[tuple[list[MissionItem], list[MissionItem]]] = field(default_factory=list)  # own_uploads
    zone_watch: zone_ahead.ZoneWatch | None = None  # a route left as it was in flight: zones ahead told
    rally: list[MissionItem] = field(default_factory=list)  # rally points as last read
    mode: str | None = None  # the flight mode at the last watch poll (return_watch: RTL entered)


UNANSWERED_POLLS = 5  # then the link is taken as broken and reconnected
WATCH_AHEAD_POLL_S = 1.0  # the watch's poll while a zone may lie ahead on a route left as it was


class Service:
    """The daemon: `run()` forever, or `one_pass(conn)` once."""

    def __init__(self, config: ServiceConfig, *, connect_fn=connect) -> None:
        self.config = config
        self._connect = connect_fn
        self.memory = _Memory()
        self.passes: list[PassResult] = report.Recent()  # the last passes' results, in order
        self.connection: Connection | None = None

    # ---- one pass ----

    async def one_pass(
        self, conn: Connection, *, dry_run: bool = False, out_plan: str | Path | None = None, why: str = ""
    ) -> PassResult:
        """Read, plan, upload verified, report. Never raises for MAVLink, planning or file errors."""
        t0 = time.perf_counter()
        timings: dict[str, float] = {}
        try:
            snap = await read_vehicle(conn)
            log.info("flight state: %s", (await read_flight_state(conn)).describe())
        except LinkError as exc:
            return self._finish(
                conn, PassResult(PassStatus.LINK_ERROR, report.link_error(f"reading the vehicle: {exc}"))
            )
        timings["read"] = time.perf_counter() - t0
        mem = self.memory
        ours = (mine := own_uploads.source_of(mem, snap.mission, snap.autopilot)) is not None
        if not ours and not await own_uploads.confirmed(conn, mem.seen_mission, snap):
            why_not = report.link_error(own_uploads.UNCONFIRMED)  # one bad read replaces nothing
            return self._finish(conn, PassResult(PassStatus.LINK_ERROR, why_not))
        source = mine if mine is not None else snap.mission_with_home
        mem.seen_mission, mem.seen_fence = list(snap.mission), list(snap.fence)
        mem.mission_id, mem.fence_id = snap.mission_id, snap.fence_id
        mem.home, mem.params, mem.rally = snap.home, snap.params, list(snap.rally)
        mem.counts = (len(snap.mission), len(snap.fence))
        log.info(
            "vehicle: %s %s, %d parameters, home %.7f %.7f %.1f m, fence %d items, mission %d items%s",
            snap.autopilot.flavour.value,
            snap.autopilot.vehicle_name,
            len(snap.params),
            snap.home.lat_deg,
            snap.home.lon_deg,
            snap.home.alt_m,
            len(snap.fence),
            len(snap.mission),
            " (our own upload: replanning the operator's mission)" if ours else "",
        )
        try:
            # In a worker thread: the link keeps reading (a serial or TCP buffer must not fill
            # while the planner runs) and the service stays responsive to signals.
            planned = await asyncio.to_thread(plan_vehicle, snap, self.config, source)
        except PlanRefused as exc:  # an armed vehicle inside a zone is told so first
            held = await self._inflight_gate(conn, snap, None, why or self.memory.deferred or "", timings)
            return held or self._finish(
                conn, PassResult(PassStatus.REFUSED, report.refused(str(exc)), timings_s=timings)
            )
        except Exception as exc:  # a planner bug must not take the service down; nothing is uploaded
            log.exception("planner failed")
            return self._finish(
                conn,
                PassResult(
                    PassStatus.REFUSED,
                    report.refused(f"planner error: {type(exc).__name__}: {exc}"),
                    timings_s=timings,
                ),
            )
        timings["plan"] = planned.plan_s
        if hint := takeoff_without_course(source, snap.autopilot, snap.home):
            log.warning("%s", hint)  # planned and uploaded all the same: the operator decides
            conn.telemetry.send_statustext(
                f"{report.PREFIX}plane takeoff at home: no climb course", report.WARNING
            )
        log.info(
            "limits: %s; clearance %.1f m; %d fence zones",
            planned.limits.describe(),
            planned.world.clearance_m,
            len(planned.world.zones),
        )
        if (warn := report.returns(planned.returns)) is not None:
            log.warning("%s", warn.log)  # planned and uploaded all the same: the mission's own RTL is planned
            conn.telemetry.send_statustext(warn.text, warn.severity)
        plan_path = None
        if out_plan is not None:
            plan_path = Path(out_plan)
            try:
                plan_path.parent.mkdir(parents=True, exist_ok=True)
                save_plan(planned_plan(snap, planned), plan_path)
                log.info("planned mission written to %s", plan_path)
            except OSError as exc:
                log.error("cannot write %s: %s", plan_path, exc)
        if dry_run:
            timings["total"] = time.perf_counter() - t0
            return self._finish(
                conn,
                PassResult(
                    PassStatus.DRY_RUN,
                    report.planned(planned.summary, uploaded=False),
                    planned,
                    plan_path=plan_path,
                    timings_s=timings,
                ),
            )
        items = planned.items_for(snap.autopilot)
        if (
            planned.summary.inserted == 0
            and ours is False
            and plans_equal(items, snap.mission, MissionType.MISSION, snap.autopilot)
        ):
            mem.ours, mem.source = None, None
            timings["total"] = time.perf_counter() - t0
            return self._finish(
                conn,
                PassResult(
                    PassStatus.UNCHANGED,
                    report.unchanged(planned.summary),
                    planned,
                    plan_path=plan_path,
                    timings_s=timings,
                ),
            )
        if ours and plans_equal(items, snap.mission, MissionType.MISSION, snap.autopilot):
            timings["total"] = time.perf_counter() - t0
            return self._finish(
                conn,
                PassResult(
                    PassStatus.UPLOADED,
                    report.planned(planned.summary),
                    planned,
                    plan_path=plan_path,
                    timings_s=timings,
                ),
            )
        held = await self._inflight_gate(conn, snap, planned, why or self.memory.deferred or "", timings)
        if held is not None:
            return held
        t1 = time.perf_counter()
        own_uploads.remember(mem, items, source)
        try:
            outcome = await upload_verified(
                conn.mission,
                items,
                backup_dir=self.config.backup.dir,
                original=snap.mission,
                home=snap.home,
                fence=snap.fence,
                config=self.config.upload,
                keep_backups=self.config.backup.keep,
            )
        except (LinkError, OSError) as exc:  # the backup could not be made: nothing was sent
            return self._finish(
                conn,
                PassResult(
                    PassStatus.LINK_ERROR,
                    report.link_error(f"backup before upload: {exc}"),
                    planned,
                    timings_s=timings,
                ),
            )
        timings["upload"] = time.perf_counter() - t1
        timings["total"] = time.perf_counter() - t0
        stored = list(outcome.stored)
        if outcome.status is UploadStatus.UPLOADED:
            mem.ours, mem.source, mem.seq_map = items, source, planned.mission.seq_map
            status, rep = PassStatus.UPLOADED, report.planned(planned.summary)
        elif outcome.status is UploadStatus.RESTORED:
            status, rep = PassStatus.RESTORED, report.restored(outcome.detail, outcome.backup_path)
        else:
            status, rep = PassStatus.FAILED, report.upload_failed(outcome.detail, outcome.backup_path)
        if stored:
            mem.seen_mission = stored
        mem.mission_id = outcome.mission_id
        mem.counts = (len(stored) if stored else len(items), len(snap.fence))
        return self._finish(conn, PassResult(status, rep, planned, outcome, plan_path, timings))

    async def _inflight_gate(
        self, conn: Connection, snap: Snapshot, planned: Planned | None, why: str, timings: dict[str, float]
    ) -> PassResult | None:
        """Re-read the flight state just before uploading: a result (nothing uploaded) when the `[inflight]`
        policy holds the upload back (`inflight`); without a plan only for an armed vehicle in a zone."""
        try:
            state = await read_flight_state(conn)
        except LinkError as exc:
            return self._finish(
                conn, PassResult(PassStatus.LINK_ERROR, report.link_error(f"flight state: {exc}"), planned)
            )
        world = (
            planned.world if planned else inflight.world_of(snap.fence, snap.home, snap.params, self.config)
        )
        d = inflight.decide(state, self.config.inflight.policy, world, snap.home, why, planned is None)
        if d.verdict is Verdict.DEFER:
            self.memory.deferred = why or "mission or fence changed"
        if d.report is None:
            return None
        timings["total"] = sum(timings.values())
        status = PassStatus.DEFERRED if d.verdict is Verdict.DEFER else PassStatus.REFUSED
        return self._finish(conn, PassResult(status, d.report, planned, timings_s=timings))

    def _finish(self, conn: Connection, result: PassResult) -> PassResult:
        rep = result.report
        level = {report.INFO: logging.INFO, report.NOTICE: logging.INFO, report.WARNING: logging.WARNING}.get(
            rep.severity, logging.ERROR
        )
        timing = ""
        if "total" in result.timings_s:
            timing = " [" + ", ".join(f"{k} {v * 1e3:.0f} ms" for k, v in result.timings_s.items()) + "]"
        log.log(level, "%s%s", rep.log, timing)
        if result.status not in (PassStatus.DEFERRED, PassStatus.LINK_ERROR):
            self.memory.deferred = None  # the change is dealt with (or refused): nothing waits
        try:
            conn.telemetry.send_statustext(rep.text, rep.severity)
        except Exception as exc:  # reporting must not fail the pass
            log.warning("could not send STATUSTEXT: %s", exc)
        self.passes.append(result)
        return result

    # ---- watching ----

    async def changed(self, conn: Connection) -> str | None:
        """Why a replan is needed (a new mission or fence from the ground station), or None.

        The ids or counts only say that something may have changed; the
        contents are downloaded and compared before a replan is called for,
        so the vehicle announcing our own upload is not a change.
        """
        mem = self.memory
        mem.polls += 1
        suspect_mission = suspect_fence = False
        current: MissionCurrent | None = None
        if self.config.watch.use_plan_ids:
            try:
                current = await conn.telemetry.mission_current(timeout_s=3.0, fresh=True)
            except LinkError:
                current = None
        if current is not None and (current.mission_id or current.fence_id):
            suspect_mission = current.mission_id != mem.mission_id
            suspect_fence = current.fence_id != mem.fence_id
        else:
            counts = (await plan_count(conn, MissionType.MISSION), await plan_count(conn, MissionType.FENCE))
            if None in counts:  # lost on a lossy link: ask again next poll; a dead link ends by its heartbeat
                mem.unanswered += 1
                if mem.unanswered >= UNANSWERED_POLLS:
                    raise MissionError(MissionResult.TIMEOUT, f"no MISSION_COUNT in {mem.unanswered} polls")
                return None
            mem.unanswered = 0
            full = mem.polls % self.config.watch.full_check_every == 0
            suspect_mission = full or counts[0] != (mem.counts or (None, None))[0]
            suspect_fence = full or counts[1] != (mem.counts or (None, None))[1]
        reasons = []
        if suspect_fence:
            got = await conn.mission.download_with_id(MissionType.FENCE)
            if mem.seen_fence is None or not plans_equal(mem.seen_fence, got.items, MissionType.FENCE):
                reasons.append("new fence")
                mem.new_fence, mem.new_fence_id = list(got.items), got.opaque_id
            mem.fence_id = mem.fence_id if reasons else got.opaque_id  # a new fence's: the pass that reads it
        if suspect_mission:
            got = await conn.mission.download_with_id(MissionType.MISSION)
            if mem.seen_mission is None or not plans_equal(
                mem.seen_mission, got.items, MissionType.MISSION, conn.autopilot
            ):
                reasons.append("new mission")
            else:
                mem.mission_id = got.opaque_id  # the vehicle announcing what we know (e.g. our upload)
        if mem.counts is not None and not reasons:
            mem.counts = (len(mem.seen_mission or []), len(mem.seen_fence or []))
        return " and ".join(reasons) or None

    async def _session(self, conn: Connection, stop: asyncio.Event) -> None:
        for refused in await conn.telemetry.stream(FLIGHT_STREAMS_HZ):
            log.info("%s: the autopilot keeps its own rate; geoplan requests it when needed", refused)
        if self.memory.seen_fence is None:
            self._watch_ahead_after(await self.one_pass(conn))
        else:  # reconnected: what changed meanwhile is dealt with as a change seen while watching
            await self._replan(conn, await self.changed(conn) or "")
        while not stop.is_set():
            poll = self.config.watch.poll_interval_s
            if self.memory.zone_watch is not None:
                poll = min(poll, WATCH_AHEAD_POLL_S)
            woke = await return_watch.wake(stop, conn.heartbeat, poll)
            if woke == "stop":
                return
            if woke == "mode" and self.config.inflight.return_route:  # RTL entered? the rest can wait
                await self._watch_return(conn)
                continue
            if conn.heartbeat.lost.is_set():
                raise HeartbeatError(HeartbeatResult.NO_AUTOPILOT, "autopilot heartbeat lost")
            why = await self.changed(conn)
            if why:
                log.info("%s from the ground station: replanning", why)
                await self._replan(conn, why)
            elif self.memory.deferred is not None:
                state = await read_flight_state(conn)
                if not inflight.holds(state, self.config.inflight.policy):
                    log.info(inflight.resumed(state))
                    await self.one_pass(conn, why=self.memory.deferred)
            if self.memory.zone_watch is not None:
                await self._warn_ahead(conn)
            await self._watch_return(conn)

    async def _watch_return(self, conn: Connection) -> None:  # an RTL entered: rerouted or given back
        if self.config.inflight.return_route and (done := await return_watch.watch(conn, self)):
            self._finish(conn, PassResult(PassStatus(done[0]), done[1]))

    async def _replan(self, conn: Connection, why: str) -> None:
        """The in-flight reaction where it applies (`replan.react`), else a pass; then, where the route
        was left as it was, the zone it heads into is told (`zone_ahead`)."""
        if why and (done := await replan.react(conn, self, why, plan_vehicle)):
            result = self._finish(conn, PassResult(PassStatus(done[0]), done[1], done[2]))
        else:
            result = await self.one_pass(conn, why=why)
        self._watch_ahead_after(result)
        if self.memory.zone_watch is not None:
            await self._warn_ahead(conn)

    def _watch_ahead_after(self, result: PassResult) -> None:
        """Watch the route ahead after a change that left it as it was (`zone_ahead.watch_for`)."""
        mem = self.memory
        done = result.status in (PassStatus.UPLOADED, PassStatus.UNCHANGED, PassStatus.DRY_RUN)
        mem.zone_watch = None if done else zone_ahead.watch_for(result.report, mem, self.config)

    async def _warn_ahead(self, conn: Connection) -> None:
        mem = self.memory
        if mem.zone_watch is not None and mem.seen_mission is not None and mem.home is not None:
            mem.zone_watch = await zone_ahead.warn(conn, mem.zone_watch, mem.seen_mission, mem.home)

    async def run(self, stop: asyncio.Event | None = None) -> None:
        """Connect, plan, watch and replan until `stop` is set; reconnect with backoff on any link error."""
        stop = stop or asyncio.Event()
        w = self.config.watch
        backoff = w.backoff_initial_s
        url = self.config.connection.url
        while not stop.is_set():
            conn = None
            try:
                conn = await self._connect(url, connect_config(self.config))
                self.connection = conn
                log.info(
                    "connected on %s to %s %s (system %d)",
                    url,
                    conn.autopilot.flavour.value,
                    conn.autopilot.vehicle_name,
                    conn.autopilot.system_id,
                )
                backoff = w.backoff_initial_s
                await self._session(conn, stop)
            except asyncio.CancelledError:
                raise
            except (LinkError, OSError) as exc:
                log.warning("link to the autopilot on %s: %s; retrying in %.0f s", url, exc, backoff)
            except Exception:  # never exit on an unexpected error: log it and start over
                log.exception("unexpected error; retrying in %.0f s", backoff)
            finally:
                self.connection = None
                if conn is not None:
                    try:
                        await conn.close()
                    except Exception:
                        pass
            if stop.is_set():
                break
            try:
                await asyncio.wait_for(stop.wait(), backoff)
            except TimeoutError:
                pass
            backoff = min(backoff * 2, w.backoff_max_s)


async def plan_once(
    config: ServiceConfig, *, dry_run: bool = False, out_plan: str | Path | None = None, connect_fn=connect
) -> PassResult:
    """Connect, one pass, disconnect (`companion plan-once`)."""
    service = Service(config, connect_fn=connect_fn)
    conn = await connect_fn(config.connection.url, connect_config(config))
    try:
        return await service.one_pass(conn, dry_run=dry_run, out_plan=out_plan)
    finally:
        await conn.close()
