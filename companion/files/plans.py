"""Plan files: every mission, fence and rally format geoplan reads and writes, behind one `load_plan`.

Read (the format is told by the content, the suffix only when the content
says nothing):

- QGroundControl `.plan` JSON (`qgc_plan`): simple items in the current and
  the older item format, ComplexItems expanded to their stored items
  (`complex_items`), geoFence / rallyPoints versions 1 and 2;
- QGC WPL 110 text (`wpl`): Mission Planner `.waypoints`, MAVProxy and
  ArduPilot test files with their dialects; fence and rally rows go to the
  fence and rally;
- the classic `lat lon` fence file (`latlon_fence`);
- MAVProxy's `RALLY lat lon alt ...` file (`rally_text`).

Written: `.plan` (`qgc_plan.plan_to_json`) and `.waypoints` / `.txt` /
`.mission` (`wpl.plan_to_waypoints_text`).

Every refusal is a `PlanError` in one line naming the file, the line or
item, and the rule; what the reader did beyond a plain copy (a survey
expanded, a dialect recognised, a value the vehicle does not keep) is in
`Plan.notes`, which the command line prints on stderr. The `Plan` itself is
described in `companion.files.model`.
"""

from __future__ import annotations

from pathlib import Path

from companion.files.latlon_fence import is_latlon_fence, plan_from_latlon_fence_text
from companion.files.model import FRAME_GLOBAL, FRAME_RELATIVE, Plan, PlanError, home_item, with_home
from companion.files.qgc_plan import plan_from_dict, plan_from_json, plan_to_dict, plan_to_json
from companion.files.rally_text import is_rally_text, plan_from_rally_text
from companion.files.wpl import WPL_HEADER, plan_from_waypoints_text, plan_to_waypoints_text

__all__ = [
    "FRAME_GLOBAL",
    "FRAME_RELATIVE",
    "WPL_HEADER",
    "Plan",
    "PlanError",
    "home_item",
    "load_plan",
    "plan_from_dict",
    "plan_from_json",
    "plan_from_text",
    "plan_from_waypoints_text",
    "plan_to_dict",
    "plan_to_json",
    "plan_to_waypoints_text",
    "save_plan",
    "upload_notes",
    "with_home",
]

PLAN_SUFFIXES = (".plan",)
TEXT_SUFFIXES = (".waypoints", ".txt", ".mission")
_KNOWN = (
    "a QGroundControl .plan (JSON), 'QGC WPL 110' text, 'lat lon' fence lines or MAVProxy 'RALLY ...' lines"
)


def _first_line(text: str) -> str:
    """The first line that is neither blank nor a `#` comment ("" when there is none)."""
    for line in text.splitlines():
        if line.strip() and not line.lstrip().startswith("#"):
            return line.strip()
    return ""


def plan_from_text(text: str, suffix: str = "") -> Plan:
    """Plan from the text of any format above, told by its first line (the `suffix` breaks a tie)."""
    first = _first_line(text)
    suffix = suffix.lower()
    if first.startswith(("{", "[")) or (suffix in PLAN_SUFFIXES and not first.startswith("QGC WPL")):
        return plan_from_json(text)
    if first.startswith("QGC WPL") or (suffix in TEXT_SUFFIXES and not first):
        return plan_from_waypoints_text(text)
    if is_rally_text(first):
        return plan_from_rally_text(text)
    if is_latlon_fence(first):
        return plan_from_latlon_fence_text(text)
    if suffix in TEXT_SUFFIXES:
        return plan_from_waypoints_text(text)  # refused with the header rule, naming the line
    raise PlanError(f"not a plan file geoplan reads: expected {_KNOWN}")


def _decode(raw: bytes) -> str:
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\x00" in raw[:4]:
        raise PlanError("not UTF-8 text (UTF-16/32 bytes); save it as UTF-8")
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PlanError(f"not UTF-8 text (byte {exc.start}: {exc.reason})") from None


def load_plan(path: str | Path) -> Plan:
    """Read a plan file of any format above; a `PlanError` names the file first."""
    p = Path(path)
    raw = p.read_bytes()
    try:
        return plan_from_text(_decode(raw), p.suffix)
    except PlanError as exc:
        raise PlanError(f"{p}: {exc}") from None


def upload_notes(plan: Plan, kind: str) -> list[str]:
    """What to tell a user uploading the `kind` ("mission", "fence" or "rally") of `plan`: the reader's
    notes, and the other parts the file holds, which that upload leaves off the vehicle."""
    parts = (("mission", plan.mission), ("fence", plan.fence), ("rally", plan.rally))
    others = [(name, len(items)) for name, items in parts if items and name != kind]
    if not others:
        return list(plan.notes)
    held = " and ".join(f"{n} {name} items" for name, n in others)
    send = " and ".join(f"`companion {name} upload FILE`" for name, _ in others)
    return [*plan.notes, f"the file also holds {held}: a {kind} upload leaves them off the vehicle ({send})"]


def save_plan(plan: Plan, path: str | Path) -> None:
    """Write `plan` in the format named by the suffix of `path`: `.plan`, or QGC WPL 110 for
    `.waypoints` / `.txt` / `.mission` (which holds the mission, or the fence or rally of a plan without one)."""
    p = Path(path)
    if p.suffix.lower() in PLAN_SUFFIXES:
        text = plan_to_json(plan)
    elif p.suffix.lower() in TEXT_SUFFIXES:
        text = plan_to_waypoints_text(plan)
    else:
        raise PlanError(f"{p.name}: unknown plan suffix {p.suffix!r} (use .plan or .waypoints)")
    p.write_text(text, encoding="utf-8")
