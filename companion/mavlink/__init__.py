"""MAVLink layer: asyncio link and one module per MAVLink micro-service.

- `link.Link`: the socket, parser and fan-out to waiting coroutines.
- `heartbeat`: our identity and the autopilot's (`Autopilot`, `Heartbeat`).
- `params`, `telemetry`, `mission`, `commands`: one micro-service each, each
  with a Result enum and an exception carrying it (`errors.LinkError` base).
- `connection.connect(url)`: all of the above in one call.
"""

from companion.mavlink.connection import ConnectConfig, Connection, connect
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import MissionItem
from companion.mavlink.mission import MissionError, MissionResult, MissionType, TransferConfig
from companion.mavlink.params import Param, ParamError, ParamResult
from companion.mavlink.signing import SigningConfig, key_from_text

__all__ = [
    "Autopilot", "ConnectConfig", "Connection", "Flavour", "LinkError", "MissionError", "MissionItem",
    "MissionResult", "MissionType", "Param", "ParamError", "ParamResult", "SigningConfig", "TransferConfig",
    "connect", "key_from_text",
]
