"""PX4 SITL instances with the SIH simulator: find the build, start one in its own folder, connect a ground station.

The build comes from `GEOPLAN_PX4_SITL` (a directory holding `px4`, `run-sih.sh` and `etc/`, e.g.
a `px4_sitl_default` build with PX4's ROMFS beside it), else `../shared/px4-sitl` next to the
repository when that exists. Every instance runs with its own `PX4_WORKDIR` (a temporary folder:
parameters, dataman, logs) on a free instance number i, claimed with a lock file. PX4 numbers
everything by i (run-sih.sh, px4-rc.mavlink): system id i + 1; the normal (GCS) link listens on
UDP 18570 + i and the onboard link, the companion's, sends from 14580 + i to 14540 + i.

The ground station talks to the GCS link from its own port (`udpout:127.0.0.1:18570+i`): PX4
replies to the address a message came from, so nothing else has to listen on 14550. It sends
HEARTBEAT as a GCS, which PX4 needs before it sends STATUSTEXT to a link.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from pymavlink import mavutil

from companion.mavlink.param_codec import Encoding, decode, encode
from companion.sitl import process
from companion.sitl.ground import GroundStation

ENV_VAR = "GEOPLAN_PX4_SITL"
_REPO = Path(__file__).resolve().parents[2]  # the checkout, when run from one
_DEFAULT_DIR = _REPO.parent / "shared" / "px4-sitl"

AIRFRAMES = {"quad": 10040, "plane": 10041}
# Simulated-time rates (Hz) for the streams both links are set to at start: see Px4Sitl.quiet_streams.
QUIET_STREAMS = {
    **dict.fromkeys(
        (
            "ATTITUDE",
            "ATTITUDE_QUATERNION",
            "ATTITUDE_TARGET",
            "HIGHRES_IMU",
            "LOCAL_POSITION_NED",
            "ODOMETRY",
            "POSITION_TARGET_LOCAL_NED",
            "POSITION_TARGET_GLOBAL_INT",
            "SERVO_OUTPUT_RAW_0",
            "DISTANCE_SENSOR",
            "ALTITUDE",
            "TIMESYNC",
            "RC_CHANNELS",
            "OPTICAL_FLOW_RAD",
            "SCALED_IMU",
            "VFR_HUD",
            "UTM_GLOBAL_POSITION",
            "OPEN_DRONE_ID_LOCATION",
            "OPEN_DRONE_ID_SYSTEM",
            "ESTIMATOR_STATUS",
            "ACTUATOR_OUTPUT_STATUS",
            "GPS_RAW_INT",
        ),
        0.0,
    ),
    "SYS_STATUS": 2.0,
    "EXTENDED_SYS_STATE": 2.0,
}
TRACK_RATE_HZ = {
    "gcs": 20.0,
    "onboard": 5.0,
}  # GLOBAL_POSITION_INT: the flown track, the companion's position
BOOT_PARAMS = ("MAV_", "SYS_", "SIH_")  # read when PX4 starts: setting one reboots the instance
M = mavutil.mavlink


def sitl_dir() -> Path | None:
    """Where the build is, or None (the reason is `missing_reason()`)."""
    text = os.environ.get(ENV_VAR)
    path = Path(text).expanduser() if text else _DEFAULT_DIR
    return path if path.is_dir() else None


def missing_reason() -> str | None:
    """Why PX4 SITL cannot run here, or None when it can."""
    path = sitl_dir()
    if path is None:
        where = os.environ.get(ENV_VAR) or str(_DEFAULT_DIR)
        return (
            f"no PX4 SITL build: {where} is not a directory (set {ENV_VAR} to a folder holding "
            f"px4, run-sih.sh and etc/)"
        )
    for name in ("px4", "run-sih.sh", "etc"):
        if not (path / name).exists():
            return f"{path / name} missing (set {ENV_VAR} to a folder holding px4, run-sih.sh and etc/)"
    if shutil.which("bc") is None:
        return "run-sih.sh needs `bc` for PX4_SIM_SPEED_FACTOR: not on PATH"
    return None


def _udp_free(port: int) -> bool:
    return process.port_free(port, socket.SOCK_DGRAM)


def ports(instance: int) -> dict[str, int]:
    """The UDP ports PX4 instance `instance` binds or sends to (px4-rc.mavlink)."""
    return {
        "gcs": 18570 + instance,
        "onboard_local": 14580 + instance,
        "onboard_remote": 14540 + instance,
        "payload": 14280 + instance,
        "gimbal": 13030 + instance,
        "sih": 19450 + instance,
    }


def claim_instance(first: int = 0, last: int = 10) -> tuple[int, IO[bytes]]:
    """A PX4 instance number whose UDP ports are free, and the lock that holds it.

    Instances above 9 share the onboard port 14549 (px4-rc.mavlink), hence the range. The lock
    (geoplan-px4-instance-N.lock in the temporary folder, flock'ed until closed) keeps two
    processes starting instances at the same moment off each other's ports.
    """
    return process.claim_instance(
        "geoplan-px4-instance",
        range(first, last),
        lambda n: all(_udp_free(p) for p in ports(n).values()),
        "PX4 SITL",
    )


@dataclass
class Px4Sitl:
    """One running PX4 SIH instance; `stop()` always ends it."""

    vehicle: str  # "quad" or "plane"
    speed_factor: float = 5.0
    home: tuple[float, float, float] = (47.397742, 8.545594, 488.0)
    params: dict[str, float] = field(
        default_factory=dict
    )  # set over MAVLink after boot (BOOT_PARAMS: then rebooted)
    instance: int = -1
    workdir: Path | None = None
    process: subprocess.Popen | None = None
    gcs: GroundStation | None = None
    _lock: IO[bytes] | None = None
    _log: IO[bytes] | None = None
    _params_set: bool = False

    @property
    def airframe(self) -> int:
        return AIRFRAMES[self.vehicle]

    @property
    def gcs_url(self) -> str:
        return f"udpout:127.0.0.1:{18570 + self.instance}"

    @property
    def onboard_url(self) -> str:
        """The companion's link (PX4 sends to it, replies go to where they came from)."""
        return f"udpin:127.0.0.1:{14540 + self.instance}"

    @property
    def log_path(self) -> Path | None:
        return self.workdir / "px4.log" if self.workdir else None

    def start(self, wait_ready: bool = True, timeout_s: float = 60.0) -> Px4Sitl:
        """Start PX4, connect the ground station to the GCS link, set `params`, wait until armable."""
        reason = missing_reason()
        if reason:
            raise RuntimeError(reason)
        path = sitl_dir()
        assert path is not None
        if self._lock is None:
            self.instance, self._lock = claim_instance()
        if self.workdir is None:
            self.workdir = Path(tempfile.mkdtemp(prefix=f"geoplan-px4-{self.vehicle}-"))
        env = {
            **os.environ,
            "PX4_WORKDIR": str(self.workdir),
            "PX4_SIM_SPEED_FACTOR": f"{self.speed_factor:g}",
            "PX4_HOME_LAT": f"{self.home[0]:.7f}",
            "PX4_HOME_LON": f"{self.home[1]:.7f}",
            "PX4_HOME_ALT": f"{self.home[2]:.2f}",
        }
        self._log = open(self.workdir / "px4.log", "ab")  # noqa: SIM115 (the process writes it until it ends)
        self.process = subprocess.Popen(
            ["sh", str(path / "run-sih.sh"), str(self.airframe), str(self.instance)],
            cwd=self.workdir,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
        try:
            self.gcs = self._connect_gcs(timeout_s)
            self.quiet_streams()
            if wait_ready or (self.params and not self._params_set):
                self.wait_ready(timeout_s)  # booted: rcS has set the airframe's parameters
            if not self._params_set:
                self._params_set = True
                for name, value in self.params.items():
                    self.set_param(name, value)
                if any(name.startswith(BOOT_PARAMS) for name in self.params):
                    return self.reboot(wait_ready, timeout_s)
        except BaseException:
            self.stop()
            raise
        return self

    def _connect_gcs(self, timeout_s: float) -> GroundStation:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.process is not None and self.process.poll() is not None:
                raise RuntimeError(f"PX4 exited with {self.process.returncode}: see {self.log_path}")
            if not _udp_free(18570 + self.instance):  # the GCS link is up
                break
            time.sleep(0.1)
        return GroundStation(self.gcs_url, max(1.0, deadline - time.monotonic()), heartbeat_hz=2.0)

    # ---- talking to it as a ground station ----

    def command(self, cmd: int, *params: float, wait: bool = True, timeout_s: float = 3.0) -> int | None:
        """COMMAND_LONG to the autopilot; the COMMAND_ACK result (None: no answer, or not waited for)."""
        assert self.gcs is not None
        return process.command_long(self.gcs, 1, cmd, params, wait, timeout_s)

    def request_streams(self, rate_hz: float = 10.0) -> None:
        for msg_id in (
            M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
            M.MAVLINK_MSG_ID_MISSION_CURRENT,
            M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
        ):
            self.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / rate_hz, wait=False)

    def param(self, name: str, timeout_s: float = 3.0) -> float | None:
        """One parameter's value (PX4 packs integers into the float's bytes: decoded here)."""
        assert self.gcs is not None
        for _ in range(3):
            self.gcs.mav.param_request_read_send(self.gcs.target_system, 1, name.encode(), -1)
            msg = self.gcs.recv("PARAM_VALUE", timeout_s, where=lambda m: m.param_id == name)
            if msg is not None:
                return float(decode(msg.param_value, msg.param_type, Encoding.BYTEWISE))
        return None

    def set_param(self, name: str, value: float, timeout_s: float = 3.0) -> None:
        """Set and check the echo; an integer parameter keeps its type (read first)."""
        assert self.gcs is not None
        for _ in range(5):  # right after boot an answer can take a while
            self.gcs.mav.param_request_read_send(self.gcs.target_system, 1, name.encode(), -1)
            cur = self.gcs.recv("PARAM_VALUE", timeout_s, where=lambda m: m.param_id == name)
            if cur is not None:
                break
        else:
            raise RuntimeError(f"PX4 has no parameter {name}")
        wire = encode(value, cur.param_type, Encoding.BYTEWISE)
        for _ in range(5):
            self.gcs.mav.param_set_send(self.gcs.target_system, 1, name.encode(), wire, cur.param_type)
            echo = self.gcs.recv("PARAM_VALUE", timeout_s, where=lambda m: m.param_id == name)
            if (
                echo is not None
                and abs(float(decode(echo.param_value, echo.param_type, Encoding.BYTEWISE)) - value) < 1e-4
            ):
                return
        raise RuntimeError(f"PX4 did not take {name} = {value:g}")

    def set_stream(self, port: int, name: str, rate_hz: float) -> None:
        """`mavlink stream -u PORT -s NAME -r RATE` on the running instance (PX4's own shell command,
        through the px4-mavlink link run-sih.sh made in the work folder)."""
        assert self.workdir is not None
        cmd = [
            str(self.workdir / "bin" / "px4-mavlink"),
            "stream",
            "-u",
            str(port),
            "-s",
            name,
            "-r",
            f"{rate_hz:g}",
        ]
        subprocess.run(
            cmd,
            cwd=self.workdir,
            capture_output=True,
            timeout=10,
            check=False,
        )

    def quiet_streams(self) -> None:
        """Turn the high-rate telemetry down on both links (`QUIET_STREAMS`).

        At a speed factor of 10 the onboard link streams about a thousand
        messages a wall second and the GCS link several thousand: a Python
        reader on a shared core falls behind, the kernel drops datagrams, and
        a dropped mission item ends PX4's transfer (its 5 s protocol timeout
        is simulated time). What stays is what the companion and the flight
        recorder read: HEARTBEAT, MISSION_CURRENT, MISSION_ITEM_REACHED,
        HOME_POSITION, STATUSTEXT, SYS_STATUS and GLOBAL_POSITION_INT.
        """
        for link, port in (("gcs", 18570 + self.instance), ("onboard", 14580 + self.instance)):
            for name, rate in {**QUIET_STREAMS, "GLOBAL_POSITION_INT": TRACK_RATE_HZ[link]}.items():
                self.set_stream(port, name, rate)

    def wait_ready(self, timeout_s: float = 60.0) -> None:
        """Until the pre-arm checks pass (SYS_STATUS: the pre-arm check bit healthy)."""
        assert self.gcs is not None
        prearm = M.MAV_SYS_STATUS_PREARM_CHECK
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.gcs.recv("SYS_STATUS", 1.0)
            if (
                msg is not None and msg.onboard_control_sensors_health & prearm
            ):  # PX4 leaves it out of present
                return
            if self.process is not None and self.process.poll() is not None:
                raise RuntimeError(f"PX4 exited with {self.process.returncode}: see {self.log_path}")
        raise RuntimeError(f"PX4 not armable within {timeout_s:g} s (see {self.log_path})")

    def reboot(self, wait_ready: bool = True, timeout_s: float = 60.0) -> Px4Sitl:
        """Stop and start again in the same work folder, on the same instance: parameters read only at
        boot (MAV_x_FORWARD, MAV_x_MODE) take effect; mission, fence and parameters persist."""
        time.sleep(0.5)  # PX4 saves a changed parameter shortly after the change
        self._end_process()
        return self.start(wait_ready, timeout_s)

    def _end_process(self) -> None:
        if self.gcs is not None:
            self.gcs.close()
            self.gcs = None
        process.end_process_group(self.process)
        if self._log is not None:
            self._log.close()
            self._log = None

    def stop(self) -> None:
        """End the process (SIGTERM, then SIGKILL), release the instance, remove the work folder."""
        self._end_process()
        if self._lock is not None:
            self._lock.close()
            self._lock = None
        process.remove_workdir(self.workdir)
        self.workdir = None

    def __enter__(self) -> Px4Sitl:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()
