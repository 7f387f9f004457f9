"""The companion against real PX4 SITL (SIH quad X and airplane): verified, feasible uploads, a flown track that keeps the margin.

Skipped, with the reason, where the PX4 build is absent (`GEOPLAN_PX4_SITL`,
default ../shared/px4-sitl). The companion is on PX4's onboard link, the
ground station (pymavlink, HEARTBEAT as a GCS) on its normal link.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from functools import partial
from pathlib import Path

import pytest
from px4_fixtures import MARGIN_M, TRANSFER_TIMEOUT_S, VEHICLES, clearance_of, start_sitl, write_survey
from px4_fixtures import companion as run_companion
from pymavlink import mavutil

from companion.files.plans import load_plan, save_plan
from companion.sitl import survey
from companion.sitl.px4 import Px4Sitl
from companion.sitl.px4_flight import fly_mission
from companion.transfer.vehicle_form import for_vehicle

pytestmark = pytest.mark.sitl
M = mavutil.mavlink


def _jump_target_position(items):
    (jump,) = [it for it in items if it.command == M.MAV_CMD_DO_JUMP]
    target = items[int(jump.params[0])]
    return target.command, round(target.lat_deg, 6), round(target.lon_deg, 6)


@pytest.fixture(params=VEHICLES)
def sitl(request) -> Iterator[Px4Sitl]:
    instance = start_sitl(request.param)
    try:
        yield instance
    finally:
        instance.stop()


def test_integrator_commands_round_trip_on_real_px4(sitl, tmp_path):
    """params, mission/fence/rally upload, download and clear; .plan and .waypoints both ways; DO_JUMP kept."""
    url = sitl.onboard_url
    companion = partial(run_companion, cwd=tmp_path)
    names = ("NAV_ACC_RAD", "FW_AIRSPD_TRIM") if sitl.vehicle == "plane" else ("NAV_ACC_RAD", "MPC_XY_CRUISE")
    got = companion("params", "--connect", url, *names)
    assert got.returncode == 0, got.stderr
    assert got.stdout.split()[0] == "NAV_ACC_RAD"
    source = write_survey(tmp_path, sitl.vehicle)
    for kind in ("fence", "mission"):
        up = companion(kind, "upload", "--connect", url, str(source))
        assert up.returncode == 0, up.stdout + up.stderr
        assert "verified" in up.stderr
    plan = load_plan(source)
    for suffix in (".plan", ".waypoints"):
        down = tmp_path / f"down{suffix}"
        got = companion("mission", "download", "--connect", url, str(down))
        assert got.returncode == 0, got.stderr
        back = load_plan(down)
        assert len(back.mission) == len(plan.mission)  # home in front again, as plan files hold it
        assert [it.command for it in back.mission[1:]] == [it.command for it in plan.mission[1:]]
        assert _jump_target_position(back.mission) == _jump_target_position(plan.mission)
        again = companion("mission", "upload", "--connect", url, str(down))
        assert again.returncode == 0, again.stdout + again.stderr
    fence_down = tmp_path / "fence.plan"
    assert companion("fence", "download", "--connect", url, str(fence_down)).returncode == 0
    assert len(load_plan(fence_down).fence) == len(plan.fence)
    rally = tmp_path / "rally.plan"
    doc = json.loads(source.read_text())
    doc["rallyPoints"]["points"] = [[survey.HOME.lat_deg + 0.001, survey.HOME.lon_deg, 50.0]]
    rally.write_text(json.dumps(doc))
    up = companion("rally", "upload", "--connect", url, str(rally))
    assert up.returncode == 0, up.stdout + up.stderr
    for kind in ("rally", "mission", "fence"):
        assert companion(kind, "clear", "--connect", url).returncode == 0
    got = companion("mission", "download", "--connect", url, str(tmp_path / "empty.plan"))
    assert got.returncode == 0
    assert len(load_plan(tmp_path / "empty.plan").mission) <= 1  # home only


def test_px4_refusals_are_caught_and_explained(tmp_path):
    """A plane mission without a landing: ACCEPTED by PX4, refused by the companion (original restored);
    DO_SET_SERVO: refused before the first byte, naming the item."""
    sitl = start_sitl("plane")
    companion = partial(run_companion, cwd=tmp_path)
    try:
        url = sitl.onboard_url
        good = write_survey(tmp_path, "plane")
        assert companion("mission", "upload", "--connect", url, str(good)).returncode == 0
        no_landing = tmp_path / "no-landing.plan"
        save_plan(survey.survey_plan(survey.PLANE), no_landing)  # ends with RTL
        got = companion("mission", "upload", "--connect", url, str(no_landing))
        text = got.stdout + got.stderr
        assert got.returncode != 0, text
        assert "will not fly it" in text and "landing" in text, text
        held = tmp_path / "held.plan"
        assert companion("mission", "download", "--connect", url, str(held)).returncode == 0
        assert [it.command for it in load_plan(held).mission] == [
            it.command for it in load_plan(good).mission
        ]
        servo = tmp_path / "servo.plan"
        doc = json.loads(good.read_text())
        doc["mission"]["items"].insert(
            2,
            {
                "autoContinue": True,
                "command": int(M.MAV_CMD_DO_SET_SERVO),
                "doJumpId": 99,
                "frame": 2,
                "params": [9, 1500, 0, 0, 0, 0, 0],
                "type": "SimpleItem",
            },
        )
        servo.write_text(json.dumps(doc))
        got = companion("mission", "upload", "--connect", url, str(servo))
        assert got.returncode != 0
        assert "DO_SET_SERVO" in got.stderr and "UNSUPPORTED" in got.stderr, got.stderr
        assert "backed up" not in got.stderr
    finally:
        sitl.stop()


@pytest.mark.parametrize("vehicle", ["quad", "plane"])
@pytest.mark.parametrize("command", ["plan-once", "run"])
def test_planned_survey_is_uploaded_verified_feasible_and_flown_clear(command, vehicle, tmp_path):
    """The service plans the survey round the fence; the upload verifies and PX4 will fly it; plan-once's
    mission is flown: clear of every zone by the margin (>= margin - 1 m), inside the fence, completed;
    the service's STATUSTEXT reaches the ground station's link."""
    sitl = start_sitl(vehicle)
    companion = partial(run_companion, cwd=tmp_path)
    try:
        url = sitl.onboard_url
        source = write_survey(tmp_path, vehicle)
        for kind in ("fence", "mission"):
            up = companion(kind, "upload", "--connect", url, str(source))
            assert up.returncode == 0, up.stdout + up.stderr
        out = tmp_path / "planned.plan"
        margin = str(MARGIN_M[vehicle])
        if command == "plan-once":
            got = companion(
                "plan-once",
                "--connect",
                url,
                "--margin",
                margin,
                "--backup-dir",
                str(tmp_path / "b"),
                "--out",
                str(out),
            )
            assert got.returncode == 0, got.stdout + got.stderr
        else:
            got = run_service_one_pass(url, margin, tmp_path, out)
        text = got.stdout + got.stderr
        assert "uploaded and verified" in text, text
        assert "will not fly" not in text
        # The service's STATUSTEXT (sent on the onboard link) reaches the ground station's link.
        assert sitl.gcs is not None
        said = sitl.gcs.recv("STATUSTEXT", 5.0, where=lambda m: m.text.startswith("geoplan"))
        assert said is not None and said.get_srcComponent() == 191, "no geoplan STATUSTEXT on the GCS link"
        planned = load_plan(out)
        stored = for_vehicle(planned.mission, sitl_autopilot(vehicle))
        assert _jump_target_position(planned.mission) == _jump_target_position(load_plan(source).mission)
        if command == "run":
            return  # the same plan as plan-once's: flown once, there
        flight = fly_mission(sitl, last_seq=len(stored) - 1, lands=True, sim_budget_s=2500, wall_budget_s=300)
        assert flight.armed, flight.texts[-5:]
        clearance = clearance_of(flight)
        print(
            f"PX4 {vehicle} {command}: {clearance.describe()}; flown {flight.sim_s:.0f} s simulated in "
            f"{flight.wall_s:.0f} s; completed {flight.completed}"
        )
        assert flight.completed, flight.texts[-8:]
        assert clearance.outside_inclusion == 0
        assert clearance.least_exclusion_m >= MARGIN_M[vehicle] - 1.0, clearance.describe()
    finally:
        sitl.stop()


def sitl_autopilot(vehicle: str):
    from companion.mavlink.heartbeat import Autopilot

    return Autopilot(
        1, 1, M.MAV_AUTOPILOT_PX4, M.MAV_TYPE_FIXED_WING if vehicle == "plane" else M.MAV_TYPE_QUADROTOR
    )


def run_service_one_pass(url: str, margin: str, tmp_path: Path, out: Path) -> subprocess.CompletedProcess:
    """`companion run` until its first pass has uploaded, then SIGINT; then the mission as a .plan."""
    config = tmp_path / "geoplan.toml"
    config.write_text(
        f'[connection]\nurl = "{url}"\ntransfer_timeout_s = {TRANSFER_TIMEOUT_S}\n\n[planning]\nmargin_m = {margin}\n\n[backup]\ndir = "{tmp_path / "b"}"\n'
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "companion", "run", "--config", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 60
    lines: list[str] = []
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if any(word in line for word in ("uploaded and verified", "not planned", "failed", "restored")):
            break
    proc.send_signal(signal.SIGINT)
    try:
        rest, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        rest, _ = proc.communicate()
    down = run_companion("mission", "download", "--connect", url, str(out), cwd=tmp_path)
    assert down.returncode == 0, down.stderr
    return subprocess.CompletedProcess(proc.args, proc.returncode, "".join(lines) + (rest or ""), "")
