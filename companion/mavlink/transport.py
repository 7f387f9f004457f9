"""Byte transports read by the asyncio event loop: UDP in/out, TCP client/server, serial (pyserial).

Connection strings are pymavlink's: `udpin:HOST:PORT` (listen, answer whoever
sends), `udpout:HOST:PORT` (send to a fixed peer), `tcp:HOST:PORT` (connect),
`tcpin:HOST:PORT` (listen for TCP clients), and serial `/dev/ttyX,BAUD`.
`udp:` is pymavlink's alias for `udpin:`. A transport never blocks: the event
loop calls back with each datagram or chunk read.
"""

from __future__ import annotations

import asyncio
import os
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, cast

import serial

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

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        # the selector loop's datagram transport is not a DatagramTransport subclass, only its duck
        self._transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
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

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.Transport, transport)  # a stream protocol is given a stream transport
        self.owner._connections.append(self)

    def data_received(self, data: bytes) -> None:
        self.owner._deliver(data)

    def connection_lost(self, exc: Exception | None) -> None:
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


class SerialTransport(_Base):
    """A serial port opened by pyserial in raw 8N1 mode, non-blocking.

    On POSIX the port's file descriptor is watched by the event loop (no
    thread): readable bytes are delivered as they arrive, and a write the
    UART buffer cannot take at once is finished when the port is writable
    again. Where the port has no file descriptor (Windows), one reader thread
    blocks in pyserial's `read` and hands each chunk to the loop.
    """

    def __init__(self, device: str, baud: int, loop: asyncio.AbstractEventLoop) -> None:
        super().__init__()
        self._loop = loop
        self._pending = bytearray()  # bytes accepted by `send` the port has not taken yet
        self._closed = False
        self._thread: threading.Thread | None = None
        try:
            self._serial = serial.Serial(
                device,
                baudrate=baud,
                bytesize=serial.EIGHTBITS,
                parity=serial.PARITY_NONE,
                stopbits=serial.STOPBITS_ONE,
                timeout=0,  # read returns what is there
                write_timeout=0,  # write returns how much the port took
                exclusive=True if os.name == "posix" else None,
            )
        except ValueError as exc:  # pyserial refuses the baud rate or another setting
            raise ConnectError(ConnectResult.BAD_URL, f"{device},{baud}: {exc}") from exc
        except serial.SerialException as exc:
            raise ConnectError(ConnectResult.OPEN_FAILED, f"{device}: {_reason(exc)}") from exc
        self._fd: int | None
        try:
            self._fd = self._serial.fileno()
        except (AttributeError, OSError):  # no descriptor: Windows
            self._fd = None
        if self._fd is not None:
            loop.add_reader(self._fd, self._readable)
        else:
            self._serial.timeout = 0.1  # the thread wakes to notice close()
            self._thread = threading.Thread(target=self._read_thread, name=f"serial {device}", daemon=True)
            self._thread.start()

    # ---- reading

    def _readable(self) -> None:
        try:
            data = self._serial.read(self._serial.in_waiting or 1)
        except (serial.SerialException, OSError):  # the device went away (USB unplugged, pty closed)
            self._stop_reading()
            return
        if data:
            self._deliver(data)

    def _read_thread(self) -> None:
        while not self._closed:
            try:
                data = self._serial.read(max(1, self._serial.in_waiting))
            except (serial.SerialException, OSError):
                return
            if data and not self._closed:
                self._loop.call_soon_threadsafe(self._deliver, data)

    def _stop_reading(self) -> None:
        if self._fd is not None:
            self._loop.remove_reader(self._fd)
            self._loop.remove_writer(self._fd)

    # ---- writing

    def send(self, data: bytes) -> None:
        if self._closed:
            return
        if self._pending:  # keep the order: queue behind what is waiting
            self._pending += data
            return
        self._write(data)

    def _write(self, data: bytes) -> None:
        try:
            written = self._serial.write(data) or 0
        except serial.SerialTimeoutException:
            written = 0
        except (serial.SerialException, OSError):
            return  # the device went away: the link notices the silence
        if written < len(data):
            if self._fd is None:
                return  # no descriptor to wait on: MAVLink tolerates a lost packet
            self._pending += data[written:]
            self._loop.add_writer(self._fd, self._writable)

    def _writable(self) -> None:
        data = bytes(self._pending)
        self._pending.clear()
        assert self._fd is not None
        self._loop.remove_writer(self._fd)
        self._write(data)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._stop_reading()
        self._pending.clear()
        self._serial.close()


def _reason(exc: serial.SerialException) -> str:
    """The operating system's words when pyserial wraps an OSError (`No such file or directory`)."""
    cause = exc.__context__
    if isinstance(cause, OSError) and cause.strerror:
        return cause.strerror
    return str(exc)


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
