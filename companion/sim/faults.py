"""Fault switches for the simulated link, and the transport wrapper that applies them.

`plan_delivery` is the pure decision (drop, delay, duplicate, reorder) for
one packet; `FaultyTransport` applies it to both directions of a real
transport. Switches are plain attributes, flipped while the sim runs.
"""

from __future__ import annotations

import asyncio
import random
import time
from dataclasses import dataclass

from companion.mavlink.transport import Receiver, Transport


@dataclass
class Faults:
    """Probabilities are per packet, 0..1; delays in seconds."""

    drop_in: float = 0.0  # to the vehicle
    drop_out: float = 0.0  # from the vehicle
    delay_s: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0  # chance a packet is held back by `reorder_delay_s`, letting later ones pass
    reorder_delay_s: float = 0.03
    silent_until: float = 0.0  # time.monotonic() until which nothing passes either way

    def go_silent(self, duration_s: float) -> None:
        """Nothing passes either way for `duration_s` from now."""
        self.silent_until = time.monotonic() + duration_s

    def speak(self) -> None:
        self.silent_until = 0.0

    @property
    def silent(self) -> bool:
        return time.monotonic() < self.silent_until

    def clear(self) -> None:
        self.drop_in = self.drop_out = self.delay_s = self.duplicate = self.reorder = 0.0
        self.silent_until = 0.0


def plan_delivery(rng: random.Random, drop: float, faults: Faults) -> list[float]:
    """The delays (seconds) of the copies of one packet to deliver; empty means dropped."""
    if faults.silent or rng.random() < drop:
        return []
    copies = 2 if rng.random() < faults.duplicate else 1
    delays = []
    for _ in range(copies):
        extra = faults.reorder_delay_s if rng.random() < faults.reorder else 0.0
        delays.append(faults.delay_s + extra)
    return delays


class FaultyTransport:
    """Wraps a transport; outgoing packets suffer `drop_out`, incoming `drop_in`, both the rest."""

    def __init__(self, inner: Transport, faults: Faults, seed: int | None = None) -> None:
        self.inner = inner
        self.faults = faults
        self.rng = random.Random(seed)
        self.receiver: Receiver | None = None
        inner.receiver = self._incoming

    def _deliver_later(self, delays: list[float], fn, data: bytes) -> None:
        loop = asyncio.get_running_loop()
        for delay in delays:
            if delay <= 0:
                fn(data)
            else:
                loop.call_later(delay, fn, data)

    def _incoming(self, data: bytes) -> None:
        self._deliver_later(plan_delivery(self.rng, self.faults.drop_in, self.faults), self._up, data)

    def _up(self, data: bytes) -> None:
        if self.receiver is not None:
            self.receiver(data)

    def send(self, data: bytes) -> None:
        self._deliver_later(plan_delivery(self.rng, self.faults.drop_out, self.faults), self.inner.send, data)

    def close(self) -> None:
        self.inner.close()

    @property
    def local_address(self):
        return self.inner.local_address
