"""Byte transports read by the asyncio event loop: UDP in/out, TCP client/server, serial.

Connection strings are pymavlink's: `udpin:HOST:PORT` (listen, answer whoever
sends), `udpout:HOST:PORT` (send to a fixed peer), `tcp:HOST:PORT` (connect),
`tcpin:HOST:PORT` (listen for TCP clients), and serial `/dev/ttyX,BAUD`.
`udp:` is pymavlink's alias for `udpin:`. A transport never blocks: the event
loop calls back with each datagram or chunk read.
"""

from __future__ import annotations

import asyncio
import os
import termios
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from companion.mavlink.errors import ConnectError, ConnectResult

Receiver = Callable[[bytes], None]


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string."""

    kind: str  # udpin, udpout, tcp, tcpin, serial
    host: str = ""
    port: int = 0
    device: str = ""
    baud: int = 57600

    def __str__(self) -> str:
        if self.kind == "serial":
            return f"{self.device},{self.baud}"
        return f"{self.kind}:{self.host}:{self.port}"


_ALIASES = {"udp": "udpin", "udpin": "udpin", "udpout": "udpout", "tcp": "tcp", "tcpin": "tcpin"}


def parse_url(url: str) -> Endpoint:
    """Parse a pymavlink connection string; raises ConnectError(BAD_URL)."""
    url = url.strip()
    head, sep, rest = url.partition(":")
    if sep and head.lower() in _ALIASES:
        host, sep2, port_text = rest.rpartition(":")
        if not sep2 or not port_text.isdigit() or not (0 <= int(port_text) <= 65535):
            raise ConnectError(ConnectResult.BAD_URL, f"{url!r}: expected {head}:HOST:PORT")
        return Endpoint(_ALIASES[head.lower()], host or "0.0.0.0", int(port_text))
    device, _, baud_text = url.partition(",")
    if device.startswith("/dev/") or device.upper().startswith("COM"):
        if baud_text and not baud_text.isdigit():
            raise ConnectError(ConnectResult.BAD_URL, f"{url!r}: baud must be a number")
        return Endpoint("serial", device=device, baud=int(baud_text) if baud_text else 57600)
    raise ConnectError(
        ConnectResult.BAD_URL,
        f"{url!r}: use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT or /dev/ttyX,BAUD",
    )


class Transport(Protocol):
    """What a Link needs from the wire: send bytes, be told of received bytes, close."""

    receiver: Receiver | None

    def send(self, data: bytes) -> None: ...

    def close(self) -> None: ...

    @property
    def local_address(self) -> tuple[str, int] | None: ...


class _Base:
    def __init__(self) -> None:
        self.receiver: Receiver | None = None

    def _deliver(self, data: bytes) -> None:
        if self.receiver is not None:
            self.receiver(data)

    @property
    def local_address(self) -> tuple[str, int] | None:
        return None


class UdpTransport(_Base, asyncio.DatagramProtocol):
    """UDP. `udpin` answers every peer heard from; `udpout` sends to one fixed peer."""

    def __init__(self, remote: tuple[str, int] | None) -> None:
        super().__init__()
        self._remote = remote
        self._peers: dict[tuple[str, int], None] = {}
        self._transport: asyncio.DatagramTransport | None = None

    def connection_made(self, transport) -> None:  # type: ignore[override]
        self._transport = transport

    def datagram_received(self, data: bytes, addr) -> None:  # type: ignore[override]
        if self._remote is None:
            self._peers[(addr[0], addr[1])] = None
        self._deliver(data)

    def error_received(self, exc: Exception) -> None:  # ICMP port unreachable and the like
        pass

    def send(self, data: bytes) -> None:
        if self._transport is None or self._transport.is_closing():
            return
        targets = [self._remote] if self._remote is not None else list(self._peers)
        for addr in targets:
            self._transport.sendto(data, addr)

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()

    @property
    def local_address(self) -> tuple[str, int] | None:
        if self._transport is None:
            return None
        host, port = self._transport.get_extra_info("sockname")[:2]
        return host, port


class _TcpConnection(asyncio.Protocol):
    def __init__(self, owner: TcpTransport) -> None:
        self.owner = owner
        self.transport: asyncio.Transport | None = None

    def connection_made(self, transport) -> None:  # type: ignore[override]
        self.transport = transport
        self.owner._connections.append(self)

    def data_received(self, data: bytes) -> None:
        self.owner._deliver(data)

    def connection_lost(self, exc) -> None:
        if self in self.owner._connections:
            self.owner._connections.remove(self)


class TcpTransport(_Base):
    """TCP: one client connection (`tcp`) or every accepted client (`tcpin`)."""

    def __init__(self) -> None:
        super().__init__()
        self._connections: list[_TcpConnection] = []
        self._server: asyncio.base_events.Server | None = None

    def send(self, data: bytes) -> None:
        for conn in list(self._connections):
            if conn.transport is not None and not conn.transport.is_closing():
                conn.transport.write(data)

    def close(self) -> None:
        for conn in list(self._connections):
            if conn.transport is not None:
                conn.transport.close()
        if self._server is not None:
            self._server.close()

    @property
    def local_address(self) -> tuple[str, int] | None:
        if self._server is not None and self._server.sockets:
            host, port = self._server.sockets[0].getsockname()[:2]
            return host, port
        return None


_BAUDS = {
    b: getattr(termios, f"B{b}")
    for b in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600, 1500000)
    if hasattr(termios, f"B{b}")
}


class SerialTransport(_Base):
    """A serial port in raw mode, its fd watched by the event loop (no reader thread)."""

    def __init__(self, device: str, baud: int, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        if baud not in _BAUDS:
            raise ConnectError(ConnectResult.BAD_URL, f"unsupported baud rate {baud}")
        try:
            self._fd = os.open(device, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        except OSError as exc:
            raise ConnectError(ConnectResult.OPEN_FAILED, f"{device}: {exc.strerror}") from exc
        attrs = termios.tcgetattr(self._fd)
        attrs[0] = 0  # iflag
        attrs[1] = 0  # oflag
        attrs[2] = termios.CS8 | termios.CREAD | termios.CLOCAL
        attrs[3] = 0  # lflag: raw
        attrs[4] = attrs[5] = _BAUDS[baud]
        termios.tcsetattr(self._fd, termios.TCSANOW, attrs)
        self._loop = loop
        loop.add_reader(self._fd, self._readable)

    def _readable(self) -> None:
        try:
            data = os.read(self._fd, 4096)
        except BlockingIOError:
            return
        if data:
            self._deliver(data)

    def send(self, data: bytes) -> None:
        try:
            os.write(self._fd, data)
        except BlockingIOError:
            pass  # the UART buffer is full: MAVLink tolerates a lost packet

    def close(self) -> None:
        self._loop.remove_reader(self._fd)
        os.close(self._fd)


async def open_transport(endpoint: Endpoint) -> Transport:
    """Open the endpoint; raises ConnectError(OPEN_FAILED) when the OS refuses."""
    loop = asyncio.get_running_loop()
    try:
        if endpoint.kind == "udpin":
            proto = UdpTransport(remote=None)
            await loop.create_datagram_endpoint(lambda: proto, local_addr=(endpoint.host, endpoint.port))
            return proto
        if endpoint.kind == "udpout":
            proto = UdpTransport(remote=(endpoint.host, endpoint.port))
            await loop.create_datagram_endpoint(lambda: proto, family=2)
            return proto
        if endpoint.kind == "tcp":
            tcp = TcpTransport()
            await loop.create_connection(lambda: _TcpConnection(tcp), endpoint.host, endpoint.port)
            return tcp
        if endpoint.kind == "tcpin":
            tcp = TcpTransport()
            tcp._server = await loop.create_server(lambda: _TcpConnection(tcp), endpoint.host, endpoint.port)
            return tcp
        if endpoint.kind == "serial":
            return SerialTransport(endpoint.device, endpoint.baud, loop)
    except OSError as exc:
        raise ConnectError(ConnectResult.OPEN_FAILED, f"{endpoint}: {exc.strerror or exc}") from exc
    raise ConnectError(ConnectResult.BAD_URL, f"unknown endpoint kind {endpoint.kind}")
