"""ArduPilot SITL instances: find the binaries, start one in its own folder, connect a ground station.

The binaries and their parameter files come from `GEOPLAN_ARDUPILOT_SITL` (a directory holding
`arducopter`, `arduplane`, `copter.parm`, `plane.parm`, e.g. an ArduPilot checkout's
`build/sitl/bin` with the two parameter files copied beside), else `../shared/ardupilot-sitl`
next to the repository when that exists. Every instance runs in its own temporary directory on a
free instance number; the ground-station side connects to SERIAL0 (the simulation clock waits for
it) and the companion gets SERIAL1.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from pymavlink import mavutil

from companion.sitl import process
from companion.sitl.ground import GroundStation

ENV_VAR = "GEOPLAN_ARDUPILOT_SITL"
_REPO = Path(__file__).resolve().parents[2]  # the checkout, when run from one
_DEFAULT_DIR = _REPO.parent / "shared" / "ardupilot-sitl"

VEHICLES = {"copter": ("arducopter", "copter.parm", "+"), "plane": ("arduplane", "plane.parm", "plane")}


def _wanted_dir(directory: Path | None = None) -> Path:
    text = os.environ.get(ENV_VAR)
    if directory is not None:
        return Path(directory).expanduser()
    return Path(text).expanduser() if text else _DEFAULT_DIR


def sitl_dir(directory: Path | None = None) -> Path | None:
    """Where the binaries are (`directory`, else $GEOPLAN_ARDUPILOT_SITL, else ../shared), or None."""
    path = _wanted_dir(directory)
    return path if path.is_dir() else None


def missing_reason(vehicle: str, directory: Path | None = None) -> str | None:
    """Why `vehicle` cannot run here, or None when it can."""
    path = sitl_dir(directory)
    if path is None:
        return (
            f"no ArduPilot SITL binaries: {_wanted_dir(directory)} is not a directory (set {ENV_VAR}, "
            f"or give a folder holding arducopter, arduplane, copter.parm and plane.parm)"
        )
    binary, parm, _ = VEHICLES[vehicle]
    for name in (binary, parm):
        if not (path / name).exists():
            return f"{path / name} missing (set {ENV_VAR} to a folder holding {binary} and {parm})"
    return None


def claim_instance(first: int = 0, last: int = 60) -> tuple[int, IO[bytes]]:
    """An instance number whose TCP ports (5760, 5762, 5763 + 10 N) are free, and the lock that holds it."""
    return process.claim_instance(
        "geoplan-sitl-instance",
        range(first, last),
        lambda n: all(process.port_free(5760 + 10 * n + k) for k in (0, 2, 3)),
        "ArduPilot SITL",
    )


@dataclass
class ArduPilotSitl:
    """One running SITL instance; `stop()` always ends it."""

    vehicle: str
    speedup: float = 10.0
    home: tuple[float, float, float, float] = (47.397742, 8.545594, 488.0, 0.0)
    params: dict[str, float] = field(default_factory=dict)
    binaries: Path | None = None  # the folder of the binaries; None: sitl_dir()'s search
    instance: int = -1
    workdir: Path | None = None
    process: subprocess.Popen | None = None
    _gcs: GroundStation | None = None
    _lock: IO[bytes] | None = None

    @property
    def gcs(self) -> GroundStation:
        """The ground station on SERIAL0 (after `start`)."""
        if self._gcs is None:
            raise RuntimeError("SITL not started")
        return self._gcs

    @property
    def serial0(self) -> str:
        return f"tcp:127.0.0.1:{5760 + 10 * self.instance}"

    @property
    def serial1(self) -> str:
        """The companion's port."""
        return f"tcp:127.0.0.1:{5762 + 10 * self.instance}"

    def start(self, wait_ekf: bool = True, timeout_s: float = 120.0) -> ArduPilotSitl:
        """Start the process, connect the ground station to SERIAL0, wait for the EKF (wall seconds)."""
        reason = missing_reason(self.vehicle, self.binaries)
        if reason:
            raise RuntimeError(reason)
        path = sitl_dir(self.binaries)
        assert path is not None  # missing_reason said it exists
        binary, parm, model = VEHICLES[self.vehicle]
        self.workdir = Path(tempfile.mkdtemp(prefix=f"geoplan-sitl-{self.vehicle}-"))
        defaults = [str(path / parm)]
        if self.params:
            extra = self.workdir / "extra.parm"
            extra.write_text("".join(f"{k} {v}\n" for k, v in self.params.items()))
            defaults.append(str(extra))
        self.instance, self._lock = claim_instance()
        home = ",".join(str(v) for v in self.home)
        cmd = [
            str(path / binary),
            "--model",
            model,
            "--speedup",
            str(self.speedup),
            "-I",
            str(self.instance),
            "-w",
            "--home",
            home,
            "--defaults",
            ",".join(defaults),
        ]
        log = open(self.workdir / "sitl.log", "wb")  # noqa: SIM115 (the process writes it until it ends)
        self.process = subprocess.Popen(
            cmd, cwd=self.workdir, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        try:
            self._gcs = self._connect_gcs(timeout_s)
            if wait_ekf:
                self.wait_ekf(timeout_s)
        except BaseException:
            self.stop()
            raise
        return self

    def _connect_gcs(self, timeout_s: float) -> GroundStation:
        deadline = time.monotonic() + timeout_s
        port = 5760 + 10 * self.instance
        while time.monotonic() < deadline:
            if self.process is not None and self.process.poll() is not None:
                raise RuntimeError(f"SITL exited with {self.process.returncode}: see {self.workdir}/sitl.log")
            if not process.port_free(port):  # SITL listens: connect (it takes one client per port)
                break
            time.sleep(0.1)
        return GroundStation(self.serial0, timeout_s)

    def request_streams(self, rate_hz: float = 10.0) -> None:
        ids = [
            mavutil.mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
            mavutil.mavlink.MAVLINK_MSG_ID_EKF_STATUS_REPORT,
            mavutil.mavlink.MAVLINK_MSG_ID_MISSION_CURRENT,
            mavutil.mavlink.MAVLINK_MSG_ID_HOME_POSITION,
            mavutil.mavlink.MAVLINK_MSG_ID_SYS_STATUS,
        ]
        for msg_id in ids:
            self.command(mavutil.mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate_hz, wait=False)

    def command(self, cmd: int, *params: float, wait: bool = True, timeout_s: float = 5.0) -> int | None:
        """COMMAND_LONG to the autopilot; the COMMAND_ACK result (None: no answer, or not waited for)."""
        return process.command_long(self.gcs, self.gcs.target_component, cmd, params, wait, timeout_s)

    def wait_ekf(self, timeout_s: float = 120.0) -> None:
        """Until EKF3 has an absolute position (EKF_STATUS_REPORT flags 0x3f, not in const-pos mode)."""
        self.request_streams()
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.gcs.recv("EKF_STATUS_REPORT", 1.0)
            if msg is not None and (msg.flags & 0x3F) == 0x3F and not msg.flags & 0x400:
                return
        raise RuntimeError(f"EKF not ready within {timeout_s:g} s (see {self.workdir}/sitl.log)")

    def stop(self) -> None:
        """End the process group, release the instance, remove the folder (unless GEOPLAN_KEEP_SITL)."""
        if self._gcs is not None:
            self._gcs.close()
            self._gcs = None
        process.end_process_group(self.process)
        if self._lock is not None:
            self._lock.close()
            self._lock = None
        process.remove_workdir(self.workdir)

    def __enter__(self) -> ArduPilotSitl:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
