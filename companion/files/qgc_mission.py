"""The `mission` section of a QGroundControl `.plan`: read into items (home first), written back.

Read as QGC reads it (MissionController::_loadJsonMissionFileV2,
SimpleMissionItem::load): every SimpleItem has `command`, `frame` and
`params`; `params` holds 7 values (param1-4, lat, lon, alt; null is NaN,
QGC's "unchanged"), or, in QGC's older item format, 4 values beside a
`coordinate` [lat, lon, alt]. ComplexItems are expanded to their stored
items (`companion.files.complex_items`). DO_JUMP param1 is a mission seq on
the vehicle but the target's doJumpId in a `.plan`; the reader maps
doJumpId -> seq (the identity when doJumpIds are 1..n in order, as QGC and
this module write them).

`plannedHomePosition` becomes seq 0. QGC writes [lat, lon, null] when it
did not know home's altitude (read as 0 m AMSL, noted), and
[null, null, null] when it knew no home at all: with mission items, seq 0
is then a placeholder (`model.placeholder_home`) and `Plan.home` is None.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.complex_items import expand
from companion.files.model import PlanError, home_item, placeholder_home, with_home
from companion.files.values import geo, integer, json_num, num, short, version
from companion.geo.geodesy import GeoPoint
from companion.mavlink.items import MissionItem


def mission_from_dict(mission: Any, notes: list[str]) -> tuple[GeoPoint | None, list[MissionItem]]:
    """(home or None, mission items home first) of a `.plan`'s `mission` object."""
    if not isinstance(mission, dict):
        raise PlanError("plan: 'mission' must be an object")
    version(mission.get("version"), (2,), "mission")
    home, home_known = _planned_home(mission, notes)
    raw_items = mission.get("items", [])
    if not isinstance(raw_items, list):
        raise PlanError("mission.items: must be a list")
    expanded = expand(raw_items, notes)
    old_format: list[str] = []
    unused: list[str] = []
    items = [
        _simple_item(raw, seq, where, old_format, unused, notes)
        for seq, (raw, where) in enumerate(expanded, start=1)
    ]
    if unused:
        notes.append(
            f"{_listed(unused)}: lat/lon/alt null in a command that has no position: read as 0 (MAVSDK sends "
            "lat/lon 0 too)"
        )
    if old_format:
        notes.append(
            f"{_listed(old_format)}: QGroundControl's older item "
            "format (a separate 'coordinate' and 4 params), read as param1-4 and lat/lon/alt"
        )
    items = _jumps_to_seq(items, expanded)
    if not items:
        return home, []
    if home is None:
        if not home_known:
            raise PlanError("plannedHomePosition: required when the mission has items (it becomes seq 0)")
        stand_in = placeholder_home(items)
        notes.append(
            "plannedHomePosition is null: the plan names no home; seq 0 is a placeholder at "
            f"{stand_in.lat_deg:.7f}, {stand_in.lon_deg:.7f} (the vehicle uses its own home)"
        )
        return None, [home_item(stand_in), *items]
    return home, with_home(home, items)


def _planned_home(mission: dict[str, Any], notes: list[str]) -> tuple[GeoPoint | None, bool]:
    """(home, whether the key is there): [null, null, null] is no home; a null altitude is 0 m, noted."""
    hp = mission.get("plannedHomePosition")
    if hp is None:
        return None, "plannedHomePosition" in mission
    if not isinstance(hp, list) or len(hp) != 3:
        raise PlanError(f"plannedHomePosition: expected [lat, lon, alt], got {short(hp)}")
    if hp[0] is None and hp[1] is None:
        return None, True
    if hp[2] is None:
        notes.append(
            "plannedHomePosition: altitude is null: home read at 0 m AMSL (the vehicle sets its own)"
        )
        return geo(hp[0], hp[1], 0.0, "plannedHomePosition"), True
    return geo(hp[0], hp[1], hp[2], "plannedHomePosition"), True


def _has_location(command: int) -> bool:
    """Whether params 5-7 of `command` are a position (the MAVLink definition's hasLocation)."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return bool(getattr(entry, "has_location", True))


def _simple_item(
    raw: Any, seq: int, where: str, old_format: list[str], unused: list[str], notes: list[str]
) -> MissionItem:
    if not isinstance(raw, dict):
        raise PlanError(f"{where}: must be an object")
    kind = raw.get("type")
    if kind != "SimpleItem":
        raise PlanError(f"{where}: type must be 'SimpleItem' or 'ComplexItem', got {short(kind)}")
    for key in ("command", "frame", "params"):
        if key not in raw:
            raise PlanError(f"{where}: '{key}' is required")
    params = raw["params"]
    coordinate = raw.get("coordinate")
    if isinstance(params, list) and len(params) == 4 and coordinate is not None:
        if not isinstance(coordinate, list) or len(coordinate) != 3:
            raise PlanError(f"{where}: coordinate must be [lat, lon, alt], got {short(coordinate)}")
        params = [*params, *coordinate]
        old_format.append(where)
    if not isinstance(params, list) or len(params) != 7:
        raise PlanError(
            f"{where}: params must hold exactly 7 values (or 4 beside a 'coordinate' [lat, lon, alt], "
            "QGroundControl's older item format)"
        )
    p = [num(v, f"{where} param{k + 1}", allow_null=True) for k, v in enumerate(params)]
    command = integer(raw["command"], f"{where} command")
    if any(v is None for v in params[4:]):
        if not _has_location(command):  # unused by the command: 0, as MAVSDK sends x/y
            p[4:] = [0.0 if v is None else p[4 + k] for k, v in enumerate(params[4:])]
            unused.append(where)
        elif params[6] is None and raw.get("AltitudeMode") == 3:
            notes.append(
                f"{where}: the altitude is null: QGroundControl computes it from terrain data when it "
                f"uploads (AltitudeMode 3, {short(raw.get('Altitude'))} m above terrain); the file does not hold it"
            )
    auto = raw.get("autoContinue", True)
    if not isinstance(auto, bool):
        raise PlanError(f"{where}: autoContinue must be true or false")
    return MissionItem(
        seq=seq,
        command=command,
        frame=integer(raw["frame"], f"{where} frame"),
        params=(p[0], p[1], p[2], p[3]),
        lat_deg=p[4],
        lon_deg=p[5],
        alt_m=p[6],
        autocontinue=auto,
    )


def _jumps_to_seq(items: list[MissionItem], expanded: list[tuple[Any, str]]) -> list[MissionItem]:
    """DO_JUMP param1 in a .plan is the target's doJumpId; on the vehicle it is a seq."""
    id_to_seq: dict[int, int] = {}
    for it, (raw, where) in zip(items, expanded):
        jid = raw.get("doJumpId")
        if jid is not None:
            jid = integer(jid, f"{where} doJumpId")
            if jid in id_to_seq:
                raise PlanError(f"{where}: doJumpId {jid} is used twice")
            id_to_seq[jid] = it.seq
    out = []
    for it, (_, where) in zip(items, expanded):
        if it.command == mavlink.MAV_CMD_DO_JUMP and id_to_seq:
            target = it.params[0]
            if not math.isfinite(target) or target != int(target) or int(target) not in id_to_seq:
                raise PlanError(f"{where}: DO_JUMP target {target:g} is no item's doJumpId")
            it = replace(it, params=(float(id_to_seq[int(target)]), *it.params[1:]))
        out.append(it)
    return out


def _listed(wheres: list[str]) -> str:
    return wheres[0] if len(wheres) == 1 else f"{wheres[0]} and {len(wheres) - 1} more"


def mission_to_dict(
    mission: list[MissionItem],
    home: GeoPoint,
    firmware_type: int,
    vehicle_type: int,
    cruise_speed_ms: float | None,
    hover_speed_ms: float | None,
) -> dict[str, Any]:
    """QGC's `mission` object: seq 1.. as SimpleItems whose doJumpId is their seq, home as
    plannedHomePosition (required by QGC, as firmwareType and items are)."""
    items = [
        {
            "autoContinue": bool(it.autocontinue),
            "command": int(it.command),
            "doJumpId": int(it.seq),
            "frame": int(it.frame),
            "params": [json_num(float(v)) for v in (*it.params, it.lat_deg, it.lon_deg, it.alt_m)],
            "type": "SimpleItem",
        }
        for it in mission[1:]
    ]
    out: dict[str, Any] = {
        "firmwareType": int(firmware_type),
        "items": items,
        "plannedHomePosition": [home.lat_deg, home.lon_deg, home.alt_m],
        "vehicleType": int(vehicle_type),
        "version": 2,
    }
    if cruise_speed_ms is not None:  # optional in QGC: written when known
        out["cruiseSpeed"] = cruise_speed_ms
    if hover_speed_ms is not None:
        out["hoverSpeed"] = hover_speed_ms
    return out
