"""The asyncio MAVLink link: one parser, one sender, messages fanned out to waiting coroutines.

Bytes arrive from the transport on the event loop, are parsed by pymavlink's
generated ardupilotmega dialect (MAVLink 2), and every message is offered to
each subscription whose filter matches. A coroutine that expects a reply
subscribes *before* it sends the request, so no reply can slip past it.

    async with await Link.connect("udpout:127.0.0.1:14550") as link:
        with link.subscribe("HEARTBEAT") as sub:
            hb = await sub.get(timeout_s=3)
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.mavlink import extensions
from companion.mavlink.signing import SigningConfig
from companion.mavlink.transport import Transport, open_transport, parse_url

# pymavlink's MAVLink_message. pymavlink ships no type information and every message class sets its
# own fields at run time (msg.command, msg.text, ...), so to the type checker a message is Any.
Message: TypeAlias = Any
Predicate = Callable[[Message], bool]

MAV_COMP_ID_ONBOARD_COMPUTER = mavlink.MAV_COMP_ID_ONBOARD_COMPUTER  # 191
MAV_COMP_ID_PATHPLANNER = mavlink.MAV_COMP_ID_PATHPLANNER  # 195


@dataclass
class LinkStats:
    """Counters for what the link saw; `rejected` counts bad or missing signatures and bad CRCs."""

    sent: int = 0
    received: int = 0
    rejected: int = 0


class Subscription:
    """A queue of matching messages; use as a context manager so it is always removed."""

    def __init__(self, link: Link, types: frozenset[str], predicate: Predicate | None) -> None:
        self._link = link
        self.types = types
        self.predicate = predicate
        self.queue: asyncio.Queue[Message] = asyncio.Queue()

    def offer(self, msg: Message) -> None:
        if self.types and msg.get_type() not in self.types:
            return
        if self.predicate is not None and not self.predicate(msg):
            return
        self.queue.put_nowait(msg)

    async def get(self, timeout_s: float | None = None) -> Message:
        """The next matching message; raises TimeoutError after `timeout_s`."""
        if timeout_s is None:
            return await self.queue.get()
        async with asyncio.timeout(timeout_s):
            return await self.queue.get()

    def close(self) -> None:
        self._link._subscriptions.discard(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Writer:
    """The file-like object pymavlink's MAVLink.send writes to."""

    def __init__(self, transport: Transport) -> None:
        self.transport = transport

    def write(self, data: bytes) -> None:
        self.transport.send(bytes(data))


class Link:
    """A MAVLink 2 endpoint with our own system and component id."""

    def __init__(
        self,
        transport: Transport,
        *,
        system_id: int = 1,
        component_id: int = MAV_COMP_ID_ONBOARD_COMPUTER,
        signing: SigningConfig | None = None,
    ) -> None:
        self.transport = transport
        self.system_id = system_id
        self.component_id = component_id
        self.stats = LinkStats()
        self._mav = mavlink.MAVLink(_Writer(transport), srcSystem=system_id, srcComponent=component_id)
        self._mav.robust_parsing = True
        if signing is not None:
            signing.apply(self._mav)
        self.signing = signing
        self._subscriptions: set[Subscription] = set()
        self._listeners: list[Callable[[Message], None]] = []
        self._closed = False
        transport.receiver = self._receive

    @classmethod
    async def connect(
        cls,
        url: str,
        *,
        system_id: int = 1,
        component_id: int = MAV_COMP_ID_ONBOARD_COMPUTER,
        signing: SigningConfig | None = None,
    ) -> Link:
        """Open a pymavlink-style connection string (`udpin:`, `udpout:`, `tcp:`, `tcpin:`, `/dev/ttyX,BAUD`)."""
        transport = await open_transport(parse_url(url))
        return cls(transport, system_id=system_id, component_id=component_id, signing=signing)

    @property
    def mav(self) -> mavlink.MAVLink:
        """pymavlink's encoder, for building messages (`link.mav.heartbeat_encode(...)`)."""
        return self._mav

    @property
    def local_address(self) -> tuple[str, int] | None:
        return self.transport.local_address

    # ---- sending ----

    def send(self, msg: Message, extensions_: Iterable[tuple[extensions.Extension, int]] = ()) -> None:
        """Send one message now (never blocks); extension values are appended to the payload."""
        if self._closed:
            return
        ext = list(extensions_)
        if ext:
            data = extensions.pack(msg, self._mav, ext)
            self._mav.seq = (self._mav.seq + 1) % 256
            self.transport.send(data)
        else:
            self._mav.send(msg)
        self.stats.sent += 1

    # ---- receiving ----

    def _receive(self, data: bytes) -> None:
        msg = self._mav.parse_char(data)
        while msg is not None:
            self._dispatch(msg)
            msg = self._mav.parse_char(b"")

    def _dispatch(self, msg: Message) -> None:
        if msg.get_type() == "BAD_DATA":
            self.stats.rejected += 1
            return
        self.stats.received += 1
        for listener in list(self._listeners):
            listener(msg)
        for sub in list(self._subscriptions):
            sub.offer(msg)

    def subscribe(self, *types: str, predicate: Predicate | None = None) -> Subscription:
        """Queue every later message of these types (all types if none) that passes `predicate`."""
        sub = Subscription(self, frozenset(types), predicate)
        self._subscriptions.add(sub)
        return sub

    def add_listener(self, callback: Callable[[Message], None]) -> Callable[[], None]:
        """Call `callback(msg)` for every message; returns the function that removes it."""
        self._listeners.append(callback)
        return lambda: self._listeners.remove(callback) if callback in self._listeners else None

    async def recv(self, *types: str, predicate: Predicate | None = None, timeout_s: float = 3.0) -> Message:
        """The next matching message; raises TimeoutError."""
        with self.subscribe(*types, predicate=predicate) as sub:
            return await sub.get(timeout_s)

    # ---- lifetime ----

    async def close(self) -> None:
        self._closed = True
        self._subscriptions.clear()
        self._listeners.clear()
        self.transport.close()
        await asyncio.sleep(0)

    async def __aenter__(self) -> Link:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()


def from_system(system_id: int, component_id: int | None = None) -> Predicate:
    """A predicate: the message comes from this system (and component)."""

    def check(msg: Message) -> bool:
        return msg.get_srcSystem() == system_id and (
            component_id is None or msg.get_srcComponent() == component_id
        )

    return check


def addressed_to(link: Link) -> Predicate:
    """A predicate: the message has no target, or targets this link's system (and component, or all)."""

    def check(msg: Message) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, link.system_id) and tc in (0, link.component_id)

    return check
