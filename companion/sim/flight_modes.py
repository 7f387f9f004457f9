"""The simulated vehicle's arming, flight modes and AUTO, with ArduPilot's habits (`FlightModes`).

- MAV_CMD_COMPONENT_ARM_DISARM: arms on the ground; disarms on the ground,
  or in the air only when forced (param2 21196), as ArduPilot does (the
  vehicle then drops where it is);
- SET_MODE and MAV_CMD_DO_SET_MODE (custom mode, ArduCopter's or ArduPlane's
  numbers); AUTO while armed and airborne flies the mission on at once;
- MAV_CMD_MISSION_START: armed, it switches to AUTO and takes off into the
  mission (from item 1, or the current item when it is past 1);
- MAV_CMD_DO_SET_MISSION_CURRENT: the current item; in AUTO it is flown at once;
- a mission changed while AUTO flies it restarts the current command at the
  same index from where the vehicle is (ArduCopter's `mode_auto` re-reading
  the mission; ArduPilot writes an upload in place), so the vehicle flies
  whatever item now has that index: the mission is re-read at every change;
- the end of the mission: after a LAND (a copter: after an RTL) the vehicle
  is on the ground and disarms; otherwise it holds where it is;
- RTL mode (the operator's switch, a failsafe) flies straight home from
  where the vehicle is, as the mission's RTL item does (nav.rtl_home).

HEARTBEAT (armed flag, custom mode, MAV_STATE) and EXTENDED_SYS_STATE (landed
state) come from here. Flying uses the model of `companion.sim.kinematics`
in scaled real time (`time_scale`), the flown track in `track`.
"""

from __future__ import annotations

import asyncio
from dataclasses import replace
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import MISSION, MissionItem
from companion.mavlink.link import Message
from companion.sim import kinematics, nav
from companion.sim.mission_server import MissionServer
from companion.sim.profiles import Profile


class SimVehicle(Protocol):
    """What flying needs of `companion.sim.vehicle.SimVehicle` (no import: it owns a FlightModes)."""

    state: kinematics.State
    current_seq: int
    auto: bool
    profile: Profile
    missions: MissionServer | None

    @property
    def mission(self) -> list[MissionItem]: ...

    @property
    def home(self) -> GeoPoint: ...

    def limits(self) -> kinematics.Limits: ...


FORCE_DISARM = 21196  # param2 of MAV_CMD_COMPONENT_ARM_DISARM that disarms in the air
ON_GROUND_M = 0.5  # below this height above home, with no flight going on, the vehicle is landed
COPTER_MANUAL, PLANE_MANUAL = 0, 0  # STABILIZE, MANUAL: the mode after boot


class FlightModes:
    """Armed state, mode and the AUTO flight of one `SimVehicle`."""

    def __init__(self, sim: SimVehicle, time_scale: float = 20.0, dt: float = 0.2) -> None:
        self.sim = sim
        self.time_scale = time_scale
        self.dt = dt
        self.armed = False
        self.custom_mode = 0
        self.send_extended_sys_state = True  # False: as an autopilot that does not send it
        self.deny: set[int] = set()  # commands answered MAV_RESULT_DENIED (a test's fault switch)
        self.track: list[kinematics.TrackPoint] = []  # every state flown in AUTO, in order
        self.restarts: list[tuple[float, int]] = []  # (sim time, seq) each time a command was (re)started
        self.landed_seq: int | None = None
        self._task: asyncio.Task | None = None
        self._restart = asyncio.Event()
        self._flying = False

    # ---- state ----

    @property
    def auto_mode(self) -> int:
        return self.sim.profile.custom_mode_auto

    @property
    def in_auto(self) -> bool:
        return self.custom_mode == self.auto_mode

    @property
    def in_rtl(self) -> bool:
        return self.custom_mode == self.sim.profile.custom_mode_rtl

    @property
    def on_ground(self) -> bool:
        return not self._flying and self.sim.state.up_m < ON_GROUND_M

    def landed_state(self) -> int:
        if self.on_ground:
            return mavlink.MAV_LANDED_STATE_ON_GROUND
        return mavlink.MAV_LANDED_STATE_IN_AIR

    def heartbeat_fields(self) -> tuple[int, int, int]:
        """base_mode, custom_mode, system_status."""
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self.in_auto:
            base |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
        status = mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY
        return base, self.custom_mode, status

    # ---- commands ----

    def on_command(self, msg: Message) -> int | None:
        """The MAV_RESULT for a command handled here, None for any other command."""
        cmd = msg.command
        if cmd in self.deny:
            return mavlink.MAV_RESULT_DENIED
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self.arm() if msg.param1 >= 0.5 else self.disarm(force=round(msg.param2) == FORCE_DISARM)
        if cmd == mavlink.MAV_CMD_DO_SET_MODE:
            if not int(msg.param1) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return mavlink.MAV_RESULT_UNSUPPORTED
            return self.set_mode(int(msg.param2))
        if cmd == mavlink.MAV_CMD_MISSION_START:
            return self.mission_start()
        if cmd == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            return self.set_current(int(msg.param1))
        return None

    def on_set_mode(self, msg: Message) -> None:
        """SET_MODE (the old message; no answer but the next HEARTBEAT)."""
        if int(msg.base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            self.set_mode(int(msg.custom_mode))

    def arm(self) -> int:
        if not self.armed:
            self.armed = True
            self._maybe_fly()
        return mavlink.MAV_RESULT_ACCEPTED

    def disarm(self, force: bool = False) -> int:
        if not self.on_ground and not force:
            return mavlink.MAV_RESULT_FAILED  # ArduPilot: "disarm: in the air"
        self.armed = False
        self._stop_flying()
        if self.sim.state.up_m > 0:  # forced in the air: it falls where it is
            self.sim.state = replace(self.sim.state, up_m=0.0)
        self.sim.auto = False
        return mavlink.MAV_RESULT_ACCEPTED

    def set_mode(self, custom_mode: int) -> int:
        was_auto, was_rtl = self.in_auto, self.in_rtl
        self.custom_mode = custom_mode
        if (was_auto and not self.in_auto) or (was_rtl and not self.in_rtl):
            self._stop_flying()  # the new mode holds where the vehicle is (LOITER, BRAKE, GUIDED)
        if self.in_auto and not self.on_ground:
            self._maybe_fly()
        elif self.in_rtl and not was_rtl and self.armed and not self.on_ground:
            self._flying = True
            self._task = asyncio.get_running_loop().create_task(self._fly_home(), name="sim-rtl")
        return mavlink.MAV_RESULT_ACCEPTED

    def mission_start(self) -> int:
        if not self.armed or len(self.sim.mission) < 2:
            return mavlink.MAV_RESULT_DENIED
        self.custom_mode = self.auto_mode
        if self.sim.current_seq < 1:
            self.sim.current_seq = 1
        self._maybe_fly(force=True)
        return mavlink.MAV_RESULT_ACCEPTED

    def set_current(self, seq: int) -> int:
        if not 1 <= seq < len(self.sim.mission):
            return mavlink.MAV_RESULT_DENIED
        self.sim.current_seq = seq
        if self._task is not None:
            self._restart.set()
        elif self.armed and self.in_auto and not self.on_ground:
            self._maybe_fly()
        return mavlink.MAV_RESULT_ACCEPTED

    # ---- flying ----

    def land_here(self) -> None:
        """Put the vehicle on the ground where it is (a test's shortcut for a landing)."""
        self._stop_flying()
        self.sim.state = replace(self.sim.state, up_m=0.0)
        self.sim.auto = False

    def _maybe_fly(self, force: bool = False) -> None:
        if not (self.armed and self.in_auto) or self._task is not None:
            return
        if self.on_ground and not force:
            return
        if self.sim.current_seq < 1:
            self.sim.current_seq = 1
        self._flying = True
        self._task = asyncio.get_running_loop().create_task(self._fly(), name="sim-auto")

    def _stop_flying(self) -> None:
        self._flying = False
        if self._task is not None:
            self._task.cancel()
            self._task = None
        self.sim.auto = False

    async def stop(self) -> None:
        task, self._task = self._task, None
        self._flying = False
        if task is not None:
            task.cancel()
            try:
                await task
            except asyncio.CancelledError:
                pass

    def _states_from(self, mission: list[MissionItem], seq: int) -> list[tuple[kinematics.State, int]]:
        """The model's states flying `mission` from item `seq` on, from where the vehicle is."""
        rest = mission[:1] + [it for it in mission[1:] if it.seq >= seq]
        sim, start = self.sim, self.sim.state
        limits = sim.limits()
        return nav.fly_states(rest, sim.home, limits, self.dt, start, start.t_s + 7200.0)

    async def _fly(self) -> None:
        sim = self.sim
        assert sim.missions is not None
        sim.auto = True
        try:
            while True:
                mission_id = sim.missions.ids[MISSION]
                mission = sim.mission
                seq = min(sim.current_seq, len(mission) - 1)
                sim.current_seq = seq
                self.restarts.append((sim.state.t_s, seq))
                self._restart.clear()
                states = self._states_from(mission, seq)
                changed = False
                for state, target in states[1:]:
                    sim.state = state
                    if target >= 0:
                        sim.current_seq = target
                    self.track.extend(kinematics.to_track([(state, sim.current_seq)], sim.home))
                    await asyncio.sleep(self.dt / self.time_scale if self.time_scale > 0 else 0)
                    if self._restart.is_set() or sim.missions.ids[MISSION] != mission_id:
                        changed = True  # ArduCopter: the current command restarts at the same index
                        break
                if changed:
                    continue
                last = mission[-1] if mission else None
                lands = (mavlink.MAV_CMD_NAV_LAND, mavlink.MAV_CMD_NAV_VTOL_LAND)
                if last is not None and (
                    last.command in lands
                    or (
                        last.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH and sim.limits().kind == "copter"
                    )
                ):
                    self._landed(last.seq)
                else:
                    self._flying = True  # holds at the last item, still in the air
                break
        finally:
            self._forget_task()

    def _landed(self, seq: int | None) -> None:
        self.sim.state = replace(self.sim.state, up_m=0.0)
        self._flying = False
        self.armed = False
        self.landed_seq = seq

    async def _fly_home(self) -> None:
        """RTL mode: straight home from where the vehicle is; a copter lands and disarms there."""
        sim = self.sim
        limits = sim.limits()
        start = sim.state
        home_items = nav.rtl_home(-1, start.up_m, limits)
        try:
            for state, _ in kinematics.fly_nav(home_items, limits, self.dt, start, start.t_s + 7200.0)[1:]:
                sim.state = state
                self.track.extend(kinematics.to_track([(state, sim.current_seq)], sim.home))
                await asyncio.sleep(self.dt / self.time_scale if self.time_scale > 0 else 0)
            if limits.kind == "copter":
                self._landed(None)
        finally:
            self._forget_task()

    def _forget_task(self) -> None:
        """A flight that ends forgets itself, not the flight a mode change has started since."""
        if self._task is asyncio.current_task():
            self._task = None
            self.sim.auto = False
