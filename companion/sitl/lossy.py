"""A TCP relay that loses whole MAVLink frames: a lossy radio between the companion and SITL's serial port.

SITL's serial ports are TCP streams; dropping bytes would only corrupt
frames, which the parser throws away anyway. The relay cuts each direction
into MAVLink 1 and 2 frames (signed frames too) and forwards each with
probability 1 - `drop`, from a seeded generator. `drop` can change while it
runs, so a test can turn the loss on just for the moment it studies.
"""

from __future__ import annotations

import random
import socket
import threading
import time
from dataclasses import dataclass, field
from typing import TextIO

V1, V2 = 0xFE, 0xFD
SIGNED = 0x01


def frame_length(buf: bytes | bytearray, at: int) -> int | None:
    """Length of the frame starting at `at` (its magic byte), or None while its header is incomplete."""
    if len(buf) - at < 3:
        return None
    if buf[at] == V1:
        return 8 + buf[at + 1]
    signature = 13 if buf[at + 2] & SIGNED else 0
    return 12 + buf[at + 1] + signature


def split_frames(buf: bytearray) -> tuple[list[bytes], bytearray]:
    """The whole frames at the front of `buf` (bytes before a magic byte are dropped), and the rest."""
    frames: list[bytes] = []
    i = 0
    while i < len(buf):
        if buf[i] not in (V1, V2):
            i += 1
            continue
        n = frame_length(buf, i)
        if n is None or i + n > len(buf):
            break
        frames.append(bytes(buf[i : i + n]))
        i += n
    return frames, buf[i:]


@dataclass(kw_only=True)
class FrameLoss:
    """What both relays share: the loss rate (changeable while running), the seeded draw, the counts."""

    drop: float = 0.0
    seed: int = 1
    port: int = 0  # where the companion connects (TCP) or is sent to (UDP); 0: any free one
    trace: str | None = None  # a file to which every frame is written, one line each (see `_trace`)
    dropped: int = 0
    passed: int = 0
    _stop: threading.Event = field(default_factory=threading.Event)
    _lock: threading.Lock = field(default_factory=threading.Lock)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)
        self._trace_file = open(self.trace, "a", buffering=1) if self.trace else None  # noqa: SIM115

    def _kept(self, frames: list[bytes], direction: str = "") -> list[bytes]:
        """The frames that get through, each lost with probability `drop`."""
        with self._lock:
            keep = [self._rng.random() >= self.drop for _ in frames]
            self.dropped += keep.count(False)
            self.passed += keep.count(True)
            if self._trace_file is not None:
                self._trace(self._trace_file, frames, keep, direction)
        return [f for f, k in zip(frames, keep) if k]

    @staticmethod
    def _trace(out: TextIO, frames: list[bytes], keep: list[bool], direction: str) -> None:
        """`<monotonic s> <direction> <kept|lost> <frame hex>`: a record to decode after a failed run."""
        now = time.monotonic()
        for f, k in zip(frames, keep):
            out.write(f"{now:.4f} {direction} {'kept' if k else 'lost'} {f.hex()}\n")


@dataclass
class LossyRelay(FrameLoss):
    """Listens on 127.0.0.1:`port` (0: any free one) for one client and relays it to `upstream` (host, port)."""

    upstream: tuple[str, int]

    def start(self) -> LossyRelay:
        self._server = socket.create_server(("127.0.0.1", self.port))
        self.port = self._server.getsockname()[1]
        threading.Thread(target=self._accept, name="lossy relay", daemon=True).start()
        return self

    @property
    def url(self) -> str:
        return f"tcp:127.0.0.1:{self.port}"

    def _accept(self) -> None:
        while not self._stop.is_set():
            try:
                client, _ = self._server.accept()
            except OSError:
                return
            upstream = socket.create_connection(self.upstream)
            for a, b, direction in ((client, upstream, "up"), (upstream, client, "down")):
                threading.Thread(target=self._pump, args=(a, b, direction), daemon=True).start()

    def _pump(self, src: socket.socket, dst: socket.socket, direction: str) -> None:
        pending = bytearray()
        try:
            while not self._stop.is_set():
                data = src.recv(65536)
                if not data:
                    break
                frames, pending = split_frames(pending + data)
                for frame in self._kept(frames, direction):
                    dst.sendall(frame)
        except OSError:
            pass
        finally:
            for s in (src, dst):
                try:
                    s.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                s.close()

    def stop(self) -> None:
        self._stop.set()
        self._server.close()


@dataclass
class LossyUdpRelay(FrameLoss):
    """PX4's onboard link through a lossy radio: takes over `listen_port` (where PX4 sends, 14540 + i),
    forwards to the companion listening on 127.0.0.1:`port` (0: any free one; `url` for it), and sends
    the companion's answers back to wherever PX4 sends from. Each datagram's frames are lost one by one
    with probability `drop`, from a seeded generator."""

    listen_port: int

    def start(self) -> LossyUdpRelay:
        if not self.port:
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
                probe.bind(("127.0.0.1", 0))
                self.port = probe.getsockname()[1]
        self._vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._vehicle_side.bind(("127.0.0.1", self.listen_port))
        self._companion_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._companion_side.bind(("127.0.0.1", 0))
        self._vehicle: tuple[str, int] | None = None
        for src, forward, direction in (
            (self._vehicle_side, self._to_companion, "down"),
            (self._companion_side, self._to_vehicle, "up"),
        ):
            src.settimeout(0.2)
            threading.Thread(
                target=self._pump, args=(src, forward, direction), name="lossy udp relay", daemon=True
            ).start()
        return self

    @property
    def url(self) -> str:
        return f"udpin:127.0.0.1:{self.port}"

    def _to_companion(self, data: bytes, sender: tuple[str, int]) -> None:
        self._vehicle = sender
        self._companion_side.sendto(data, ("127.0.0.1", self.port))

    def _to_vehicle(self, data: bytes, sender: tuple[str, int]) -> None:
        if self._vehicle is not None:
            self._vehicle_side.sendto(data, self._vehicle)

    def _pump(self, src: socket.socket, forward, direction: str) -> None:
        while not self._stop.is_set():
            try:
                data, sender = src.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            frames, _ = split_frames(bytearray(data))
            if kept := self._kept(frames, direction):
                try:
                    forward(b"".join(kept), sender)
                except OSError:
                    pass

    def stop(self) -> None:
        self._stop.set()
        for s in (self._vehicle_side, self._companion_side):
            s.close()
