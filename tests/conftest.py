"""Shared fixtures: where the shared benchmark scenes live (tests skip where they are absent)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

# Hypothesis profiles: "ci" (the default) is derandomized, so every run draws the same examples
# and a test that passes once passes every time; "dev" draws fresh examples
# (HYPOTHESIS_PROFILE=dev). Long randomised runs live in bench/ (bench/hygiene.py, bench/pockets.py).
settings.register_profile(
    "ci", derandomize=True, deadline=None, print_blob=True, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("dev", deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
SHARED_SCENES = SHARED / "scenes"
BUNDLED_SCENES = REPO / "planner" / "data"


def shared_scene_paths(dim: int | None = None) -> list[Path]:
    """Scene files in ../shared/scenes (empty where that folder is absent)."""
    if not SHARED_SCENES.is_dir():
        return []
    paths = sorted(SHARED_SCENES.glob("*.json"))
    if dim is None:
        return paths
    return [p for p in paths if json.loads(p.read_text()).get("dim") == dim]


def shared_optimal_lengths() -> dict:
    f = SHARED / "optimal-lengths.json"
    return json.loads(f.read_text()) if f.is_file() else {}


@pytest.fixture
def shared_scenes_dir() -> Path:
    if not SHARED_SCENES.is_dir():
        pytest.skip("../shared/scenes is absent")
    return SHARED_SCENES
