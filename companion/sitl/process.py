"""What every SITL instance needs, whichever autopilot: a locked instance number, a process group ended
for sure, its folder removed, COMMAND_LONG from the ground station."""

from __future__ import annotations

import fcntl
import os
import shutil
import socket
import subprocess
import tempfile
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import IO

from companion.sitl.ground import GroundStation

KEEP_ENV = "GEOPLAN_KEEP_SITL"  # set: keep each instance's folder (logs, parameters) after it stops


def port_free(port: int, kind: int = socket.SOCK_STREAM) -> bool:
    """Nothing on 127.0.0.1 holds this TCP (or UDP) port now."""
    with socket.socket(socket.AF_INET, kind) as s:
        if kind == socket.SOCK_STREAM:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def claim_instance(
    lock_prefix: str, numbers: Iterable[int], ports_free: Callable[[int], bool], what: str
) -> tuple[int, IO[bytes]]:
    """The first instance number whose ports are free, and the lock that holds it until closed.

    The lock (`<lock_prefix>-N.lock` in the temporary folder, flock'ed) keeps
    two processes that start instances at the same moment off each other's ports.
    """
    tried = list(numbers)
    for n in tried:
        lock = open(Path(tempfile.gettempdir()) / f"{lock_prefix}-{n}.lock", "wb")  # noqa: SIM115 held
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            lock.close()
            continue
        if ports_free(n):
            return n, lock
        lock.close()
    raise RuntimeError(f"no free {what} instance number in {tried[0]}..{tried[-1]}")


def end_process_group(process: subprocess.Popen | None) -> None:
    """SIGTERM to the instance's process group, SIGKILL when it has not ended within 5 s."""
    if process is None or process.poll() is not None:
        return
    os.killpg(process.pid, 15)
    try:
        process.wait(5)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, 9)
        process.wait(5)


def remove_workdir(path: Path | None) -> None:
    if path is not None and not os.environ.get(KEEP_ENV):
        shutil.rmtree(path, ignore_errors=True)


def command_long(
    gcs: GroundStation, component: int, cmd: int, params: tuple[float, ...], wait: bool, timeout_s: float
) -> int | None:
    """COMMAND_LONG from the ground station; the COMMAND_ACK result (None: no answer, or not waited for)."""
    p = list(params) + [0.0] * (7 - len(params))
    gcs.mav.command_long_send(gcs.target_system, component, cmd, 0, *p)
    if not wait:
        return None
    ack = gcs.recv("COMMAND_ACK", timeout_s, where=lambda m: m.command == cmd)
    return None if ack is None else int(ack.result)
