"""Real PX4 SITL (SIH) for the end-to-end tests: instances, the companion CLI against them, flights.

The build comes from `GEOPLAN_PX4_SITL` (see companion/sitl/px4.py); without
it every test here skips with the reason. One instance at a time (the
machine's cores are shared): each test starts its own and always stops it.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from companion.files.plans import save_plan
from companion.sitl import px4_survey, survey
from companion.sitl.flight import survey_clearance
from companion.sitl.px4 import Px4Sitl, missing_reason

VEHICLES = ("quad", "plane")
SPEED_FACTOR = {"quad": 10.0, "plane": 10.0}
MARGIN_M = {"quad": 5.0, "plane": 8.0}
# Report-only geofence (GF_ACTION 1: warn): the flight is judged by its track, not stopped by a breach.
PARAMS: dict[str, float] = {"GF_ACTION": 1}


def start_sitl(vehicle: str, **overrides: float) -> Px4Sitl:
    reason = missing_reason()
    if reason:
        pytest.skip(reason)
    home = survey.HOME
    return Px4Sitl(
        vehicle,
        speed_factor=SPEED_FACTOR[vehicle],
        home=(home.lat_deg, home.lon_deg, home.alt_m),
        params={**PARAMS, **overrides},
    ).start()


# PX4 drops a mission transfer after 5 s of its own (simulated) time without the next message: at
# speed factor N the companion's per-step timeout must stay under 5 / N wall seconds, or one lost
# datagram (the onboard link streams thousands a second at N = 10) ends the transfer.
TRANSFER_TIMEOUT_S = 0.3


def companion(*args: str, cwd: Path | None = None, timeout_s: float = 120.0) -> subprocess.CompletedProcess:
    """Run the companion command line as a user would (in `cwd`, where its backups go)."""
    extra = ["--timeout", str(TRANSFER_TIMEOUT_S)] if "--connect" in args and args[0] != "params" else []
    return subprocess.run(
        [sys.executable, "-m", "companion", *args, *extra],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        cwd=cwd,
    )


def write_survey(tmp_path: Path, vehicle: str) -> Path:
    path = tmp_path / f"survey-px4-{vehicle}.plan"
    save_plan(px4_survey.survey_plan(vehicle), path)
    return path


clearance_of = survey_clearance  # the flown track against the survey fence
