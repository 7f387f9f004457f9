"""The vehicle side of the parameter protocol, encoding values as the chosen autopilot does."""

from __future__ import annotations

from dataclasses import dataclass

from companion.mavlink import param_codec
from companion.mavlink.link import Link, Message


@dataclass
class SimParam:
    name: str
    value: int | float
    param_type: int


class ParamServer:
    """An ordered parameter table answering PARAM_REQUEST_LIST / _READ and PARAM_SET."""

    def __init__(
        self, link: Link, table: tuple[tuple[str, float, int], ...], encoding: param_codec.Encoding
    ) -> None:
        self.link = link
        self.encoding = encoding
        self.params: list[SimParam] = [SimParam(n, v, t) for n, v, t in table]
        self._index = {p.name: i for i, p in enumerate(self.params)}

    def values(self) -> dict[str, int | float]:
        return {p.name: p.value for p in self.params}

    def set(self, name: str, value: int | float) -> None:
        """Change a value locally (tests, the operator), as if set over MAVLink."""
        p = self.params[self._index[name]]
        p.value = param_codec.decode(
            param_codec.encode(value, p.param_type, self.encoding), p.param_type, self.encoding
        )

    def _send(self, index: int) -> None:
        p = self.params[index]
        self.link.send(
            self.link.mav.param_value_encode(
                p.name.encode(),
                param_codec.encode(p.value, p.param_type, self.encoding),
                p.param_type,
                len(self.params),
                index,
            )
        )

    def handle(self, msg: Message) -> None:
        kind = msg.get_type()
        if kind not in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            return
        if msg.target_system not in (0, self.link.system_id) or msg.target_component not in (
            0,
            self.link.component_id,
        ):
            return
        if kind == "PARAM_REQUEST_LIST":
            for i in range(len(self.params)):
                self._send(i)
            return
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        name = name.rstrip("\x00")
        if kind == "PARAM_REQUEST_READ":
            index = msg.param_index if msg.param_index >= 0 else self._index.get(name, -1)
            if 0 <= index < len(self.params):
                self._send(index)
            return
        index = self._index.get(name)
        if index is None:
            return  # ArduPilot ignores a set of an unknown name
        p = self.params[index]
        p.value = param_codec.decode(msg.param_value, p.param_type, self.encoding)
        self._send(index)
