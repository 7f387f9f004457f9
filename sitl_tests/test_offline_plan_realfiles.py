"""`companion plan` on mission files other people's tools wrote (../shared/realfiles, MANIFEST.tsv).

- Every `.plan` there: planned (exit 0) or refused in exactly one line
  naming the file and the reason (exit 1), never a traceback; the files
  MANIFEST.tsv notes as NEGATIVE are refused. A planned one keeps the margin
  from every zone of its fence (shapely, from the file's own fence items),
  keeps its fence and rally points, and opens in MAVSDK's QGroundControl
  importer with the same item counts.
- Every real mission the reader reads, with a stay-out circle put on its
  longest leg: the same rules, on real frames, commands and jumps.

The files are read where they lie (GEOPLAN_REALFILES, else ../shared/realfiles
beside the checkout) and never copied; absent, the tests skip saying so.
"""

from __future__ import annotations

import asyncio
import json
import math
import os
from dataclasses import replace
from pathlib import Path

import pytest

from companion.cli.main import main
from companion.files.plans import PlanError, load_plan, save_plan
from companion.geo.geodesy import GeoPoint, enu_to_horizontal, horizontal_to_enu
from companion.mavlink.command_ids import TAKEOFF_COMMANDS
from companion.mavlink.items import FENCE, MissionItem
from tests.test_offline_plan import TOL_M, route_clearance

REALFILES = Path(
    os.environ.get("GEOPLAN_REALFILES") or Path(__file__).resolve().parents[1].parent / "shared" / "realfiles"
)
MARGIN_M = 5.0  # companion plan's default margin (no parameter file: no FENCE_MARGIN)
CIRCLE_EXCL = 5004


def manifest() -> dict[str, str]:
    """local_path -> note, from MANIFEST.tsv."""
    path = REALFILES / "MANIFEST.tsv"
    if not path.is_file():
        return {}
    rows = [line.split("\t") for line in path.read_text(encoding="utf-8").splitlines()[1:] if line.strip()]
    return {r[0]: r[5] if len(r) > 5 else "" for r in rows}


def negative(path: Path) -> bool:
    return manifest().get(path.relative_to(REALFILES).as_posix(), "").startswith("NEGATIVE")


def real_files(pattern: str) -> list:
    if not REALFILES.is_dir():
        return [
            pytest.param(
                None, marks=pytest.mark.skip(reason=f"{REALFILES} is absent (set GEOPLAN_REALFILES)")
            )
        ]
    return [pytest.param(p, id=p.relative_to(REALFILES).as_posix()) for p in sorted(REALFILES.rglob(pattern))]


def holds_fence_and_mission(path: Path) -> bool:
    """From the JSON itself, not the reader: mission items and a fence polygon or circle."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8-sig"))
    except ValueError:
        return False
    fence = doc.get("geoFence") or {}
    zones = (
        len(fence.get("polygons") or []) + len(fence.get("circles") or []) + len(fence.get("polygon") or [])
    )
    return bool((doc.get("mission") or {}).get("items")) and zones > 0


def companion_plan(argv: list[str], capsys) -> tuple[int, list[str], list[str]]:
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out.splitlines(), err.splitlines()


def show(request, capsys, line: str) -> None:
    """A figure on the terminal under `pytest -s` (the outcomes summed up in docs/offline-plan.md)."""
    if request.config.option.capture == "no":
        with capsys.disabled():
            print(line)


def check_outcome(src: Path, out: Path, code: int, lines: list[str], err: list[str], fence_from: Path) -> str:
    """The rules every outcome keeps; a line for the figures."""
    assert not any("Traceback" in line for line in lines + err), err
    if code == 1:
        errors = [line for line in err if line.startswith("companion plan: error: ")]
        assert len(errors) == 1 and err[-1] == errors[0], err
        assert src.name in errors[0], errors[0]  # the file named
        assert not out.exists()
        return "refused: " + errors[0].removeprefix("companion plan: error: ").replace(f"{src.parent}/", "")
    assert code == 0, err
    given, planned = load_plan(fence_from), load_plan(out)
    assert planned.fence == given.fence and planned.rally == given.rally
    assert planned.home is not None
    least = route_clearance(planned.mission, given.fence, planned.home)
    assert least >= MARGIN_M - TOL_M, f"{src.name}: the planned route comes {least:.2f} m from a zone"
    return f"planned: {lines[0]}; closest {least:.1f} m (margin {MARGIN_M:g} m)"


@pytest.mark.parametrize("src", real_files("*.plan"))
def test_companion_plan_on_every_real_plan(src: Path, tmp_path, capsys, request):
    out = tmp_path / "planned.plan"
    code, lines, err = companion_plan(["plan", src, "--out", out], capsys)
    figure = check_outcome(src, out, code, lines, err, src)
    if negative(src):
        assert code == 1, f"{src.name} is broken on purpose and must be refused"
    if code == 1 and holds_fence_and_mission(src):
        assert "planner error" not in figure, figure  # a fence and a mission: planned, or a rule named
    show(request, capsys, f"{src.relative_to(REALFILES)}: {figure}")


# ---------------------------------------------------------------- real missions round a zone on their route


def positions_enu(mission: list[MissionItem], home: GeoPoint) -> list[tuple[bool, tuple[float, float]]]:
    """(is a takeoff, east/north) of home and every position item with a position."""
    pts = [it for it in mission[1:] if it.is_position and not (it.lat_deg == 0.0 and it.lon_deg == 0.0)]
    if not pts:
        return []
    e, n = horizontal_to_enu([p.lat_deg for p in pts], [p.lon_deg for p in pts], home)
    return [(False, (0.0, 0.0))] + [
        (p.command in TAKEOFF_COMMANDS, (float(x), float(y))) for p, x, y in zip(pts, e, n)
    ]


def zone_on_longest_leg(mission: list[MissionItem], home: GeoPoint) -> MissionItem | None:
    """A stay-out circle on the middle of the mission's longest leg, clear of every waypoint by the margin
    and a corner buffer (None when the legs are too short for one). Not on a leg into or out of a takeoff:
    the planner does not route the climb, and where the vehicle goes from there depends on the firmware."""
    marked = positions_enu(mission, home)
    legs = [
        (math.dist(a, b), a, b)
        for (ta, a), (tb, b) in zip(marked, marked[1:])
        if not (ta or tb) and math.dist(a, b) < 20_000
    ]
    pts = [p for _, p in marked]
    if not legs:
        return None
    length, a, b = max(legs)
    centre = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
    room = min(math.dist(centre, p) for p in pts) - MARGIN_M - 25.0
    radius = min(length / 6, 60.0, room)
    if radius < 3.0:
        return None
    lat, lon = enu_to_horizontal(centre[0], centre[1], home)
    return MissionItem(
        0, CIRCLE_EXCL, 0, (float(radius), 0, 0, 0), float(lat), float(lon), 0.0, mission_type=FENCE
    )


@pytest.mark.parametrize("src", real_files("*.*"))
def test_real_missions_round_a_zone_on_their_route(src: Path, tmp_path, capsys, request):
    if src.name in ("MANIFEST.tsv", "README.md"):
        pytest.skip("not a mission file")
    try:
        plan = load_plan(src)
    except (PlanError, OSError) as exc:
        pytest.skip(f"the reader refuses it: {exc}")
    if plan.home is None or len(positions_enu(plan.mission, plan.home)) < 2:
        pytest.skip("no mission with a home and a position to plan")
    zone = zone_on_longest_leg(plan.mission, plan.home)
    if zone is None:
        pytest.skip("no leg long enough to put a zone on")
    given = tmp_path / f"{src.stem}.plan"
    save_plan(replace(plan, fence=[zone]), given)
    out = tmp_path / "planned.plan"
    code, lines, err = companion_plan(["plan", given, "--out", out], capsys)
    figure = check_outcome(given, out, code, lines, err, given)
    show(request, capsys, f"{src.relative_to(REALFILES)} (+ a {zone.params[0]:.0f} m circle): {figure}")


# ---------------------------------------------------------------- an independent reader


async def test_planned_real_plans_open_in_mavsdk(tmp_path, mission_raw, capsys):
    """MAVSDK's QGroundControl importer reads every planned real file (as it is, and with a zone put on its
    route) with our item counts."""
    from companion.cli.main import parse_args

    if not REALFILES.is_dir():
        pytest.skip(f"{REALFILES} is absent (set GEOPLAN_REALFILES)")
    inputs = sorted(REALFILES.rglob("*.plan"))
    for k, src in enumerate(sorted(REALFILES.rglob("*.*"))):  # the real missions with a zone on their route
        try:
            plan = load_plan(src)
        except (PlanError, OSError):
            continue
        zone = zone_on_longest_leg(plan.mission, plan.home) if plan.home is not None else None
        if zone is not None:
            save_plan(replace(plan, fence=[zone]), tmp_path / f"zoned-{k}.plan")
            inputs.append(tmp_path / f"zoned-{k}.plan")
    planned = []
    for k, src in enumerate(inputs):
        out = tmp_path / f"planned-{k}.plan"
        args = parse_args(["plan", str(src), "--out", str(out)])
        try:
            await args.handler(args)
        except Exception:
            continue  # refused: the tests above check how
        planned.append(out)
    capsys.readouterr()
    if not planned:
        pytest.skip("no real .plan file is planned (none holds a fence and a mission the reader reads)")
    for out in planned:
        ours = load_plan(out)
        theirs = await asyncio.wait_for(mission_raw.import_qgroundcontrol_mission(str(out)), 10)
        assert len(theirs.mission_items) == len(ours.mission), out.name  # home first, as ours
        assert len(theirs.geofence_items) == len(ours.fence), out.name
        assert len(theirs.rally_items) == len(ours.rally), out.name
        assert [m.command for m in theirs.mission_items[1:]] == [it.command for it in ours.mission[1:]]
    assert len(planned) >= 10  # the real files planned (docs/offline-plan.md: the figures)
