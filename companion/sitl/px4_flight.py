"""Fly PX4's mission as a ground station would, and record the track (the PX4 side of `flight.py`).

PX4 needs no RC and no mode dance: arm (retried while the pre-arm checks
still fail), then MAV_CMD_MISSION_START switches to AUTO.MISSION and takes
off (left armed on the ground it disarms after about 11 s, so the start
follows the arm at once). The mode is HEARTBEAT.custom_mode: main mode in
bits 16-23, sub mode in bits 24-31 (AUTO 4: LOITER 3, MISSION 4, RTL 5,
LAND 6). The flight has completed when MISSION_CURRENT reports the
mission complete (mission_state 5) or the last item reached and, for a
mission that ends on the ground (RTL, LAND), the vehicle has landed and
disarmed. A geofence breach (PX4 then holds in AUTO.LOITER and never
finishes) or a budget ends it early.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pymavlink import mavutil

from companion.sitl.flight import Flight, arm, track_row
from companion.sitl.px4 import Px4Sitl

M = mavutil.mavlink
ARMED = M.MAV_MODE_FLAG_SAFETY_ARMED
KINDS = ("GLOBAL_POSITION_INT", "MISSION_CURRENT", "MISSION_ITEM_REACHED", "STATUSTEXT", "HEARTBEAT")
AUTO = 4
SUB_MODES = {
    1: "READY",
    2: "TAKEOFF",
    3: "LOITER",
    4: "MISSION",
    5: "RTL",
    6: "LAND",
    8: "FOLLOW",
    9: "PRECLAND",
}
COMPLETE = M.MISSION_STATE_COMPLETE


def mode_name(custom_mode: int) -> str:
    """PX4's mode from HEARTBEAT.custom_mode, e.g. "AUTO.MISSION"."""
    main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
    mains = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD", 7: "STABILIZED"}
    name = mains.get(main, str(main))
    return f"{name}.{SUB_MODES.get(sub, sub)}" if main == AUTO else name


def fly_mission(
    sitl: Px4Sitl,
    last_seq: int,
    lands: bool,
    sim_budget_s: float = 3600.0,
    wall_budget_s: float = 600.0,
    breach_grace_s: float = 20.0,
) -> Flight:
    """Arm, MISSION_START, record GLOBAL_POSITION_INT until the mission completes or a budget runs out.

    `last_seq` is the last item in PX4's numbering (no home item) and `lands`
    whether the mission ends on the ground. `breach_grace_s` (simulated) after
    a geofence message the flight is given up: PX4 holds where it is.
    """
    gcs = sitl.gcs
    assert gcs is not None
    flight = Flight(track=np.zeros((0, 6)))
    flight.armed = arm(sitl, wall_timeout_s=30.0, pause_s=0.3)
    if not flight.armed:
        return flight
    start = sitl.command(M.MAV_CMD_MISSION_START, 0, 0)
    if start != M.MAV_RESULT_ACCEPTED:
        flight.texts.append(f"MISSION_START: result {start}")
    rows: list[tuple[float, ...]] = []
    t0 = time.monotonic()
    was_armed = True
    done_flying = False
    breach_at: float | None = None
    modes: list[str] = []
    while time.monotonic() - t0 < wall_budget_s:
        msg = gcs.recv(KINDS, 1.0)
        if msg is None:
            continue
        kind = msg.get_type()
        now = rows[-1][0] if rows else math.nan
        if kind == "GLOBAL_POSITION_INT":
            rows.append(track_row(msg))
            if rows[-1][0] - rows[0][0] > sim_budget_s:
                break
            if breach_at is not None and rows[-1][0] - breach_at > breach_grace_s:
                break
        elif kind == "MISSION_CURRENT":
            if not flight.current or flight.current[-1][1] != msg.seq:
                flight.current.append((now, int(msg.seq)))
            if msg.mission_state == COMPLETE or (
                msg.seq >= last_seq and msg.total and msg.total - 1 == last_seq
            ):
                done_flying = done_flying or msg.mission_state == COMPLETE
        elif kind == "MISSION_ITEM_REACHED":
            if not flight.reached or flight.reached[-1] != msg.seq:
                flight.reached.append(int(msg.seq))
            if msg.seq >= last_seq:
                done_flying = True
        elif kind == "STATUSTEXT":
            flight.texts.append(msg.text)
            if "geofence" in msg.text.lower() and breach_at is None:
                breach_at = now if rows else 0.0
        elif (  # the autopilot's own: not a companion's or a ground station's on the same system
            kind == "HEARTBEAT"
            and msg.get_srcSystem() == gcs.target_system
            and msg.type != M.MAV_TYPE_GCS
            and msg.autopilot != M.MAV_AUTOPILOT_INVALID
        ):
            mode = mode_name(msg.custom_mode)
            if not modes or modes[-1] != mode:
                modes.append(mode)
                flight.texts.append(f"[mode {mode}]")
            if msg.base_mode & ARMED:
                was_armed = True
            elif was_armed and rows and rows[-1][0] - rows[0][0] > 5.0:  # landed and disarmed
                flight.completed = lands and (
                    done_flying or max((s for _, s in flight.current), default=-1) >= last_seq
                )
                break
        if not lands and done_flying:
            flight.completed = True
            break
    flight.track = np.array(rows) if rows else np.zeros((0, 6))
    flight.wall_s = time.monotonic() - t0
    return flight
