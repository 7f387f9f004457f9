
from service_fixtures import *  # noqa
from companion.sim import SimVehicle, SimConfig

async def test_smoke(ground_station_for):
    sim = SimVehicle(SimConfig(profile="copter"))
    await sim.start(f"udpin:127.0.0.1:{free_udp_port()}")
    try:
        gs = await ground_station_for(sim)
        plan = demo_plan()
        await gs.upload_fence(plan.fence)
        await gs.upload_mission(plan.mission)
        assert len(sim.fence) == len(plan.fence)
        assert len(sim.mission) == len(plan.mission), (len(sim.mission), len(plan.mission))
        got = await gs.download_mission()
        print(len(got), got[0], got[3])
    finally:
        await sim.stop()
