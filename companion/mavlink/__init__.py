"""MAVLink layer: asyncio link and one module per MAVLink micro-service.

- `link.Link`: the socket, parser and fan-out to waiting coroutines.
- `heartbeat`: our identity and the autopilot's (`Autopilot`, `Heartbeat`).
- `params`, `telemetry`, `mission`, `commands`: one micro-service each, each
  with a Result enum and an exception carrying it (`errors.LinkError` base).
- `items`: typed mission items; `command_ids`: the MAV_CMD ids in one place.
- `connection.connect(url)`: all of the above in one call.

Import the modules themselves (``from companion.mavlink.mission import ...``):
this package file imports nothing, so a module of it can be used alone.
"""
