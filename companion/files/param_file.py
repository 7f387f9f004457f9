"""Parameter files: what Mission Planner, MAVProxy and QGroundControl save, read into {name: value}.

Offline planning takes the vehicle's turning limits, corner rules and fence
parameters from the file its ground station saved, exactly as the service
takes them from the vehicle. The formats:

- Mission Planner `.param`: `NAME,VALUE` lines.
- MAVProxy / ArduPilot `.parm` (and `param save`): `NAME VALUE`, spaces or
  tabs; ArduPilot's defaults files may end a line with `@READONLY`.
- Both: `#` starts a comment, at the start of a line or after the value
  (pymavlink's `mavparm` rule); a value may be hexadecimal (`0x1F`).
- QGroundControl `.params`: tab-separated `VEHICLE COMPONENT NAME VALUE TYPE`
  rows (`TYPE` a MAV_PARAM_TYPE, 1..10). The first vehicle's rows are read;
  where a name appears for several components the autopilot's (component 1)
  wins.

A name is 1..16 letters, digits or `_` (MAVLink's param_id); a value a
finite number. A name given twice keeps the last value (as loading the
file into a vehicle would). A line that fits none of the forms is refused
with `ParamFileError` naming the file, the line and the rule: a limit read
from a half-understood file is worse than none.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

from companion.errors import InputError, read_bounded

MAX_FILE_BYTES = 4 << 20  # a full ArduPilot dump is about 40 KB; more is not a parameter file
NAME_RE = re.compile(r"[A-Za-z0-9_]{1,16}")
AUTOPILOT_COMPONENT = 1  # MAV_COMP_ID_AUTOPILOT1
PARAM_TYPES = range(1, 11)  # MAV_PARAM_TYPE_UINT8 .. MAV_PARAM_TYPE_REAL64


class ParamFileError(InputError):
    """A parameter file that breaks a rule; the message names the file, the line and the rule."""


@dataclass(frozen=True)
class ParamFile:
    """The parameters a file holds and which of the formats it was written in."""

    params: dict[str, float]
    form: str  # "name-value" (Mission Planner / MAVProxy) or "qgc" (QGroundControl .params)
    lines: int  # parameter lines read


def _value(text: str, where: str) -> float:
    try:
        value = float(int(text, 16)) if text.lower().startswith(("0x", "-0x")) else float(text)
    except ValueError:
        raise ParamFileError(f"{where}: value {text[:40]!r} is not a number") from None
    if not math.isfinite(value):
        raise ParamFileError(f"{where}: value {text[:40]!r} is not finite")
    return value


def _name(text: str, where: str) -> str:
    if not NAME_RE.fullmatch(text):
        raise ParamFileError(f"{where}: {text[:40]!r} is not a parameter name (1..16 letters, digits or _)")
    return text


def _qgc_row(fields: list[str]) -> bool:
    """Whether the fields look like QGC's `VEHICLE COMPONENT NAME VALUE TYPE` row."""
    return (
        len(fields) == 5
        and fields[0].isdigit()
        and fields[1].isdigit()
        and fields[4].isdigit()
        and int(fields[4]) in PARAM_TYPES
    )


def parse_params(text: str, source: str = "parameters") -> ParamFile:
    """The parameters in `text` (any of the module's formats); `source` names the file in messages."""
    rows: list[tuple[int, list[str]]] = []
    for n, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if line:
            rows.append((n, line.replace(",", " ").split()))
    if not rows:
        raise ParamFileError(f"{source}: holds no parameter (no NAME VALUE line)")
    if _qgc_row(rows[0][1]):
        return _qgc(rows, source)
    params: dict[str, float] = {}
    for n, fields in rows:
        where = f"{source} line {n}"
        if len(fields) == 3 and fields[2].upper() == "@READONLY":
            fields = fields[:2]
        if fields[0].startswith("@"):
            raise ParamFileError(
                f"{where}: directive {fields[0][:20]!r} is not read; give the parameters themselves"
            )
        if len(fields) != 2:
            raise ParamFileError(f"{where}: expected NAME,VALUE or NAME VALUE, got {len(fields)} fields")
        params[_name(fields[0], where)] = _value(fields[1], where)
    return ParamFile(params, "name-value", len(rows))


def _qgc(rows: list[tuple[int, list[str]]], source: str) -> ParamFile:
    vehicle = int(rows[0][1][0])
    params: dict[str, float] = {}
    component: dict[str, int] = {}
    for n, fields in rows:
        where = f"{source} line {n}"
        if not _qgc_row(fields):
            raise ParamFileError(
                f"{where}: expected QGroundControl's VEHICLE COMPONENT NAME VALUE TYPE row, got {len(fields)} fields"
            )
        if int(fields[0]) != vehicle:
            continue  # another vehicle's parameters in the same file
        name, comp = _name(fields[2], where), int(fields[1])
        value = _value(fields[3], where)
        if name in component and component[name] == AUTOPILOT_COMPONENT and comp != AUTOPILOT_COMPONENT:
            continue
        params[name], component[name] = value, comp
    return ParamFile(params, "qgc", len(rows))


def load_params(path: str | Path) -> ParamFile:
    """Read a `.param`, `.parm` or `.params` file (any suffix: the content decides)."""
    p = Path(path)
    raw = read_bounded(p, MAX_FILE_BYTES, "a parameter file", ParamFileError)
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\x00" in raw:
        raise ParamFileError(f"{p}: not text (NUL bytes or UTF-16); save it as UTF-8 or ASCII")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ParamFileError(f"{p}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    return parse_params(text, p.name)
