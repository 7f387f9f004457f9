"""QGroundControl ComplexItems in a `.plan` mission: expanded to the simple items the file stores.

QGC's transect-style items (`survey`, `CorridorScan`, and any other
complex item with a `TransectStyleComplexItem` object) store the mission
items QGC generated for them in `TransectStyleComplexItem.Items`, SimpleItems
like any other, so nothing is recomputed here: the survey is read as those
items, and a note says so. An item that stores no generated items cannot be
read: a `StructureScan`, a fixed-wing or VTOL landing pattern (QGC computes
their items when it opens the plan, from the polygon, layers and camera),
or a survey saved without its `Items` (the refusal names the item and why).
"""

from __future__ import annotations

from typing import Any

from companion.files.model import PlanError
from companion.files.values import short

#: Complex items whose generated items QGC does not store in the file.
GENERATED_ON_LOAD = ("StructureScan", "fwLandingPattern", "vtolLandingPattern")

_HOW_TO = (
    "open the plan in QGroundControl, upload it, and read it back with `companion mission download FILE.plan`"
)


def expand(raw_items: list[Any], notes: list[str]) -> list[tuple[Any, str]]:
    """The mission's items as (SimpleItem document, where) pairs, each ComplexItem replaced by its stored
    items; one note per expanded item. `where` names the item for messages: "mission item 3", or
    "mission item 1 (survey) item 4" for the fifth stored item of the survey at index 1."""
    out: list[tuple[Any, str]] = []
    for index, raw in enumerate(raw_items):
        where = f"mission item {index}"
        if not (isinstance(raw, dict) and raw.get("type") == "ComplexItem"):
            out.append((raw, where))
            continue
        kind = raw.get("complexItemType")
        name = kind if isinstance(kind, str) and kind else "?"
        stored = _stored_items(raw, where, name)
        out += [(item, f"{where} ({name}) item {k}") for k, item in enumerate(stored)]
        notes.append(
            f"{where}: {name} expanded to the {len(stored)} mission items QGroundControl stored for it "
            "(TransectStyleComplexItem.Items); its polygon and camera settings are not part of the mission"
        )
    return out


def _stored_items(raw: dict[str, Any], where: str, name: str) -> list[Any]:
    transect = raw.get("TransectStyleComplexItem")
    if transect is None:
        if name in GENERATED_ON_LOAD:
            raise PlanError(
                f"{where}: ComplexItem {name} stores no mission items (QGroundControl generates them when "
                f"it opens the plan); {_HOW_TO}"
            )
        raise PlanError(
            f"{where}: ComplexItem {short(raw.get('complexItemType'))} is not supported: it has no "
            f"TransectStyleComplexItem with stored items; {_HOW_TO}"
        )
    if not isinstance(transect, dict):
        raise PlanError(f"{where}: {name} TransectStyleComplexItem must be an object")
    items = transect.get("Items")
    if items is None:
        raise PlanError(
            f"{where}: {name} has no stored items (TransectStyleComplexItem.Items is missing), so its "
            f"mission is unknown; save the plan again in QGroundControl, or {_HOW_TO}"
        )
    if not isinstance(items, list):
        raise PlanError(f"{where}: {name} TransectStyleComplexItem.Items must be a list")
    if not items:
        raise PlanError(f"{where}: {name} TransectStyleComplexItem.Items is empty: the survey has no mission")
    for k, item in enumerate(items):
        if isinstance(item, dict) and item.get("type") == "ComplexItem":
            raise PlanError(f"{where} ({name}) item {k}: a ComplexItem inside a ComplexItem is not supported")
    return items
