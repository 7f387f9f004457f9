"""Bad files through `companion mission|fence upload` against the sim, and failed uploads over a link
that dies mid-transfer: no traceback, the vehicle's plan unchanged (or restored, verified), the
backup's path printed whenever a backup was made, never a lost or mixed mission."""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import plans_fixtures as pf
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.plans import load_plan
from companion.mavlink.connection import ConnectConfig
from companion.mavlink.mission import MissionType, TransferConfig
from companion.sim import MissionServerConfig, SimConfig
from companion.transfer.verified import UploadConfig, UploadStatus, upload_verified
from tests.bad_plans import DEMO, write_bad_files

REPO = Path(__file__).resolve().parents[1]

# One interpreter runs the CLI on every file (a process each would cost a second of CPU apiece);
# each file's exit status and stderr come back as one repr line.
_RUNNER = """
import contextlib, io, sys
from companion.cli.main import main
url, files = sys.argv[1], sys.argv[2:]
for spec in files:
    kind, path = spec.split("=", 1)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            rc = main([kind, "upload", "--connect", url, "--wait", "3", "--timeout", "0.3", path])
        except SystemExit as exc:
            rc = exc.code
    print(repr((path, rc, err.getvalue())), flush=True)
"""


async def _run_cli(url: str, specs: list[str], cwd: Path) -> tuple[int, list[tuple[str, int, str]], str]:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-c", _RUNNER, url, *specs,
        cwd=cwd, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
    )  # fmt: skip
    out, err = await asyncio.wait_for(proc.communicate(), timeout=300)
    rows = [eval(line) for line in out.decode().splitlines() if line.startswith("(")]  # noqa: S307
    return proc.returncode or 0, rows, err.decode()


async def test_bad_files_through_the_cli_leave_the_vehicle_unchanged(start_sim, tmp_path):
    sim = await start_sim(SimConfig(seed=3))
    demo = load_plan(DEMO)
    sim.set_plan(MissionType.MISSION, demo.mission)
    sim.set_plan(MissionType.FENCE, demo.fence)
    before_mission, before_fence = sim.mission, sim.fence
    assert len(before_mission) == 22
    files = write_bad_files(tmp_path)
    specs = [f"{kind}={path}" for _, kind, path in files]
    rc, rows, err = await _run_cli(f"udpout:127.0.0.1:{sim.address[1]}", specs, tmp_path)
    assert rc == 0, err[-2000:]
    assert "Traceback" not in err
    assert len(rows) == len(files) >= 60
    bad = [(Path(p).name, code, e[-200:]) for p, code, e in rows if code != 1 or "Traceback" in e or not e]
    assert not bad
    assert pf.same_items(sim.mission, before_mission)
    assert pf.same_items(sim.fence, before_fence)
    assert not (tmp_path / "geoplan-backups").exists()  # refused before anything was read or sent


async def test_a_cli_upload_that_fails_mid_transfer_restores_and_prints_the_backup(start_sim, tmp_path):
    sim = await start_sim(SimConfig(seed=4, missions=MissionServerConfig(rerequest_s=0.15, abandon_s=1.0)))
    old = pf.mission(sim.home, 22, alt_m=30.0)
    sim.set_plan(MissionType.MISSION, old)
    new = load_plan(DEMO)
    fired = []

    def on_item(msg):  # the link dies at item 2 of the new mission, for a while
        if (
            msg.get_type() == "MISSION_ITEM_INT"
            and msg.seq == 2
            and not fired
            and abs(msg.z - old[2].alt_m) > 1e-3
        ):
            fired.append(True)
            sim.faults.go_silent(4.0)

    sim.link.add_listener(on_item)
    rc, rows, err = await _run_cli(f"udpout:127.0.0.1:{sim.address[1]}", [f"mission={DEMO}"], tmp_path)
    assert rc == 0 and "Traceback" not in err, err[-2000:]
    [(_, code, text)] = rows
    assert fired and code == 1, text
    assert "Traceback" not in text
    backups = list((tmp_path / "geoplan-backups").glob("*.plan"))
    assert len(backups) == 1
    assert "restored" in text and str(backups[0].name) in text, text
    assert pf.same_items(sim.mission, old) or pf.same_items(sim.mission, new.mission, skip_home=True)
    assert pf.same_items(load_plan(backups[0]).mission, old, skip_home=True)


async def test_fifty_failed_uploads_lose_or_mix_no_mission(start_sim, connect_to, tmp_path):
    """The link goes silent at a different item of each upload: every one ends RESTORED, the vehicle
    holding exactly its old mission; none lost, none mixed."""
    sim = await start_sim(SimConfig(seed=5, missions=MissionServerConfig(rerequest_s=0.1, abandon_s=0.5)))
    old = pf.mission(sim.home, 22, alt_m=30.0)
    sim.set_plan(MissionType.MISSION, old)
    conn = await connect_to(sim, ConnectConfig(transfer=TransferConfig(timeout_s=0.15, retries=2)))
    new = pf.mission(sim.home, 22, alt_m=80.0)
    state = {"seq": 0, "armed": False}

    def on_item(msg):  # the first item the sim receives in a round is the new mission's
        if state["armed"] and msg.get_type() == "MISSION_ITEM_INT" and msg.seq == state["seq"]:
            state["armed"] = False
            sim.faults.go_silent(0.5)

    sim.link.add_listener(on_item)
    config = UploadConfig(attempts=1, restore_attempts=6, restore_backoff_s=0.3)
    outcomes = []
    for i in range(50):
        state.update(seq=1 + i % 20, armed=True)
        out = await upload_verified(
            conn.mission, new, backup_dir=tmp_path / "b", config=config, keep_backups=3
        )
        outcomes.append(out.status)
        assert out.backup_path is not None and out.backup_path.exists()
        assert pf.same_items(sim.mission, old), (i, out)
        sim.faults.speak()
    lost_or_mixed = sum(1 for s in outcomes if s is UploadStatus.FAILED)
    assert lost_or_mixed == 0
    assert outcomes.count(UploadStatus.RESTORED) == 50
    assert mavlink  # the dialect the sim speaks
