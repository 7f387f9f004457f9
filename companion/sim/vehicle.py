"""The simulated vehicle: a real MAVLink endpoint with ArduPilot's identity and habits.

    sim = SimVehicle(SimConfig(profile="plane"))
    await sim.start("udpin:127.0.0.1:14550")   # or "udpout:127.0.0.1:14540", "tcpin:..."
    sim.faults.drop_in = 0.2                    # flip fault switches while it runs
    fence = sim.fence                           # inspect stored plans
    track = await sim.fly_mission(dt=0.2, time_scale=50)
    await sim.stop()

It streams HEARTBEAT, SYS_STATUS, GLOBAL_POSITION_INT, HOME_POSITION,
EXTENDED_SYS_STATE and MISSION_CURRENT (with plan ids), answers
AUTOPILOT_VERSION (MISSION_INT capability), MAV_CMD_REQUEST_MESSAGE,
parameters and the mission protocol; arming, modes, MISSION_START and
DO_SET_MISSION_CURRENT, and AUTO flown as ArduCopter does, are
`companion.sim.flight_modes` (`sim.flight`).
"""

from __future__ import annotations

import asyncio
import math
import time
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.errors import InputError
from companion.geo.geodesy import GeoPoint
from companion.mavlink import extensions, param_codec
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem
from companion.mavlink.link import Link, Message
from companion.mavlink.signing import SigningConfig
from companion.mavlink.transport import open_transport, parse_url
from companion.sim import kinematics, nav
from companion.sim.faults import Faults, FaultyTransport
from companion.sim.flight_modes import FlightModes
from companion.sim.mission_server import MissionServer, MissionServerConfig
from companion.sim.params import ParamServer
from companion.sim.profiles import PROFILES, Profile

DEFAULT_HOME = GeoPoint(-35.363262, 149.165237, 584.0)  # ArduPilot SITL's CMAC

_CAPABILITIES = (
    mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
)


@dataclass
class SimConfig:
    profile: str = "plane"  # plane, plane-legacy, copter
    identity: str = "ardupilot"  # or "px4": PX4 heartbeat and byte-wise parameter encoding
    system_id: int = 1
    component_id: int = 1
    home: GeoPoint = DEFAULT_HOME
    stream_hz: float = 4.0
    stream_home: bool = True  # False: HOME_POSITION only on MAV_CMD_REQUEST_MESSAGE
    missions: MissionServerConfig = field(default_factory=MissionServerConfig)
    signing_key: bytes | None = None
    require_signing: bool = True  # with a key: refuse unsigned input
    seed: int | None = None  # the fault generator's seed


class SimVehicle:
    """A simulated ArduPilot vehicle, usable in-process from asyncio."""

    def __init__(self, config: SimConfig | None = None, faults: Faults | None = None) -> None:
        self.config = config or SimConfig()
        if self.config.profile not in PROFILES:
            raise InputError(
                f"sim profile {self.config.profile!r}: unknown; choose from {', '.join(PROFILES)}"
            )
        self.profile: Profile = PROFILES[self.config.profile]
        self.faults = faults or Faults()
        self.link: Link | None = None
        self.params: ParamServer | None = None
        self.missions: MissionServer | None = None
        self.state = kinematics.State()
        self.current_seq = 0
        self.auto = False
        self.track: list[kinematics.TrackPoint] = []
        self._tasks: list[asyncio.Task] = []
        self._boot = time.monotonic()
        self._preload: dict[int, list[MissionItem]] = {}
        self._param_overrides: dict[str, float] = {}
        self._peers: set[tuple[int, int]] = set()
        self.flight = FlightModes(self)  # arming, modes, AUTO with the mission re-read on every change

    # ---- identity ----

    @property
    def autopilot_id(self) -> int:
        return (
            mavlink.MAV_AUTOPILOT_PX4
            if self.config.identity == "px4"
            else mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
        )

    @property
    def home(self) -> GeoPoint:
        return self.config.home

    def home_item(self) -> MissionItem:
        h = self.config.home
        return MissionItem(
            seq=0,
            command=mavlink.MAV_CMD_NAV_WAYPOINT,
            frame=mavlink.MAV_FRAME_GLOBAL,
            lat_deg=h.lat_deg,
            lon_deg=h.lon_deg,
            alt_m=h.alt_m,
        )

    # ---- lifetime ----

    async def start(self, url: str = "udpin:127.0.0.1:14550") -> SimVehicle:
        """Open the endpoint and start answering and streaming."""
        inner = await open_transport(parse_url(url))
        transport = FaultyTransport(inner, self.faults, self.config.seed)
        signing = None
        if self.config.signing_key is not None:
            signing = SigningConfig(
                self.config.signing_key, accept_all_unsigned=not self.config.require_signing
            )
        self.link = Link(
            transport, system_id=self.config.system_id, component_id=self.config.component_id, signing=signing
        )
        encoding = param_codec.encoding_for(self.autopilot_id)
        self.params = ParamServer(self.link, self.profile.params, encoding)
        for name, value in self._param_overrides.items():
            self.params.set(name, value)
        self.missions = MissionServer(self.link, self.home_item, self.config.missions)
        for mission_type, items in self._preload.items():
            self.missions.set_items(mission_type, items)
        self.link.add_listener(self._on_message)
        self._tasks = [
            asyncio.create_task(self._stream(), name="sim-stream"),
            asyncio.create_task(self._tick(), name="sim-tick"),
        ]
        return self

    async def stop(self) -> None:
        await self.flight.stop()
        for task in self._tasks:
            task.cancel()
        for task in self._tasks:
            try:
                await task
            except asyncio.CancelledError:
                pass
        self._tasks = []
        if self.link is not None:
            await self.link.close()

    async def __aenter__(self) -> SimVehicle:
        return self

    async def __aexit__(self, *exc) -> None:
        await self.stop()

    @property
    def address(self) -> tuple[str, int] | None:
        """The bound (host, port) of a listening endpoint."""
        return self.link.local_address if self.link is not None else None

    # ---- inspection and setup ----

    def _plan(self, mission_type: int) -> list[MissionItem]:
        if self.missions is None:
            return list(self._preload.get(mission_type, []))
        return self.missions.items(mission_type)

    @property
    def mission(self) -> list[MissionItem]:
        """The stored mission as a download returns it (seq 0 is home)."""
        return self._plan(MISSION)

    @property
    def fence(self) -> list[MissionItem]:
        return self._plan(FENCE)

    @property
    def rally(self) -> list[MissionItem]:
        return self._plan(RALLY)

    def set_plan(self, mission_type: int, items: list[MissionItem]) -> None:
        """Store a plan directly (before or after start), as if a ground station had uploaded it."""
        if self.missions is None:
            self._preload[mission_type] = list(items)
        else:
            self.missions.set_items(mission_type, items)

    def param(self, name: str) -> int | float:
        if self.params is None:
            return dict((n, v) for n, v, _ in self.profile.params)[name]
        return self.params.values()[name]

    def set_param(self, name: str, value: float) -> None:
        if self.params is None:
            self._param_overrides[name] = value
        else:
            self.params.set(name, value)

    def limits(self) -> kinematics.Limits:
        values = (
            self.params.values() if self.params is not None else {n: v for n, v, _ in self.profile.params}
        )
        return self.profile.limits(values)

    # ---- flying ----

    def fly_now(self, dt: float = 0.2) -> list[kinematics.TrackPoint]:
        """The whole stored mission flown in simulated time at once (no sockets, no waiting)."""
        return kinematics.to_track(nav.fly_states(self.mission, self.home, self.limits(), dt), self.home)

    async def fly_mission(
        self, dt: float = 0.2, time_scale: float = 20.0, max_time_s: float = 7200.0
    ) -> list[kinematics.TrackPoint]:
        """Fly the stored mission in AUTO, `time_scale` times faster than real time, streaming position.

        The mission is read once at the start; the flown track is recorded in
        `self.track` (and returned).
        """
        states = nav.fly_states(self.mission, self.home, self.limits(), dt, self.state, max_time_s)
        self.auto = True
        flown: list[tuple[kinematics.State, int]] = states[:1]
        try:
            for state, seq in states[1:]:
                self.state = state
                self.current_seq = seq
                flown.append((state, seq))
                await asyncio.sleep(dt / time_scale if time_scale > 0 else 0)
        finally:
            self.auto = False
            self.track = kinematics.to_track(flown, self.home)
        return self.track

    # ---- MAVLink ----

    def _target_ok(self, msg: Message) -> bool:
        return getattr(msg, "target_system", 0) in (0, self.config.system_id)

    def _on_message(self, msg: Message) -> None:
        assert self.params is not None and self.missions is not None and self.link is not None
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if sender not in self._peers:  # answer a new peer at once rather than at the next 1 Hz beat
            self._peers.add(sender)
            self.link.send(self._heartbeat())
        self.params.handle(msg)
        self.missions.handle(msg)
        if msg.get_type() == "COMMAND_LONG" and self._target_ok(msg):
            self._on_command(msg)
        elif msg.get_type() == "SET_MODE" and self._target_ok(msg):
            self.flight.on_set_mode(msg)

    def _on_command(self, msg: Message) -> None:
        assert self.link is not None
        result = mavlink.MAV_RESULT_ACCEPTED
        send_after = None
        if msg.command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            send_after = int(msg.param1)
            if self._message(send_after) is None:
                result, send_after = mavlink.MAV_RESULT_UNSUPPORTED, None
        elif msg.command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            send_after = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        elif msg.command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            pass
        elif (flight_result := self.flight.on_command(msg)) is not None:
            result = flight_result
        else:
            result = mavlink.MAV_RESULT_UNSUPPORTED
        self.link.send(
            self.link.mav.command_ack_encode(
                msg.command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
            )
        )
        if send_after is not None:
            self._send_message(send_after)

    def _message(self, msg_id: int):
        assert self.link is not None
        mav = self.link.mav
        lat, lon, alt = self.position()
        h = self.config.home
        boot_ms = int((time.monotonic() - self._boot) * 1000) & 0xFFFFFFFF
        speed = self.state.speed_mps if self.auto else 0.0
        if msg_id == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            hdg = math.degrees(self.state.heading_rad) % 360
            return mav.global_position_int_encode(
                boot_ms,
                round(lat * 1e7),
                round(lon * 1e7),
                round(alt * 1000),
                round((alt - h.alt_m) * 1000),
                round(speed * math.cos(self.state.heading_rad) * 100),
                round(speed * math.sin(self.state.heading_rad) * 100),
                0,
                round(hdg * 100) % 36000,
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_HOME_POSITION:
            return mav.home_position_encode(
                round(h.lat_deg * 1e7),
                round(h.lon_deg * 1e7),
                round(h.alt_m * 1000),
                0,
                0,
                0,
                [1, 0, 0, 0],
                0,
                0,
                0,
                int(time.time() * 1e6),
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return mav.autopilot_version_encode(
                _CAPABILITIES,
                (4 << 24) | (5 << 16) | (0 << 8) | 255,
                0,
                0,
                0,
                [0] * 8,
                [0] * 8,
                [0] * 8,
                0x1209,
                0x5740,
                1,
            )
        if msg_id == mavlink.MAVLINK_MSG_ID_SYS_STATUS:
            sensors = 0x3FFFFF
            return mav.sys_status_encode(sensors, sensors, sensors, 100, 12600, 100, 90, 0, 0, 0, 0, 0, 0)
        if msg_id == mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            if not self.flight.send_extended_sys_state:
                return None
            return mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED, self.flight.landed_state())
        if msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            return mav.mission_current_encode(
                self.current_seq,
                len(self.mission),
                mavlink.MISSION_STATE_ACTIVE if self.auto else mavlink.MISSION_STATE_NOT_STARTED,
                0,
            )
        return None

    def _send_message(self, msg_id: int) -> None:
        assert self.link is not None and self.missions is not None
        msg = self._message(msg_id)
        if msg is None:
            return
        if msg_id == mavlink.MAVLINK_MSG_ID_MISSION_CURRENT:
            ids = self.missions.ids
            self.link.send(
                msg,
                [
                    (extensions.CURRENT_MISSION_ID, ids[MISSION]),
                    (extensions.CURRENT_FENCE_ID, ids[FENCE]),
                    (extensions.CURRENT_RALLY_ID, ids[RALLY]),
                ],
            )
        else:
            self.link.send(msg)

    def position(self) -> tuple[float, float, float]:
        """The vehicle's lat, lon (degrees), alt AMSL (metres) now."""
        s = self.state
        if s.east_m == 0 and s.north_m == 0 and s.up_m == 0:
            h = self.config.home
            return h.lat_deg, h.lon_deg, h.alt_m
        p = kinematics.to_track([(s, -1)], self.home)[0]
        return p.lat_deg, p.lon_deg, p.alt_m

    def _heartbeat(self) -> Message:
        assert self.link is not None
        mode, custom, status = self.flight.heartbeat_fields()
        if self.auto:  # flying (fly_mission, or AUTO): armed in AUTO
            mode |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED | mavlink.MAV_MODE_FLAG_AUTO_ENABLED
            custom, status = self.profile.custom_mode_auto, mavlink.MAV_STATE_ACTIVE
        return self.link.mav.heartbeat_encode(self.profile.mav_type, self.autopilot_id, mode, custom, status)

    async def _stream(self) -> None:
        assert self.link is not None
        period = 1.0 / self.config.stream_hz
        tick = 0
        per_second = max(1, round(self.config.stream_hz))
        while True:
            if tick % per_second == 0:
                self.link.send(self._heartbeat())
                self._send_message(mavlink.MAVLINK_MSG_ID_SYS_STATUS)
                self._send_message(mavlink.MAVLINK_MSG_ID_MISSION_CURRENT)
                self._send_message(mavlink.MAVLINK_MSG_ID_EXTENDED_SYS_STATE)
                if self.config.stream_home:
                    self._send_message(mavlink.MAVLINK_MSG_ID_HOME_POSITION)
            self._send_message(mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT)
            tick += 1
            await asyncio.sleep(period)

    async def _tick(self) -> None:
        assert self.missions is not None
        while True:
            self.missions.tick()
            await asyncio.sleep(min(0.05, self.config.missions.rerequest_s / 4))

    def send_statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_INFO) -> None:
        assert self.link is not None
        self.link.send(self.link.mav.statustext_encode(severity, text.encode()[:50].ljust(50, b"\0")))
