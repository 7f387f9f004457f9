"""One call to be talking to an autopilot: open the link, heartbeat, find the autopilot, the services.

async with await connect("udpout:127.0.0.1:14550") as vehicle:
    roll = await vehicle.params.get("ROLL_LIMIT_DEG")
    fence = await vehicle.mission.download(MissionType.FENCE)
"""

from __future__ import annotations

from dataclasses import dataclass, field

from companion.mavlink.heartbeat import Autopilot, Heartbeat
from companion.mavlink.link import MAV_COMP_ID_ONBOARD_COMPUTER, Link
from companion.mavlink.mission import MissionClient, TransferConfig
from companion.mavlink.params import ParamConfig, Params
from companion.mavlink.signing import SigningConfig
from companion.mavlink.telemetry import Telemetry


@dataclass(frozen=True)
class ConnectConfig:
    """Who we are on the link and how long to wait; defaults are the companion's."""

    system_id: int = 1
    component_id: int = MAV_COMP_ID_ONBOARD_COMPUTER  # 191; MAV_COMP_ID_PATHPLANNER is 195
    signing: SigningConfig | None = None
    heartbeat_timeout_s: float = 10.0
    target_system: int | None = None  # None: the first autopilot heard
    transfer: TransferConfig = field(default_factory=TransferConfig)
    params: ParamConfig = field(default_factory=ParamConfig)


@dataclass
class Connection:
    """A link with an autopilot found on it, and its services."""

    link: Link
    heartbeat: Heartbeat
    autopilot: Autopilot
    params: Params
    telemetry: Telemetry
    mission: MissionClient

    async def close(self) -> None:
        self.telemetry.close()
        await self.heartbeat.stop()
        await self.link.close()

    async def __aenter__(self) -> Connection:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()


async def connect(url: str, config: ConnectConfig = ConnectConfig()) -> Connection:
    """Open `url`, start our heartbeat, wait for the autopilot's; raises ConnectError or HeartbeatError."""
    link = await Link.connect(
        url, system_id=config.system_id, component_id=config.component_id, signing=config.signing
    )
    heartbeat = Heartbeat(link, target_system=config.target_system)
    heartbeat.start()
    try:
        autopilot = await heartbeat.wait_autopilot(config.heartbeat_timeout_s)
    except BaseException:
        await heartbeat.stop()
        await link.close()
        raise
    return Connection(
        link,
        heartbeat,
        autopilot,
        Params(link, autopilot, config.params),
        Telemetry(link, autopilot),
        MissionClient(link, autopilot, config.transfer, alive=lambda: heartbeat.alive),
    )
