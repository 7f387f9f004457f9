"""MAVProxy's rally file: lines of `RALLY lat lon alt break_alt land_dir flags`.

Read as pymavlink's `mavwp.MissionItemProtocol_Rally.load` converts it: one
MAV_CMD_NAV_RALLY_POINT per line, altitude in metres above home. The break
altitude, landing direction and flags of the old RALLY_POINT message have
no place in a MAVLink rally item (ArduPilot zeroes them when a rally point
arrives through the mission protocol): when a line sets them a note names
it, so they are not lost unseen. Fields are separated by any whitespace;
`#` lines and blank lines are skipped.

pymavlink's loaders are not used because they name no line in their errors,
skip a 7-field line that is not a RALLY line without a word, and
`MissionItemProtocol_Rally` scales the altitude by 1000.
"""

from __future__ import annotations

import re

from companion.files.model import FRAME_RELATIVE, Plan, PlanError
from companion.files.values import content_lines, geo, short, text_float
from companion.mavlink.command_ids import CMD_RALLY
from companion.mavlink.items import RALLY, MissionItem

FORMAT = "MAVProxy RALLY file"
_RALLY_LINE = re.compile(r"^\s*RALLY\s", re.IGNORECASE)
_LAYOUT = "'RALLY lat lon alt break_alt land_dir flags'"


def is_rally_text(first_line: str) -> bool:
    return bool(_RALLY_LINE.match(first_line))


def plan_from_rally_text(text: str) -> Plan:
    """A Plan whose rally points are the file's RALLY lines."""
    rally: list[MissionItem] = []
    notes: list[str] = []
    for n, line in content_lines(text):
        where = f"rally line {n}"
        fields = line.split()
        if fields[0].upper() != "RALLY":
            raise PlanError(f"{where}: expected {_LAYOUT}, got {short(line)}")
        if len(fields) != 7:
            raise PlanError(f"{where}: expected 7 fields {_LAYOUT}, got {len(fields)}")
        lat, lon, alt, break_alt, land_dir, flags = (
            text_float(f, where, name)
            for f, name in zip(
                fields[1:], ("latitude", "longitude", "altitude", "break_alt", "land_dir", "flags")
            )
        )
        p = geo(lat, lon, alt, where)
        rally.append(
            MissionItem(
                len(rally),
                CMD_RALLY,
                FRAME_RELATIVE,
                lat_deg=p.lat_deg,
                lon_deg=p.lon_deg,
                alt_m=p.alt_m,
                mission_type=RALLY,
            )
        )
        if break_alt or land_dir or flags:
            notes.append(
                f"{where}: break altitude {break_alt:g} m, landing direction {land_dir:g} deg, flags {flags:g}: "
                "a MAVLink rally point (MAV_CMD_NAV_RALLY_POINT) does not carry them, the vehicle will not "
                "store them"
            )
    if not rally:
        raise PlanError(f"rally: the file holds no {_LAYOUT} line")
    return Plan(rally=rally, notes=tuple(notes), file_format=FORMAT)
