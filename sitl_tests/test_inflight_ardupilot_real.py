"""The default in-flight policy on real ArduCopter SITL: a fence uploaded mid-mission is not acted on in flight.

ArduCopter flies the service's planned survey in AUTO; the ground station
(pymavlink on SERIAL0) uploads a new fence with a circle across a lane still
to come. The service (`companion run` on SERIAL1, `[inflight] policy` left at
"defer") must upload nothing: the mission index goes on as before, and its
STATUSTEXT reaches the ground station. Skipped without the SITL binaries
(`GEOPLAN_ARDUPILOT_SITL`, default ../shared/ardupilot-sitl).
"""

from __future__ import annotations

import queue
import signal
import subprocess
import sys
import threading
import time
from functools import partial

import pytest
from ardupilot_fixtures import MARGIN_M, start_sitl, write_survey
from ardupilot_fixtures import companion as run_companion
from pymavlink import mavutil

from companion.files.plans import load_plan
from companion.mavlink.items import FENCE, MissionItem
from companion.sitl import survey
from companion.sitl.flight import arm
from companion.sitl.ground import GroundStation

pytestmark = pytest.mark.sitl
M = mavutil.mavlink


class Record:
    """Everything the ground station hears: MISSION_CURRENT seqs, STATUSTEXTs, position."""

    def __init__(self) -> None:
        self.seqs: list[int] = []
        self.texts: list[tuple[float, int, str]] = []
        self.north_m = 0.0
        self.alt_m = 0.0

    def take(self, msg) -> None:
        kind = msg.get_type()
        if kind == "MISSION_CURRENT" and (not self.seqs or self.seqs[-1] != msg.seq):
            self.seqs.append(int(msg.seq))
        elif kind == "STATUSTEXT":
            self.texts.append((time.monotonic(), int(msg.severity), msg.text))
        elif kind == "GLOBAL_POSITION_INT":
            self.north_m = (msg.lat / 1e7 - survey.HOME.lat_deg) * 111_320.0
            self.alt_m = msg.relative_alt / 1e3


def pump(gcs: GroundStation, rec: Record, until, wall_s: float) -> bool:
    deadline = time.monotonic() + wall_s
    while time.monotonic() < deadline:
        msg = gcs.recv(None, 0.2)
        if msg is not None:
            rec.take(msg)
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
            rec.take(msg)
    return False


def test_fence_change_in_auto_is_deferred_on_real_arducopter(tmp_path):
    sitl = start_sitl("copter")
    companion = partial(run_companion, cwd=tmp_path)
    proc = None
    lines: queue.Queue[str] = queue.Queue()
    log: list[str] = []
    t_start = time.monotonic()
    try:
        url = sitl.serial1
        source = write_survey(tmp_path, "copter")
        for kind in ("fence", "mission"):
            up = companion(kind, "upload", "--connect", url, str(source))
            assert up.returncode == 0, up.stdout + up.stderr
        config = tmp_path / "geoplan.toml"
        config.write_text(
            f'[connection]\nurl = "{url}"\n\n[planning]\nmargin_m = {MARGIN_M["copter"]}\n\n'
            f'[watch]\npoll_interval_s = 0.5\n\n[backup]\ndir = "{tmp_path / "backups"}"\n'
        )
        proc = subprocess.Popen(
            [sys.executable, "-m", "companion", "run", "--config", str(config)],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        assert proc.stdout is not None
        threading.Thread(target=lambda: [lines.put(x) for x in proc.stdout], daemon=True).start()

        def service_said(text: str) -> bool:
            while not lines.empty():
                log.append(lines.get())
            return any(text in x for x in log)

        deadline = time.monotonic() + 60
        while not service_said("uploaded and verified") and time.monotonic() < deadline:
            time.sleep(0.2)
        assert service_said("uploaded and verified"), "".join(log)

        gcs, rec = sitl.gcs, Record()
        sitl.request_streams(10.0)
        gcs.set_mode("AUTO")
        time.sleep(0.3)
        assert arm(sitl)
        sitl.command(M.MAV_CMD_MISSION_START, 0, 0)
        # on the second lane (north 450 m), airborne in AUTO
        assert pump(gcs, rec, lambda: rec.north_m > 400 and rec.alt_m > 30, 60), rec.seqs
        seqs_before = list(rec.seqs)

        plan = load_plan(source)
        lat, lon = survey._at(survey.HOME, 500.0, 750.0)  # on the third lane, still to be flown
        circle = MissionItem(
            0,
            M.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION,
            M.MAV_FRAME_GLOBAL,
            (40.0, 0, 0, 0),
            lat,
            lon,
            0.0,
            mission_type=FENCE,
        )
        t_upload = time.monotonic()
        assert upload_fence(gcs, rec, list(plan.fence) + [circle])
        t_fence = time.monotonic()
        said = pump(gcs, rec, lambda: any("in flight" in t and "geoplan" in t for _, _, t in rec.texts), 20)
        t_said = next((t for t, _, x in rec.texts if "geoplan" in x and "in flight" in x), float("nan"))
        pump(gcs, rec, lambda: False, 3.0)  # a few more polls, still flying
        service_said("")
        print(
            f"real ArduCopter defer: fence upload {t_fence - t_upload:.1f} s, fence stored to the "
            f"GCS seeing the STATUSTEXT {t_said - t_fence:.1f} s; MISSION_CURRENT {seqs_before} -> {rec.seqs}; "
            f"wall {time.monotonic() - t_start:.0f} s"
        )
        assert said, [x for _, _, x in rec.texts][-8:] + log[-5:]
        assert sum("uploaded and verified" in x for x in log) == 1, "uploaded in flight:\n" + "".join(log)
        assert any("replan deferred" in x or "while the vehicle flies" in x for x in log), "".join(log)
        assert rec.seqs == sorted(rec.seqs), f"the mission index went back: {rec.seqs}"
        assert rec.alt_m > 30, "the copter is still flying its mission"
    finally:
        if proc is not None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
        sitl.stop()
