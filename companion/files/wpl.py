"""QGC WPL 110 text (`.waypoints`, `.txt`): Mission Planner's, MAVProxy's and ArduPilot's test files.

A header line `QGC WPL 110`, then one row per item: index, current, frame,
command, param1-4, lat, lon, alt, autocontinue. Read with the rules of
pymavlink's `mavwp.MAVWPLoader.load` (the reference for the format, and
what MAVProxy and ArduPilot's autotest load these files with), whose
dialects all occur in real files:

- fields separated by tabs, spaces or a mix of both;
- `#` comment lines (ArduPilot's test missions) and blank lines;
- the `current` column holding the row's own number instead of 0/1 (read
  as 0, noted);
- rows numbered from 1, with no home row (a mission fragment): seq 0 is a
  placeholder and `Plan.home` None, noted;
- several missions concatenated, the numbering restarting at 0 or 1: the
  rows are kept in file order and renumbered, as pymavlink does (noted, with
  any DO_JUMP target moved with its row);
- command 0 on row 0: Mission Planner's home row, read as NAV_WAYPOINT as
  pymavlink does.

Rows with fence commands (5000-5004) are the plan's fence, rows with rally
points (5100) its rally: MAVProxy's `fence save` and `rally save` write
such files, and a fence row is never a mission item. The first row, when
it is numbered 0 and holds a mission command, is home (seq 0).

pymavlink's loader itself is not used: it names neither the line nor the
field of an error (a bare ValueError from int()), takes any row count and
numbering without a word, and keeps a fence row as a mission item. What it
loads, this reader loads with the same item count (the test suite checks
that on real files).

Written tab-separated with Mission Planner's layout (row 0 = home), which
pymavlink and Mission Planner load: the mission when the plan has one, else
the fence rows (as MAVProxy's `fence save` writes them), else the rally rows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.files.model import Plan, PlanError, home_item, placeholder_home
from companion.files.values import fmt, geo, short, text_int
from companion.mavlink.command_ids import (
    CMD_DO_JUMP,
    CMD_POLY_EXCL,
    CMD_POLY_INCL,
    CMD_RALLY,
    CMD_WAYPOINT,
    FENCE_COMMANDS,
)
from companion.mavlink.items import FENCE, MISSION, RALLY, MissionItem

WPL_HEADER = "QGC WPL 110"
FORMAT = "QGC WPL 110"
_FIELDS = "index, current, frame, command, param1-4, lat, lon, alt, autocontinue"
_NAMES: tuple[str, ...] = ("index", "current", "frame", "command", "param1", "param2", "param3", "param4")
_NAMES += ("latitude", "longitude", "altitude", "autocontinue")


@dataclass(frozen=True)
class _Row:
    line: int  # in the file, from 1
    segment: int  # which concatenated mission (0 = the first)
    index: int  # as written in the file
    item: MissionItem


def _header(lines: list[str]) -> int:
    """The index of the header line (the first non-blank one); PlanError unless it is QGC WPL 110."""
    for n, line in enumerate(lines):
        if not line.strip():
            continue
        words = line.strip().split()
        if words[:2] != ["QGC", "WPL"]:
            raise PlanError(f"waypoints line {n + 1}: first line must be the header '{WPL_HEADER}'")
        if words[2:] != ["110"]:
            raise PlanError(
                f"waypoints line {n + 1}: version {' '.join(words[2:])!r} is not supported (need 110)"
            )
        return n
    raise PlanError(f"waypoints: the file is empty (the first line must be the header '{WPL_HEADER}')")


def _parse_row(fields: list[str], where: str) -> tuple[int, int, int, int, list[float], int]:
    ints = {0: 0, 1: 0, 2: 0, 3: 0, 11: 0}
    vals: list[float] = []
    for k, text in enumerate(fields):
        try:
            if k in ints:
                ints[k] = text_int(text)
            else:
                vals.append(float(text))
        except ValueError:
            kind = "an integer" if k in ints else "a number"
            raise PlanError(
                f"{where}: a field is not a number: {_NAMES[k]} {short(text)} must be {kind} "
                "(index, current, frame, command and autocontinue are integers)"
            ) from None
    return ints[0], ints[1], ints[2], ints[3], vals, ints[11]


def plan_from_waypoints_text(text: str) -> Plan:
    """Plan from QGC WPL 110 text: the mission (line 0 is home), fence and rally rows (see the module)."""
    lines = text.splitlines()
    start = _header(lines)
    notes: list[str] = []
    rows: list[_Row] = []
    spaced = current_is_row = False
    segment = 0
    for n in range(start + 1, len(lines)):
        line = lines[n].strip()
        if not line or line.startswith("#"):
            continue
        where = f"waypoints line {n + 1}"
        fields = line.split()
        spaced = spaced or len(line.split("\t")) != 12
        if len(fields) != 12:
            raise PlanError(f"{where}: expected 12 fields ({_FIELDS}), got {len(fields)}")
        idx, cur, frame, cmd, vals, auto = _parse_row(fields, where)
        if cur not in (0, 1):
            if cur != idx:
                raise PlanError(
                    f"{where}: current must be 0 or 1 (or the row's own number, as some tools write it), got {cur}"
                )
            current_is_row, cur = True, 0
        if auto not in (0, 1):
            raise PlanError(f"{where}: autocontinue must be 0 or 1, got {auto}")
        if not all(math.isfinite(v) for v in vals[4:]):
            raise PlanError(f"{where}: latitude, longitude and altitude must be finite")
        if rows:
            if idx != rows[-1].index + 1:
                if idx not in (0, 1):
                    raise PlanError(
                        f"{where}: index {idx} should be {rows[-1].index + 1} (rows are numbered in order; "
                        "a mission appended after another may restart at 0 or 1)"
                    )
                segment += 1
                notes.append(
                    f"{where}: the numbering restarts at {idx} (another mission appended): its rows are "
                    f"kept in file order after the {len(rows)} before them, renumbered, as pymavlink's "
                    "mavwp reads the file"
                )
        elif idx not in (0, 1):
            raise PlanError(f"{where}: index {idx}: the first row is numbered 0 (home) or 1 (no home row)")
        if cmd == 0 and idx == 0 and not rows:
            cmd = CMD_WAYPOINT  # Mission Planner's home row, as pymavlink reads it
            notes.append(f"{where}: command 0 on the home row read as NAV_WAYPOINT (16), as pymavlink does")
        item = MissionItem(
            seq=idx,
            command=cmd,
            frame=frame,
            params=(vals[0], vals[1], vals[2], vals[3]),
            lat_deg=vals[4],
            lon_deg=vals[5],
            alt_m=vals[6],
            current=bool(cur),
            autocontinue=bool(auto),
        )
        rows.append(_Row(n + 1, segment, idx, item))
    if spaced:
        notes.append("waypoints: fields separated by spaces (or spaces and tabs), read as pymavlink does")
    if current_is_row:  # row 1's "1" is its number too
        rows = [replace(r, item=replace(r.item, current=False)) if r.index == 1 else r for r in rows]
        notes.append(
            "waypoints: the current column holds each row's number: read as 0 (not the current item)"
        )
    return _split(rows, notes)


def _split(rows: list[_Row], notes: list[str]) -> Plan:
    """The rows as mission (home first), fence and rally."""
    fence = [r for r in rows if r.item.command in FENCE_COMMANDS]
    rally = [r for r in rows if r.item.command == CMD_RALLY]
    mission = [r for r in rows if r.item.command not in FENCE_COMMANDS and r.item.command != CMD_RALLY]
    home = None
    items: list[MissionItem] = []
    if mission:
        first = mission[0]
        has_home = first is rows[0] and first.index == 0
        if has_home:
            h = first.item
            home = geo(h.lat_deg, h.lon_deg, h.alt_m, f"waypoints line {first.line} (home)")
            items = [r.item for r in mission]
            if h.command != CMD_WAYPOINT:
                notes.append(
                    f"waypoints line {first.line}: row 0 ({_name(h.command)}) is read as home, as ArduPilot and "
                    "QGroundControl read row 0 of a QGC WPL 110 file: it is not flown"
                )
        else:
            stand_in = placeholder_home([r.item for r in mission])
            items = [home_item(stand_in), *(r.item for r in mission)]
            notes.append(
                f"waypoints: no home row (the first row is numbered {rows[0].index}"
                + (f" and is a {_kind(rows[0].item.command)} row" if rows[0].index == 0 else "")
                + f"): seq 0 is a placeholder at {stand_in.lat_deg:.7f}, {stand_in.lon_deg:.7f} (the vehicle "
                "uses its own home)"
            )
        offset = len(items) - len(mission)
        items = _renumber(mission, items, offset, notes)
    notes += _closed_rings(fence)
    if fence and mission:
        notes.append(
            f"waypoints: {len(fence)} rows with fence commands (5000-5004) are the fence, not mission items"
        )
    if rally and (mission or fence):
        notes.append(f"waypoints: {len(rally)} rows with rally points (5100) are the rally points")
    return Plan(
        home=home,
        mission=items,
        fence=[replace(r.item, seq=i, mission_type=FENCE, current=False) for i, r in enumerate(fence)],
        rally=[replace(r.item, seq=i, mission_type=RALLY, current=False) for i, r in enumerate(rally)],
        notes=tuple(notes),
        file_format=FORMAT,
    )


def _closed_rings(fence: list[_Row]) -> list[str]:
    """A note per polygon whose last vertex repeats its first (a closed ring, as in the classic fence file):
    the vehicle keeps it as a vertex; the upload rules accept that closing vertex, and the planner drops it."""
    out = []
    i = 0
    while i < len(fence):
        it = fence[i].item
        n = int(it.params[0]) if it.command in (CMD_POLY_INCL, CMD_POLY_EXCL) and it.params[0] >= 1 else 1
        run = fence[i : i + n] if math.isfinite(it.params[0]) else fence[i : i + 1]
        first, last = run[0].item, run[-1].item
        if len(run) == n >= 4 and (first.lat_deg, first.lon_deg) == (last.lat_deg, last.lon_deg):
            out.append(
                f"waypoints line {run[-1].line}: the polygon from line {run[0].line} repeats its first vertex "
                f"as its last (a closed ring of {n} rows): kept as the vehicle stores it; geoplan plans with "
                f"its {n - 1} distinct vertices"
            )
        i += len(run)
    return out


def _name(command: int) -> str:
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name.removeprefix("MAV_CMD_") if entry else f"command {command}"


def _kind(command: int) -> str:
    return "fence" if command in FENCE_COMMANDS else "rally" if command == CMD_RALLY else "mission"


def _renumber(
    mission: list[_Row], items: list[MissionItem], offset: int, notes: list[str]
) -> list[MissionItem]:
    """Items numbered 0..n-1, each DO_JUMP's target moved to where its row (same segment, same file index)
    now is."""
    seq_of = {(r.segment, r.index): k + offset for k, r in enumerate(mission)}
    out = []
    for seq, it in enumerate(items):
        if it.command == CMD_DO_JUMP and seq >= offset:
            row = mission[seq - offset]
            target = it.params[0]
            moved = (
                seq_of.get((row.segment, int(target)))
                if math.isfinite(target) and target.is_integer()
                else None
            )
            if moved is not None and moved != target:
                notes.append(
                    f"waypoints line {row.line}: DO_JUMP target {target:g} (that row's number in the file) "
                    f"is seq {moved} in the joined mission"
                )
                it = replace(it, params=(float(moved), *it.params[1:]))
        out.append(replace(it, seq=seq, mission_type=MISSION))
    return out


def plan_to_waypoints_text(plan: Plan) -> str:
    """QGC WPL 110 text of the plan's mission; of its fence, or its rally points, when it has no mission."""
    items = plan.mission
    if not items and plan.home is not None:
        items = [home_item(plan.home)]
    if not items:
        items = plan.fence or plan.rally
    lines = [WPL_HEADER]
    for seq, it in enumerate(items):
        fields = [
            str(seq),
            str(int(it.current)),
            str(it.frame),
            str(it.command),
            *(fmt(p) for p in it.params),
            fmt(it.lat_deg),
            fmt(it.lon_deg),
            fmt(it.alt_m),
            str(int(it.autocontinue)),
        ]
        lines.append("\t".join(fields))
    return "\n".join(lines) + "\n"
