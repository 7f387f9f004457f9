"""In flight on real ArduPilot SITL: the ground station's record, a fence upload mid-flight, the service.

The ground station is pymavlink on SERIAL0 (`companion.sitl.ground`); the
service is `companion run` on SERIAL1, started as a user would with a config
file. Everything the ground station hears while the vehicle flies goes into
a `Record`: the track, MISSION_CURRENT changes, modes and STATUSTEXTs, each
with its wall time, so a test can give the reaction time of the service.
"""

from __future__ import annotations

import math
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pymavlink import mavutil

from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import to_enu
from companion.geo.track import TrackClearance, track_clearance
from companion.mavlink.items import FENCE, MissionItem
from companion.sitl import survey
from companion.sitl.flight import ARMED, track_row
from companion.sitl.ground import GroundStation

M = mavutil.mavlink


@dataclass
class Record:
    """What the ground station heard: track rows (`flight.track_row`), (wall, seq), (wall, mode), texts."""

    rows: list[tuple[float, ...]] = field(default_factory=list)
    seqs: list[tuple[float, int]] = field(default_factory=list)
    modes: list[tuple[float, int]] = field(default_factory=list)
    texts: list[tuple[float, int, str]] = field(default_factory=list)
    where: list[tuple[float, float]] = field(default_factory=list)  # east, north when each text came
    armed: bool = False
    disarmed_after_flight: bool = False

    def take(self, msg, target_system: int) -> None:
        """Keep what `msg` says; HEARTBEATs only from the autopilot (not the companion's own)."""
        kind, now = msg.get_type(), time.monotonic()
        if kind == "MISSION_CURRENT" and (not self.seqs or self.seqs[-1][1] != msg.seq):
            self.seqs.append((now, int(msg.seq)))
        elif kind == "STATUSTEXT":
            self.texts.append((now, int(msg.severity), msg.text))
            self.where.append(self.east_north)
        elif kind == "GLOBAL_POSITION_INT":
            self.rows.append(track_row(msg))
        elif (
            kind == "HEARTBEAT"
            and msg.get_srcSystem() == target_system
            and msg.autopilot != M.MAV_AUTOPILOT_INVALID
        ):
            if not self.modes or self.modes[-1][1] != msg.custom_mode:
                self.modes.append((now, int(msg.custom_mode)))
            armed = bool(msg.base_mode & ARMED)
            if self.armed and not armed:
                self.disarmed_after_flight = True
            self.armed = armed

    @property
    def east_north(self) -> tuple[float, float]:
        """The last position, east/north metres from the survey's home."""
        if not self.rows:
            return (float("nan"), float("nan"))
        e, n, _ = to_enu([(self.rows[-1][1], self.rows[-1][2], survey.HOME.alt_m)], survey.HOME)[0]
        return float(e), float(n)

    @property
    def alt_m(self) -> float:
        return self.rows[-1][3] if self.rows else 0.0

    def said(self, text: str, after: float = 0.0) -> float | None:
        """Wall time of the first STATUSTEXT containing `text` after `after`."""
        return next((t for t, _, x in self.texts if text in x and t >= after), None)

    def track_enu(self, since_row: int = 0) -> np.ndarray:
        rows = np.array(self.rows[since_row:])
        airborne = rows[rows[:, 3] > 2.0]
        return np.asarray(
            to_enu(list(zip(airborne[:, 1], airborne[:, 2], airborne[:, 3] + survey.HOME.alt_m)), survey.HOME)
        )

    def flown_m(self, since_row: int = 0) -> float:
        """Horizontal distance flown (airborne) since `since_row`."""
        track = self.track_enu(since_row)
        return float(np.linalg.norm(np.diff(track[:, :2], axis=0), axis=1).sum()) if len(track) > 1 else 0.0


def pump(gcs: GroundStation, rec: Record, until, wall_s: float) -> bool:
    """Read the ground station into `rec` until `until()` or `wall_s` wall seconds."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        msg = gcs.recv(None, 0.2)
        if msg is not None:
            rec.take(msg, gcs.target_system)
        if until():
            return True
    return False


def upload_fence(gcs: GroundStation, rec: Record, items: list[MissionItem], wall_s: float = 15.0) -> bool:
    """The mission protocol for a fence, as a ground station runs it; other messages go to `rec`."""
    ts, tc = gcs.target_system, gcs.target_component
    gcs.mav.mission_count_send(ts, tc, len(items), FENCE)
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        msg = gcs.recv(None, 0.5)
        if msg is None:
            continue
        kind = msg.get_type()
        if kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST") and msg.mission_type == FENCE:
            gcs.mav.send(items[msg.seq].with_seq(msg.seq).to_msg(ts, tc))
        elif kind == "MISSION_ACK" and msg.mission_type == FENCE:
            return msg.type == M.MAV_MISSION_ACCEPTED
        else:
            rec.take(msg, ts)
    return False


def along_route_m(mission: list[MissionItem], here: tuple[float, float], centre, within_m: float) -> float:
    """Metres along the operator's route (its position items, home first) from the point nearest `here`
    to the first point within `within_m` of `centre` (shapely: a check independent of the service's)."""
    from shapely.geometry import LineString, Point

    pts = [(0.0, 0.0)] + [
        tuple(p[:2])
        for p in to_enu([(m.lat_deg, m.lon_deg, 0.0) for m in mission if m.is_position], survey.HOME)
    ]
    route = LineString(pts)
    start = route.project(Point(here))
    near = route.intersection(Point(centre).buffer(within_m, quad_segs=128))
    ahead = [route.project(Point(c)) for g in getattr(near, "geoms", [near]) for c in g.coords]
    return min(s for s in ahead if s >= start) - start


def clearance(rec: Record, fence: list[MissionItem], since_row: int = 0) -> TrackClearance:
    world = fence_to_world(fence, survey.HOME, None, 0.0)
    return track_clearance(world, rec.track_enu(since_row))


def lane_end_m(rec: Record, end: tuple[float, float] = (1000.0, 750.0)) -> float:
    """How close the track came to the lane's end (east, north from home): whether the vehicle got there."""
    return min(math.dist(p[:2], end) for p in rec.track_enu())


def set_speedup(gcs: GroundStation, factor: float, rec: Record | None = None, wall_s: float = 5.0) -> None:
    """SIM_SPEEDUP at run time, confirmed by its PARAM_VALUE (other messages go to `rec`): the service
    reacts in wall time, the vehicle flies in simulated time."""
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        gcs.mav.param_set_send(
            gcs.target_system, gcs.target_component, b"SIM_SPEEDUP", factor, M.MAV_PARAM_TYPE_REAL32
        )
        answer = time.monotonic() + 1.0
        while time.monotonic() < answer:
            msg = gcs.recv(None, 0.2)
            if msg is None:
                continue
            if msg.get_type() == "PARAM_VALUE" and msg.param_id == "SIM_SPEEDUP":
                if abs(msg.param_value - factor) < 1e-3:
                    return
            elif rec is not None:
                rec.take(msg, gcs.target_system)
    raise AssertionError(f"SIM_SPEEDUP {factor:g} not confirmed in {wall_s:g} s")


class ServiceProcess:
    """`companion run --config` in a subprocess; its log lines read by a thread."""

    def __init__(
        self,
        tmp_path: Path,
        url: str,
        margin_m: float,
        policy: str | None,
        connection: str = "",
        inflight: str = "",
    ) -> None:
        """`policy` None: no `[inflight]` policy, the default; `connection`: more `[connection]` lines
        (e.g. PX4's transfer_timeout_s); `inflight`: more `[inflight]` lines (e.g. return_route = false)."""
        config = tmp_path / "geoplan.toml"
        if policy is not None:
            inflight = f'policy = "{policy}"\n{inflight}'
        inflight = f"[inflight]\n{inflight}\n" if inflight else ""
        config.write_text(
            f'[connection]\nurl = "{url}"\n{connection}\n[planning]\nmargin_m = {margin_m}\n\n'
            f"[watch]\npoll_interval_s = 0.5\n\n{inflight}"
            f'[backup]\ndir = "{tmp_path / "backups"}"\n'
        )
        self.log: list[str] = []
        self._lines: queue.Queue[str] = queue.Queue()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "companion", "run", "--config", str(config)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        out = self.proc.stdout
        assert out is not None
        threading.Thread(target=lambda: [self._lines.put(x) for x in out], daemon=True).start()

    def lines(self) -> list[str]:
        while not self._lines.empty():
            self.log.append(self._lines.get())
        return self.log

    def count(self, text: str) -> int:
        return sum(text in x for x in self.lines())

    def wait_for(self, text: str, wall_s: float = 60.0) -> bool:
        deadline = time.monotonic() + wall_s
        while time.monotonic() < deadline:
            if self.count(text):
                return True
            time.sleep(0.2)
        return False

    def stop(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
