"""The companion against real ArduCopter and ArduPlane SITL: verified transfers and a flown track that keeps the margin.

Skipped, with the reason, where the SITL binaries are absent
(`GEOPLAN_ARDUPILOT_SITL`, default ../shared/ardupilot-sitl).
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterator
from functools import partial

import pytest
from ardupilot_fixtures import MARGIN_M, PROFILE, clearance_of, start_sitl, write_survey
from ardupilot_fixtures import companion as run_companion

from companion.files.plans import load_plan
from companion.sitl import survey
from companion.sitl.ardupilot import ArduPilotSitl
from companion.sitl.flight import fly_mission
from companion.transfer.stored_form import differences, rules_for

pytestmark = pytest.mark.sitl


@pytest.fixture(params=["copter", "plane"])
def vehicle_kind(request) -> str:
    return request.param


@pytest.fixture
def sitl(vehicle_kind) -> Iterator[ArduPilotSitl]:
    """A fresh real SITL instance of the vehicle (its own folder and ports), always stopped."""
    instance = start_sitl(vehicle_kind)
    try:
        yield instance
    finally:
        instance.stop()


def test_integrator_commands_round_trip_on_real_ardupilot(sitl, tmp_path):
    """params, mission/fence/rally upload, download and clear; .plan and .waypoints both ways."""
    url = sitl.serial1
    companion = partial(run_companion, cwd=tmp_path)
    got = companion(
        "params", "--connect", url, "FENCE_MARGIN", "WP_RADIUS" if sitl.vehicle == "plane" else "WPNAV_SPEED"
    )
    assert got.returncode == 0, got.stderr
    assert str(int(MARGIN_M[sitl.vehicle])) in got.stdout
    source = write_survey(tmp_path, sitl.vehicle)
    for kind in ("fence", "mission"):
        up = companion(kind, "upload", "--connect", url, str(source))
        assert up.returncode == 0, up.stdout + up.stderr
        assert "verified" in up.stdout + up.stderr
    plan = load_plan(source)
    for suffix in (".plan", ".waypoints"):
        down = tmp_path / f"down{suffix}"
        got = companion("mission", "download", "--connect", url, str(down))
        assert got.returncode == 0, got.stderr
        back = load_plan(down)
        assert len(back.mission) == len(plan.mission)
        assert [it.command for it in back.mission[1:]] == [it.command for it in plan.mission[1:]]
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
    for kind in ("rally", "mission"):
        assert companion(kind, "clear", "--connect", url).returncode == 0
    got = companion("mission", "download", "--connect", url, str(tmp_path / "empty.plan"))
    assert got.returncode == 0
    assert len(load_plan(tmp_path / "empty.plan").mission) <= 1  # home only


def test_a_real_difference_still_fails_the_verify(sitl):
    """The storage rules forgive normalisation, not a moved waypoint: checked on what SITL really stores."""
    from pymavlink import mavutil

    from companion.mavlink.heartbeat import Autopilot
    from companion.mavlink.items import MISSION

    items = survey.mission_items(PROFILE[sitl.vehicle])
    hb = sitl.gcs.heartbeat
    autopilot = Autopilot(sitl.gcs.target_system, sitl.gcs.target_component, hb.autopilot, hb.type)
    rules = rules_for(autopilot, MISSION)
    moved = list(items)
    k = next(i for i, it in enumerate(items) if it.command == mavutil.mavlink.MAV_CMD_NAV_WAYPOINT and i > 0)
    from dataclasses import replace

    moved[k] = replace(items[k], lat_deg=items[k].lat_deg + 5e-6)  # about 0.5 m north
    assert differences(items, items, rules) == []
    found = differences(items, moved, rules)
    assert found and f"item {k}" in found[0] and "latitude" in found[0]


@pytest.mark.parametrize("command", ["plan-once", "run"])
def test_planned_survey_is_uploaded_verified_and_flown_clear(command, vehicle_kind, tmp_path):
    """The service plans the survey round the fence, the upload verifies, the autopilot flies it clear."""
    sitl = start_sitl(vehicle_kind)
    companion = partial(run_companion, cwd=tmp_path)
    try:
        url = sitl.serial1
        source = write_survey(tmp_path, vehicle_kind)
        for kind in ("fence", "mission"):
            up = companion(kind, "upload", "--connect", url, str(source))
            assert up.returncode == 0, up.stdout + up.stderr
        out = tmp_path / "planned.plan"
        margin = str(MARGIN_M[vehicle_kind])
        if command == "plan-once":
            got = companion(
                "plan-once",
                "--connect",
                url,
                "--margin",
                margin,
                "--backup-dir",
                str(tmp_path / "backups"),
                "--out",
                str(out),
            )
            assert got.returncode == 0, got.stdout + got.stderr
        else:
            got = run_service_one_pass(url, margin, tmp_path, out)
        text = got.stdout + got.stderr
        assert "uploaded and verified" in text, text
        planned = load_plan(out)
        flight = fly_mission(
            sitl, last_seq=len(planned.mission) - 1, lands=True, sim_budget_s=3000, wall_budget_s=400
        )
        assert flight.armed, flight.texts[-5:]
        clearance = clearance_of(flight)
        print(
            f"{vehicle_kind} {command}: {clearance.describe()}; flown {flight.sim_s:.0f} s simulated in "
            f"{flight.wall_s:.0f} s"
        )
        assert flight.completed, flight.texts[-8:]
        assert clearance.outside_inclusion == 0
        assert clearance.least_exclusion_m >= MARGIN_M[vehicle_kind] - 1.0, clearance.describe()
    finally:
        sitl.stop()


def run_service_one_pass(url: str, margin: str, tmp_path, out):
    """`companion run` until its first pass has uploaded, then SIGINT: the service as it runs on a vehicle."""
    import signal
    import subprocess
    import sys

    config = tmp_path / "geoplan.toml"
    config.write_text(
        f'[connection]\nurl = "{url}"\n\n[planning]\nmargin_m = {margin}\n\n'
        f'[backup]\ndir = "{tmp_path / "backups"}"\n'
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "companion", "run", "--config", str(config)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.monotonic() + 120
    lines: list[str] = []
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line)
        if "uploaded and verified" in line or "not planned" in line or "failed" in line:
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
