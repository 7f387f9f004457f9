"""Faults during the service's pass: the vehicle ends with the planned or the original mission, verified.

20 % loss each way, the link going silent in the middle of the upload, and
the vehicle refusing the upload (MAV_MISSION_NO_SPACE). In every case the
backup file exists and the vehicle's mission is one of the two, item by item.
"""

from __future__ import annotations

from service_fixtures import demo_plan, fast_config, free_udp_port

from companion.mavlink.items import MISSION
from companion.mavlink.mission import MissionType
from companion.service.service import PassStatus, plan_once
from companion.sim import Faults, SimConfig, SimVehicle
from companion.transfer.compare import plans_equal


async def start(tmp_path, faults: Faults | None = None):
    plan = demo_plan()
    sim = SimVehicle(SimConfig(profile="copter", home=plan.home, seed=7), faults)
    sim.set_param("FENCE_TYPE", 5)
    sim.set_plan(MissionType.FENCE, plan.fence)
    sim.set_plan(MissionType.MISSION, plan.mission)
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    return plan, sim, fast_config(f"udpout:127.0.0.1:{sim.address[1]}", tmp_path / "backups")


def holds(sim: SimVehicle, items) -> bool:
    return plans_equal(list(items), sim.mission, MissionType.MISSION, None) or (
        len(items) == len(sim.mission) and all(a.same_as(b) for a, b in zip(list(items)[1:], sim.mission[1:]))
    )


def check_ending(result, plan, sim) -> None:
    assert result.upload is not None and result.upload.backup_path.exists()
    planned = result.planned.mission.items
    if result.status is PassStatus.UPLOADED:
        assert holds(sim, planned)
    else:
        assert result.status is PassStatus.RESTORED, result.report.log
        assert holds(sim, plan.mission)


async def test_twenty_percent_loss_each_way(tmp_path):
    plan, sim, cfg = await start(tmp_path)
    try:
        sim.faults.drop_in = sim.faults.drop_out = 0.2
        result = await plan_once(cfg)
        sim.faults.clear()
        check_ending(result, plan, sim)
        assert result.status is PassStatus.UPLOADED, result.report.log
    finally:
        await sim.stop()


async def test_link_silent_mid_upload(tmp_path):
    plan, sim, cfg = await start(tmp_path)
    items_seen = 0
    original_on_item = sim.missions._on_item

    def on_item(msg, mission_type):  # go silent after the 6th item written
        nonlocal items_seen
        original_on_item(msg, mission_type)
        if mission_type == MISSION:
            items_seen += 1
            if items_seen == 6:
                sim.faults.go_silent(9.0)  # longer than the client's 8 s stall limit

    sim.missions._on_item = on_item
    try:
        result = await plan_once(cfg)
        check_ending(result, plan, sim)
        first_attempt_failed = result.upload.attempts > 1 or result.status is PassStatus.RESTORED
        assert first_attempt_failed, "the silence did not interrupt the upload"
    finally:
        await sim.stop()


async def test_vehicle_refuses_the_upload(tmp_path):
    plan, sim, cfg = await start(tmp_path)
    sim.missions.config.refuse_uploads = True
    try:
        result = await plan_once(cfg)
        assert result.status is PassStatus.RESTORED, result.report.log
        assert "no space" in result.upload.detail
        check_ending(result, plan, sim)
        assert result.status.exit_code == 3
    finally:
        await sim.stop()
