"""The parameter protocol: read one by name, read all with progress, set.

Values are decoded by the autopilot's identity (`param_codec`): ArduPilot
casts integers to float, PX4 copies their bytes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum

from companion.mavlink import param_codec
from companion.mavlink.errors import LinkError
from companion.mavlink.heartbeat import Autopilot
from companion.mavlink.link import Link, Message, from_system


class ParamResult(Enum):
    SUCCESS = "success"
    TIMEOUT = "timeout"
    NOT_FOUND = "not_found"  # a read by name that nothing answers, or not in the table
    WRONG_TYPE = "wrong_type"  # an integer value for a float parameter or the reverse
    VALUE_REJECTED = "value_rejected"  # the vehicle echoed a different value after a set
    NAME_TOO_LONG = "name_too_long"


class ParamError(LinkError):
    """A parameter read or write that did not succeed."""


@dataclass(frozen=True)
class Param:
    name: str
    value: int | float
    param_type: int  # MAV_PARAM_TYPE
    index: int
    count: int


@dataclass(frozen=True)
class ParamConfig:
    timeout_s: float = 1.0
    retries: int = 3


def _name(msg: Message) -> str:
    raw = msg.param_id
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return raw.rstrip("\x00")


class Params:
    """Parameters of one autopilot component."""

    def __init__(self, link: Link, autopilot: Autopilot, config: ParamConfig = ParamConfig()) -> None:
        self.link = link
        self.autopilot = autopilot
        self.config = config
        self.encoding = param_codec.encoding_for(autopilot.autopilot)
        self._is_ours = from_system(autopilot.system_id, autopilot.component_id)

    def _param(self, msg: Message) -> Param:
        return Param(
            _name(msg),
            param_codec.decode(msg.param_value, msg.param_type, self.encoding),
            int(msg.param_type),
            int(msg.param_index),
            int(msg.param_count),
        )

    def _subscribe(self, name: str | None = None):
        def match(msg: Message) -> bool:
            return self._is_ours(msg) and (name is None or _name(msg) == name)

        return self.link.subscribe("PARAM_VALUE", predicate=match)

    async def get(self, name: str) -> Param:
        """Read one parameter by name; raises ParamError(NOT_FOUND) when nothing answers."""
        if len(name) > 16:
            raise ParamError(ParamResult.NAME_TOO_LONG, name)
        ap = self.autopilot
        with self._subscribe(name) as sub:
            for _ in range(self.config.retries + 1):
                self.link.send(
                    self.link.mav.param_request_read_encode(ap.system_id, ap.component_id, name.encode(), -1)
                )
                try:
                    return self._param(await sub.get(self.config.timeout_s))
                except TimeoutError:
                    continue
        raise ParamError(
            ParamResult.NOT_FOUND, f"{name}: no PARAM_VALUE after {self.config.retries + 1} reads"
        )

    async def get_all(self, progress: Callable[[int, int], None] | None = None) -> dict[str, Param]:
        """Read the whole table: PARAM_REQUEST_LIST, then missing indices one by one."""
        ap = self.autopilot
        got: dict[int, Param] = {}
        count: int | None = None
        with self._subscribe() as sub:
            self.link.send(self.link.mav.param_request_list_encode(ap.system_id, ap.component_id))
            misses = 0
            while count is None or len(got) < count:
                try:
                    msg = await sub.get(self.config.timeout_s)
                except TimeoutError:
                    misses += 1
                    if misses > self.config.retries:
                        raise ParamError(
                            ParamResult.TIMEOUT,
                            f"{len(got)} of {count if count is not None else '?'} parameters",
                        ) from None
                    if count is None:
                        self.link.send(self.link.mav.param_request_list_encode(ap.system_id, ap.component_id))
                    else:
                        for index in [i for i in range(count) if i not in got][:20]:
                            self.link.send(
                                self.link.mav.param_request_read_encode(
                                    ap.system_id, ap.component_id, b"", index
                                )
                            )
                    continue
                param = self._param(msg)
                if param.index < 0 or param.index >= 0xFFFF:
                    continue  # an answer to a set, outside the table's order
                count = param.count
                if param.index not in got:
                    misses = 0
                    got[param.index] = param
                    if progress is not None:
                        progress(len(got), count)
        return {p.name: p for p in sorted(got.values(), key=lambda p: p.index)}

    async def set(self, name: str, value: int | float, param_type: int | None = None) -> Param:
        """Write a parameter and return the vehicle's echo; the type is read first when not given."""
        if param_type is None:
            param_type = (await self.get(name)).param_type
        if param_codec.is_integer(param_type) and float(value) != int(value):
            raise ParamError(ParamResult.WRONG_TYPE, f"{name} is an integer parameter, got {value}")
        raw = param_codec.encode(value, param_type, self.encoding)
        ap = self.autopilot
        with self._subscribe(name) as sub:
            for _ in range(self.config.retries + 1):
                self.link.send(
                    self.link.mav.param_set_encode(
                        ap.system_id, ap.component_id, name.encode(), raw, param_type
                    )
                )
                try:
                    echo = self._param(await sub.get(self.config.timeout_s))
                except TimeoutError:
                    continue
                expected = param_codec.decode(raw, param_type, self.encoding)
                if echo.value != expected:
                    raise ParamError(
                        ParamResult.VALUE_REJECTED, f"{name}: asked {value}, vehicle has {echo.value}"
                    )
                return echo
        raise ParamError(ParamResult.TIMEOUT, f"{name}: no PARAM_VALUE echo")
