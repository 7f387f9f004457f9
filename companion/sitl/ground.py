"""The ground-station side of a SITL instance: pymavlink on SERIAL0, read all the time by a thread.

SITL blocks its whole simulation when a TCP serial port's client stops
reading (its send buffer fills), which freezes every other port too. So the
ground station never stops reading: a thread takes every message off the
socket into a bounded queue, and callers take what they wait for from it.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

from pymavlink import mavutil

Message = Any  # a pymavlink message: untyped, fields per message type


class GroundStation:
    """pymavlink connection whose reads never stall the simulator; `send` with `.mav` as usual."""

    def __init__(
        self, url: str, timeout_s: float = 60.0, backlog: int = 100_000, heartbeat_hz: float = 0.0
    ) -> None:
        """`heartbeat_hz` > 0: send our own HEARTBEAT as a GCS that often (PX4 learns a UDP peer's
        address from what it sends, and sends STATUSTEXT only to GCS peers); 0 sends none."""
        self.link = mavutil.mavlink_connection(
            url, source_system=255, source_component=190, autoreconnect=False
        )
        self._heartbeat_s = 1.0 / heartbeat_hz if heartbeat_hz > 0 else 0.0
        self._next_heartbeat = 0.0
        if not self._wait_first_heartbeat(timeout_s):
            self.link.close()
            raise RuntimeError(f"no HEARTBEAT on {url} within {timeout_s:g} s")
        self._queue: queue.Queue = queue.Queue(maxsize=backlog)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name=f"gcs {url}", daemon=True)
        self._thread.start()

    @property
    def mav(self):
        return self.link.mav

    @property
    def target_system(self) -> int:
        return int(self.link.target_system)

    @property
    def target_component(self) -> int:
        return int(self.link.target_component)

    def _send_heartbeat_when_due(self) -> None:
        if self._heartbeat_s and time.monotonic() >= self._next_heartbeat:
            self._next_heartbeat = time.monotonic() + self._heartbeat_s
            self.link.mav.heartbeat_send(
                mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0
            )

    def _wait_first_heartbeat(self, timeout_s: float) -> bool:
        """Wait for the autopilot's HEARTBEAT and keep it as `self.heartbeat` (autopilot, vehicle type)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._send_heartbeat_when_due()
            wait = min(self._heartbeat_s, 0.5) if self._heartbeat_s else deadline - time.monotonic()
            got = self.link.wait_heartbeat(timeout=max(wait, 0.01))
            if got is not None:
                self.heartbeat = got
                return True
        return False

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                self._send_heartbeat_when_due()
                msg = self.link.recv_match(blocking=True, timeout=0.2)
            except (OSError, ValueError):
                if self._stop.is_set():
                    return
                time.sleep(0.05)
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            if self._queue.full():  # nobody is listening: keep the newest
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    pass
            self._queue.put_nowait(msg)

    def drain(self) -> None:
        """Forget what arrived so far (a caller about to wait for a fresh answer)."""
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                return

    def recv(
        self,
        types: Iterable[str] | str | None = None,
        timeout_s: float = 1.0,
        where: Callable[[Message], bool] | None = None,
    ) -> Message | None:
        """The next message of one of `types` (any when None) that passes `where`, or None after the timeout."""
        wanted = {types} if isinstance(types, str) else set(types) if types is not None else None
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            try:
                msg = self._queue.get(timeout=left)
            except queue.Empty:
                return None
            if (wanted is None or msg.get_type() in wanted) and (where is None or where(msg)):
                return msg

    def set_mode(self, name: str) -> None:
        self.link.set_mode(name)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        try:
            self.link.close()
        except OSError:
            pass
