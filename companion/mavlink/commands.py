"""The command protocol: COMMAND_LONG answered by COMMAND_ACK, resent on timeout."""

from __future__ import annotations

from enum import Enum

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink.errors import LinkError
from companion.mavlink.link import Link, from_system


class CommandResult(Enum):
    ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = mavlink.MAV_RESULT_DENIED
    UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
    FAILED = mavlink.MAV_RESULT_FAILED
    IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
    CANCELLED = 6  # MAV_RESULT_CANCELLED (not in this dialect version)
    TIMEOUT = -1


class CommandError(LinkError):
    """A command refused by the vehicle, or never acknowledged."""


async def command_long(
    link: Link,
    target: tuple[int, int],
    command: int,
    params: tuple[float, ...] = (),
    *,
    timeout_s: float = 1.5,
    retries: int = 3,
) -> None:
    """Send COMMAND_LONG until acknowledged; raises CommandError unless ACCEPTED."""
    p = (tuple(float(x) for x in params) + (0.0,) * 7)[:7]
    is_ours = from_system(*target)
    with link.subscribe("COMMAND_ACK", predicate=lambda m: is_ours(m) and m.command == command) as sub:
        for attempt in range(retries + 1):
            link.send(link.mav.command_long_encode(target[0], target[1], command, min(attempt, 255), *p))
            try:
                while True:
                    ack = await sub.get(timeout_s)
                    if ack.result != mavlink.MAV_RESULT_IN_PROGRESS:
                        break
            except TimeoutError:
                continue
            try:
                result = CommandResult(ack.result)
            except ValueError:
                result = CommandResult.FAILED
            if result is not CommandResult.ACCEPTED:
                raise CommandError(result, f"command {command}")
            return
    raise CommandError(CommandResult.TIMEOUT, f"command {command}: no COMMAND_ACK after {retries + 1} tries")
