"""What an autopilot keeps of a mission, fence or rally item, and a read-back comparison that knows it.

Autopilots store items packed and read them back normalised (ArduPilot's
AP_Mission packs every command into 15 bytes; PX4 keeps a `mission_item_s`),
so a byte-for-byte read-back comparison fails on any ordinary upload.  This
module models the packing per autopilot and command, on the wire values of
MISSION_ITEM_INT (frame, param1..4, x, y as ints, z), so that "differs" means
the vehicle really holds something other than what was sent.

Sources: ArduPilot master 2025 (libraries/AP_Mission/AP_Mission.cpp
`mavlink_int_to_mission_cmd` / `mission_cmd_to_mavlink_int`,
GCS_MAVLink/MissionItemProtocol_Fence.cpp, _Rally.cpp), PX4 main
(src/modules/mavlink/mavlink_mission.cpp), confirmed on ArduCopter/ArduPlane
4.7.0-dev and PX4 SITL (observed_*.txt).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.mavlink.heartbeat import Autopilot, Flavour
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem

C = mav
Enc = Callable[[float], float]

# ---------------------------------------------------------------- encodings


def _f32(v: float) -> float:
    """float32, the width every autopilot stores a float param in."""
    return float(np.float32(v))


def _cint(v: float, bits: int, signed: bool) -> int:
    """C's float -> (u)intN_t on x86-64: truncate toward zero, then keep the low N bits."""
    if not math.isfinite(v):
        return 0
    t = int(math.trunc(_f32(v))) & ((1 << bits) - 1)
    return t - (1 << bits) if signed and t >= 1 << (bits - 1) else t


def _u8(v: float) -> float:
    return float(_cint(v, 8, False))


def _i8(v: float) -> float:
    return float(_cint(v, 8, True))


def _u16(v: float) -> float:
    return float(_cint(v, 16, False))


def _i16(v: float) -> float:
    return float(_cint(v, 16, True))


def _zero(v: float) -> float:
    return 0.0


def _gt0(v: float) -> float:
    return 1.0 if v > 0 else 0.0  # stored as a flag bit


def _pm1(v: float) -> float:
    return -1.0 if v < 0 else 1.0  # only the direction bit survives


def _u8cap(v: float) -> float:
    return float(min(255, _cint(v, 16, False)))  # plane WP: MIN(0xFF, uint16)


def _signed_u16(v: float) -> float:
    return math.copysign(_u16(abs(v)), -1.0 if v < 0 else 1.0) if v else 0.0


def _cm100(v: float) -> float:
    """Metres kept as uint16 cm (float32 arithmetic as in AP_Mission)."""
    cm = _cint(float(np.float32(v) * np.float32(100)), 16, False)
    return float(np.float32(cm) / np.float32(100))


def _yaw360(v: float) -> float:
    """PX4 keeps yaw as wrap_2pi(radians(p4)) and returns degrees: [0, 360), NaN stays NaN."""
    if math.isnan(v):
        return v
    d = math.fmod(_f32(v), 360.0)
    return _f32(d + 360.0 if d < 0 else d) % 360.0


def _turns_radius(v: float) -> float:
    """LOITER_TURNS radius: 8 bits of metres, or of 10 m above 255 m (type_specific_bit_0)."""
    a = abs(_f32(v))
    r = float(_cint(a, 8, False)) if a <= 255 else 10.0 * _cint(min(255.0, a * _f32(0.1)), 8, False)
    return -r if v < 0 else r


def _turns(v: float) -> float:
    return float(_cint(min(255.0, _f32(v)), 16, False) & 0xFF)


def _p16(v: float) -> float:
    """PX4 polygon vertex count: (uint16_t)(p1 + 0.5)."""
    return _u16(_f32(v) + 0.5)


K, Z = _f32, _zero  # kept as float32 / dropped (reads back 0)


@dataclass(frozen=True)
class Rule:
    """How one command is kept: an encoder per param, and whether x/y/z are a location."""

    params: tuple[Enc, Enc, Enc, Enc]
    location: bool = False  # x/y lat/lon ints, z altitude
    xy: tuple[Enc, Enc] | None = None  # x/y kept as raw values (DIGICAM), else zeroed when not a location
    z: Enc | None = None  # z encoder when not a location (None: zeroed)


def _r(p1: Enc = Z, p2: Enc = Z, p3: Enc = Z, p4: Enc = Z, **kw) -> Rule:
    return Rule((p1, p2, p3, p4), **kw)


# ---------------------------------------------------------------- ArduPilot (AP_Mission)
_AP_COMMON: dict[int, Rule] = {
    C.MAV_CMD_NAV_WAYPOINT: _r(_u16, location=True),  # copter/rover/sub: p1 delay only
    C.MAV_CMD_NAV_LOITER_UNLIM: _r(p3=_signed_u16, location=True),
    C.MAV_CMD_NAV_LOITER_TURNS: _r(_turns, Z, _turns_radius, _gt0, location=True),
    C.MAV_CMD_NAV_LOITER_TIME: _r(_u16, Z, _pm1, _gt0, location=True),  # radius dropped, direction kept
    C.MAV_CMD_NAV_RETURN_TO_LAUNCH: _r(),
    C.MAV_CMD_NAV_LAND: _r(_u16, Z, Z, _pm1, location=True),
    C.MAV_CMD_NAV_TAKEOFF: _r(_u16, location=True),
    C.MAV_CMD_NAV_CONTINUE_AND_CHANGE_ALT: _r(_u16, location=True),
    C.MAV_CMD_NAV_LOITER_TO_ALT: _r(Z, _signed_u16, Z, _gt0, location=True),
    C.MAV_CMD_NAV_SPLINE_WAYPOINT: _r(_u16, location=True),
    C.MAV_CMD_NAV_GUIDED_ENABLE: _r(_u16, location=True),
    C.MAV_CMD_NAV_DELAY: _r(K, _i8, _i8, _i8),
    C.MAV_CMD_NAV_ALTITUDE_WAIT: _r(K, K, _u8),
    C.MAV_CMD_NAV_VTOL_TAKEOFF: _r(location=True),
    C.MAV_CMD_NAV_VTOL_LAND: _r(_u16, location=True),
    C.MAV_CMD_NAV_PAYLOAD_PLACE: _r(_cm100, location=True),
    C.MAV_CMD_NAV_SET_YAW_SPEED: _r(K, K, _u8),
    C.MAV_CMD_CONDITION_DELAY: _r(K),
    C.MAV_CMD_CONDITION_DISTANCE: _r(K),
    C.MAV_CMD_CONDITION_YAW: _r(K, K, _i8, _u8),
    C.MAV_CMD_DO_JUMP: _r(_u16, _i16),
    C.MAV_CMD_DO_CHANGE_SPEED: _r(_u8, K, K),
    C.MAV_CMD_DO_SET_HOME: _r(_u16, location=True),
    C.MAV_CMD_DO_SET_RELAY: _r(_u8, _u8),
    C.MAV_CMD_DO_REPEAT_RELAY: _r(_u8, _i16, K),
    C.MAV_CMD_DO_SET_SERVO: _r(_u8, _u16),
    C.MAV_CMD_DO_REPEAT_SERVO: _r(_u8, _u16, _i16, K),
    C.MAV_CMD_DO_LAND_START: _r(location=True),
    C.MAV_CMD_DO_GO_AROUND: _r(location=True),
    C.MAV_CMD_DO_SET_ROI: _r(_u16, location=True),
    C.MAV_CMD_DO_DIGICAM_CONFIGURE: _r(_u8, _u16, _u8, _u16, xy=(_u8, _u8), z=K),
    C.MAV_CMD_DO_DIGICAM_CONTROL: _r(_u8, _u8, _i8, _u8, xy=(_u8, _u8)),
    C.MAV_CMD_DO_MOUNT_CONTROL: _r(K, K, K, z=lambda v: 2.0),  # z reads back MAV_MOUNT_MODE 2
    C.MAV_CMD_DO_SET_CAM_TRIGG_DIST: _r(K, Z, _u8),
    C.MAV_CMD_DO_FENCE_ENABLE: _r(_u16),
    C.MAV_CMD_DO_PARACHUTE: _r(_u16),
    C.MAV_CMD_DO_INVERTED_FLIGHT: _r(_u16),
    C.MAV_CMD_DO_GRIPPER: _r(_u8, _u8),
    C.MAV_CMD_DO_GUIDED_LIMITS: _r(_u16, K, K, K),
    C.MAV_CMD_DO_AUTOTUNE_ENABLE: _r(_u16),
    C.MAV_CMD_DO_VTOL_TRANSITION: _r(_u8),
    C.MAV_CMD_DO_SET_REVERSE: _r(_u16),
    C.MAV_CMD_DO_ENGINE_CONTROL: _r(_gt0, _gt0, _cm100),
    C.MAV_CMD_DO_WINCH: _r(_u8, _u8, K, K),
    C.MAV_CMD_DO_SET_RESUME_REPEAT_DIST: _r(_u16),
    C.MAV_CMD_DO_SPRAYER: _r(_u16),
    C.MAV_CMD_DO_AUX_FUNCTION: _r(_u16, _u8),
    C.MAV_CMD_DO_SEND_SCRIPT_MESSAGE: _r(_u16, K, K, K),
    C.MAV_CMD_DO_PAUSE_CONTINUE: _r(_u16),
}
# ArduPlane packs acceptance radius (p2) and pass-by (p3) into p1's two bytes; no hold time.
_AP_PLANE = {**_AP_COMMON, C.MAV_CMD_NAV_WAYPOINT: _r(Z, _u8cap, _u8cap, location=True)}
_AP_PLANE.pop(C.MAV_CMD_NAV_SPLINE_WAYPOINT)  # "case SPLINE: return MAV_MISSION_UNSUPPORTED" on Plane
# Not in the table: AP_Mission's default branch refuses it; we still compare p1 as its generic uint16.
_AP_UNKNOWN = _r(_u16)

_AP_FENCE: dict[int, Rule] = {
    C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: _r(_u8, location=True),
    C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: _r(_u8, location=True),
    C.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: _r(K, location=True),
    C.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: _r(K, location=True),
    C.MAV_CMD_NAV_FENCE_RETURN_POINT: _r(location=True),
}
_AP_RALLY = {C.MAV_CMD_NAV_RALLY_POINT: _r(location=True)}

# ---------------------------------------------------------------- PX4 (mavlink_mission.cpp)
_PX4_GLOBAL: dict[int, Rule] = {  # position commands, accepted in frames 0/3/5/6 only
    C.MAV_CMD_NAV_WAYPOINT: _r(K, K, Z, _yaw360, location=True),
    C.MAV_CMD_NAV_LOITER_UNLIM: _r(Z, Z, K, _yaw360, location=True),
    C.MAV_CMD_NAV_LOITER_TIME: _r(K, _gt0, K, _gt0, location=True),
    C.MAV_CMD_NAV_LAND: _r(Z, K, Z, _yaw360, location=True),
    C.MAV_CMD_NAV_TAKEOFF: _r(Z, Z, Z, _yaw360, location=True),
    C.MAV_CMD_NAV_LOITER_TO_ALT: _r(_gt0, K, Z, _gt0, location=True),
    C.MAV_CMD_DO_SET_ROI: _r(location=True),
    C.MAV_CMD_DO_SET_ROI_LOCATION: _r(location=True),
    C.MAV_CMD_NAV_VTOL_TAKEOFF: _r(Z, Z, Z, _yaw360, location=True),
    C.MAV_CMD_NAV_VTOL_LAND: _r(Z, Z, Z, _yaw360, location=True),
    C.MAV_CMD_CONDITION_GATE: _r(location=True),
}
_PX4_ALL = _r(K, K, K, K, xy=(K, K), z=K)  # frame MISSION: params[0..6] kept as float32
_PX4_MISSION_FRAME: dict[int, Rule] = {
    c: _PX4_ALL
    for c in (
        C.MAV_CMD_DO_CHANGE_SPEED,
        C.MAV_CMD_DO_SET_HOME,
        C.MAV_CMD_DO_LAND_START,
        C.MAV_CMD_DO_TRIGGER_CONTROL,
        C.MAV_CMD_DO_DIGICAM_CONTROL,
        C.MAV_CMD_DO_MOUNT_CONFIGURE,
        C.MAV_CMD_DO_MOUNT_CONTROL,
        C.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW,
        C.MAV_CMD_SET_CAMERA_FOCUS,
        C.MAV_CMD_DO_GIMBAL_MANAGER_CONFIGURE,
        C.MAV_CMD_IMAGE_START_CAPTURE,
        C.MAV_CMD_IMAGE_STOP_CAPTURE,
        C.MAV_CMD_VIDEO_START_CAPTURE,
        C.MAV_CMD_VIDEO_STOP_CAPTURE,
        C.MAV_CMD_DO_CONTROL_VIDEO,
        C.MAV_CMD_DO_SET_CAM_TRIGG_DIST,
        C.MAV_CMD_OBLIQUE_SURVEY,
        C.MAV_CMD_DO_SET_CAM_TRIGG_INTERVAL,
        C.MAV_CMD_SET_CAMERA_MODE,
        C.MAV_CMD_SET_CAMERA_SOURCE,
        C.MAV_CMD_DO_VTOL_TRANSITION,
        C.MAV_CMD_NAV_DELAY,
        C.MAV_CMD_NAV_RETURN_TO_LAUNCH,
        C.MAV_CMD_DO_SET_ROI_WPNEXT_OFFSET,
        C.MAV_CMD_DO_SET_ROI_NONE,
        C.MAV_CMD_CONDITION_DELAY,
        C.MAV_CMD_CONDITION_DISTANCE,
        C.MAV_CMD_DO_SET_ACTUATOR,
        C.MAV_CMD_DO_WINCH,
        C.MAV_CMD_DO_GRIPPER,
        C.MAV_CMD_DO_SET_ROI,
        C.MAV_CMD_DO_AUTOTUNE_ENABLE,
    )
}  # AUTOTUNE_ENABLE: observed accepted on the 2026 build
_PX4_MISSION_FRAME[C.MAV_CMD_DO_JUMP] = _r(_i16, _u16, K, K, xy=(K, K), z=K)
_PX4_FENCE: dict[int, Rule] = {
    C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION: _r(_p16, location=True),
    C.MAV_CMD_NAV_FENCE_POLYGON_VERTEX_EXCLUSION: _r(_p16, location=True),
    C.MAV_CMD_NAV_FENCE_CIRCLE_INCLUSION: _r(K, location=True),
    C.MAV_CMD_NAV_FENCE_CIRCLE_EXCLUSION: _r(K, location=True),
    C.MAV_CMD_NAV_FENCE_RETURN_POINT: _r(location=True),
}
_PX4_RALLY = {C.MAV_CMD_NAV_RALLY_POINT: _r(location=True)}

# ---------------------------------------------------------------- rules


class Vehicle(Enum):
    """Which packing branch applies: AP_Mission differs for ArduPlane (APM_BUILD_ArduPlane)."""

    AP_PLANE = "arduplane"
    AP_OTHER = "ardupilot"  # Copter, Rover, Sub, Tracker: the #else branch
    PX4 = "px4"


# ArduPlane (and QuadPlane, which reports a VTOL type) runs the APM_BUILD_ArduPlane branch.
_PLANE_TYPES = {v for k, v in vars(C).items() if k.startswith("MAV_TYPE_VTOL_")} | {C.MAV_TYPE_FIXED_WING}
F_GLOBAL, F_MISSION, F_REL, F_GLOBAL_INT, F_REL_INT, F_TERRAIN, F_TERRAIN_INT = 0, 2, 3, 5, 6, 10, 11
_SAME_FRAME = {F_GLOBAL_INT: F_GLOBAL, F_REL_INT: F_REL, F_TERRAIN_INT: F_TERRAIN}  # INT or not: same frame


@dataclass(frozen=True)
class StorageRules:
    """What one autopilot keeps of one mission type."""

    vehicle: Vehicle
    mission_type: int
    table: dict[int, Rule]
    has_home: bool  # ArduPilot mission seq 0 is home: never compared

    @property
    def ardupilot(self) -> bool:
        return self.vehicle is not Vehicle.PX4


def rules_for(autopilot: Autopilot, mission_type: int) -> StorageRules:
    """Rules for this autopilot (flavour + MAV_TYPE) and MAV_MISSION_TYPE."""
    mt = int(mission_type)
    if autopilot.flavour is Flavour.PX4:
        table = {MISSION: {**_PX4_MISSION_FRAME, **_PX4_GLOBAL}, FENCE: _PX4_FENCE, RALLY: _PX4_RALLY}[mt]
        return StorageRules(Vehicle.PX4, mt, table, has_home=False)
    if autopilot.flavour is not Flavour.ARDUPILOT:
        raise ValueError(f"no storage rules for autopilot {autopilot.autopilot}")
    plane = autopilot.vehicle_type in _PLANE_TYPES
    table = {MISSION: _AP_PLANE if plane else _AP_COMMON, FENCE: _AP_FENCE, RALLY: _AP_RALLY}[mt]
    return StorageRules(Vehicle.AP_PLANE if plane else Vehicle.AP_OTHER, mt, table, has_home=(mt == MISSION))


def supported(item: MissionItem, rules: StorageRules, mission_len: int | None = None) -> str | None:
    """Why the autopilot would refuse this item (the whole upload fails), or None.

    With `mission_len` (items sent, ArduPilot's home included) a DO_JUMP to a
    missing item is caught too: ArduPilot answers MAV_MISSION_ERROR.
    """
    name = _name(item.command)
    rule = rules.table.get(item.command)
    if (
        rules.ardupilot
        and mission_len is not None
        and item.command == C.MAV_CMD_DO_JUMP
        and not 1 <= _u16(item.params[0]) < mission_len
    ):
        return f"ArduPilot refuses DO_JUMP to item {item.params[0]:g} of {mission_len}: ERROR"
    if rules.vehicle is Vehicle.PX4:
        if (
            rules.mission_type == MISSION
            and item.command in _PX4_MISSION_FRAME
            and item.command not in _PX4_GLOBAL
        ):
            return (
                None
                if item.frame == F_MISSION
                else f"PX4 takes {name} only in frame 2 (MISSION): UNSUPPORTED"
            )
        if rule is None:
            return f"PX4 does not support {name} in a mission: UNSUPPORTED"
        if item.frame not in (F_GLOBAL, F_REL, F_GLOBAL_INT, F_REL_INT) and not (
            item.frame == F_MISSION and item.command in _PX4_MISSION_FRAME
        ):
            return f"PX4 takes {name} only in frames 0/3/5/6: UNSUPPORTED_FRAME"
        if item.command == C.MAV_CMD_DO_SET_ROI:
            ok = (0, 3) if item.frame != F_MISSION else (0, 1, 2)
            return (
                None if int(item.params[0]) in ok else f"PX4 refuses DO_SET_ROI mode {item.params[0]:g} here"
            )
        return None
    if rule is None:
        return f"ArduPilot ({rules.vehicle.value}) does not store {name}: UNSUPPORTED"
    if rules.mission_type == RALLY and item.frame not in (
        F_GLOBAL,
        F_REL,
        F_GLOBAL_INT,
        F_REL_INT,
        F_TERRAIN,
        F_TERRAIN_INT,
    ):
        return f"ArduPilot refuses rally frame {item.frame}: UNSUPPORTED_FRAME"
    if rules.mission_type == FENCE and item.frame not in (
        F_GLOBAL,
        F_REL,
        F_GLOBAL_INT,
        F_REL_INT,
        F_TERRAIN,
        F_TERRAIN_INT,
    ):
        return f"ArduPilot refuses fence frame {item.frame}: UNSUPPORTED_FRAME"
    if (
        rule.location
        and rules.mission_type == MISSION
        and item.frame not in (F_GLOBAL, F_MISSION, F_GLOBAL_INT, F_REL, F_REL_INT, F_TERRAIN, F_TERRAIN_INT)
    ):
        return f"ArduPilot refuses {name} in frame {item.frame}: UNSUPPORTED_FRAME"
    return None


# ---------------------------------------------------------------- stored form


def _ap_alt(z: float) -> float:
    """AP_Mission keeps altitude as int32 cm (truncated) and returns cm * 0.01f.

    Snaps to the nearest cm when z is already a read-back value (within 2 float32
    ulps of a cm), so the function is idempotent; AP itself may lose 1 cm there.
    """
    v = np.float32(np.float32(z) * np.float32(100.0))
    n = round(float(v))
    cm = n if abs(float(v) - n) <= 2 * abs(float(np.spacing(v))) else math.trunc(float(v))
    return float(np.float32(np.float32(cm) * np.float32(0.01)))


def _location_frame(frame: int, rules: StorageRules) -> int:
    if rules.vehicle is Vehicle.PX4:  # read back with MISSION_REQUEST_INT: the *_INT frames
        if rules.mission_type == FENCE:
            return F_GLOBAL_INT
        return F_REL_INT if frame in (F_REL, F_REL_INT) else F_GLOBAL_INT
    if rules.mission_type == FENCE:
        return F_GLOBAL
    return {F_REL_INT: F_REL, F_TERRAIN_INT: F_TERRAIN, F_GLOBAL_INT: F_GLOBAL, F_MISSION: F_GLOBAL}.get(
        frame, frame
    )


def _wire(item: MissionItem) -> tuple[tuple[float, ...], int, int, float]:
    msg = item.to_msg(0, 0)
    return (msg.param1, msg.param2, msg.param3, msg.param4), int(msg.x), int(msg.y), float(msg.z)


def stored_form(item: MissionItem, rules: StorageRules) -> MissionItem:
    """The item as the autopilot will read it back (idempotent)."""
    params, x, y, z = _wire(item)
    rule = rules.table.get(item.command, _AP_UNKNOWN if rules.ardupilot else _PX4_ALL)
    if rules.vehicle is Vehicle.PX4 and rules.mission_type == MISSION and item.frame == F_MISSION:
        rule = _PX4_MISSION_FRAME.get(item.command, _PX4_ALL)
    p = tuple(enc(float(v)) for enc, v in zip(rule.params, params))
    if rule.location:
        frame = _location_frame(item.frame, rules)
        if rules.ardupilot:
            z = (
                _ap_alt(z)
                if rules.mission_type == MISSION
                else (float(_cint(z, 16, True)) if rules.mission_type == RALLY else 0.0)
            )
        else:
            z = _f32(z)  # PX4 keeps z (float32) even on fence items
    else:
        frame = F_MISSION if rules.vehicle is Vehicle.PX4 else F_GLOBAL
        x, y = (int(rule.xy[0](x)), int(rule.xy[1](y))) if rule.xy else (0, 0)
        z = rule.z(z) if rule.z else 0.0
    if rules.ardupilot:
        autocontinue = rules.mission_type == MISSION  # missions read back 1, fence/rally 0
    else:
        autocontinue = item.autocontinue and rules.mission_type != FENCE
    wire = mav.MAVLink_mission_item_int_message(
        0, 0, item.seq, frame, item.command, 0, int(autocontinue), *p, x, y, float(z), rules.mission_type
    )
    return replace(MissionItem.from_msg(wire), current=item.current)


# ---------------------------------------------------------------- comparison


def _name(command: int) -> str:
    entry = mav.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry else str(command)


def _close(a: float, b: float, abs_tol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= abs_tol + 2e-7 * max(abs(a), abs(b))  # ~2 float32 ulps


def _item_diffs(i: int, sent: MissionItem, got: MissionItem, rules: StorageRules) -> list[str]:
    want, have = stored_form(sent, rules), stored_form(got, rules)
    head = f"item {i} ({_name(sent.command)})"
    if want.command != have.command:
        return [f"{head}: command {_name(sent.command)} sent, {_name(got.command)} stored"]
    out: list[str] = []
    fw, fh = _SAME_FRAME.get(want.frame, want.frame), _SAME_FRAME.get(have.frame, have.frame)
    if fw != fh:
        out.append(f"{head}: frame {sent.frame} sent, {got.frame} stored")
    for k, (a, b) in enumerate(zip(want.params, have.params), start=1):
        if not _close(a, b, 1e-4 if rules.vehicle is Vehicle.PX4 else 0.0):
            out.append(f"{head}: param{k} {sent.params[k - 1]:g} sent, {got.params[k - 1]:g} stored")
    ax, bx = want.to_msg(0, 0), have.to_msg(0, 0)
    if (ax.x, ax.y) != (bx.x, bx.y):
        if want.is_global:
            if ax.x != bx.x:
                out.append(f"{head}: latitude {sent.lat_deg:.7f} sent, {got.lat_deg:.7f} stored")
            if ax.y != bx.y:
                out.append(f"{head}: longitude {sent.lon_deg:.7f} sent, {got.lon_deg:.7f} stored")
        else:
            out.append(f"{head}: x/y {ax.x}/{ax.y} sent, {bx.x}/{bx.y} stored")
    alt_tol = 0.0105 if (rules.ardupilot and rules.mission_type == MISSION) else 1e-3
    if not _close(want.alt_m, have.alt_m, alt_tol):
        out.append(f"{head}: altitude {sent.alt_m:g} sent, {got.alt_m:g} stored")
    if want.autocontinue != have.autocontinue:
        out.append(f"{head}: autocontinue {int(sent.autocontinue)} sent, {int(got.autocontinue)} stored")
    return out


def differences(sent: list[MissionItem], read_back: list[MissionItem], rules: StorageRules) -> list[str]:
    """Empty when read_back is what the autopilot keeps of sent; else one line per real difference.

    `current` is never compared; ArduPilot's mission seq 0 (home) is skipped.
    """
    out: list[str] = []
    if len(sent) != len(read_back):
        out.append(f"{len(sent)} items sent, {len(read_back)} stored")
    start = 1 if rules.has_home else 0
    for i in range(start, min(len(sent), len(read_back))):
        if read_back[i].seq != i:
            out.append(f"item {i}: read back with seq {read_back[i].seq}")
        out.extend(_item_diffs(i, sent[i], read_back[i], rules))
    for i in range(max(start, len(read_back)), len(sent)):
        out.append(f"item {i} ({_name(sent[i].command)}): sent, not stored")
    for i in range(max(start, len(sent)), len(read_back)):
        out.append(f"item {i} ({_name(read_back[i].command)}): stored, not sent")
    return out
