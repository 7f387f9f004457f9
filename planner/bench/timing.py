"""Where the benchmark scenes live, and one cold timed plan: shared by the benchmark, the scaling study and the report.

The bundled scenes are in ``planner/data``. A larger shared set may live
outside the repository: ``$GEOPLAN_SHARED`` when set (``planner bench
--shared DIR`` sets it), else ``../shared`` beside the repository. Its
``scenes/`` folder is used when it exists; everything falls back to the
bundled scenes (or skips) when it does not.
"""

from __future__ import annotations

import os
from pathlib import Path

from planner import memo
from planner.planning import plan
from planner.result import PlanResult
from planner.scene import Scene

DATA = Path(__file__).resolve().parents[1] / "data"
REPO = Path(__file__).resolve().parents[2]  # the repository root (an editable install)
SHARED_ENV = "GEOPLAN_SHARED"


def shared_dir() -> Path:
    """The shared benchmark folder: ``$GEOPLAN_SHARED``, else ``../shared`` beside the repository (may not exist)."""
    configured = os.environ.get(SHARED_ENV)
    return Path(configured).expanduser() if configured else REPO.parent / "shared"


def shared_scenes() -> Path:
    """``scenes/`` in the shared folder (check ``is_dir()``: it is optional)."""
    return shared_dir() / "scenes"


def cold_plan(path: Path, method: str) -> PlanResult:
    """One timed plan from cold: a fresh scene (no cached per-obstacle properties) and no memoised
    geometry (`planner.memo`), so every method pays for all its preparation, as a grid method does."""
    memo.clear()
    return plan(Scene.load(path), method=method)
