"""Real ArduPilot SITL for the end-to-end tests: instances, the companion CLI against them, flights.

The binaries come from `GEOPLAN_ARDUPILOT_SITL` (see companion/sitl/ardupilot.py);
without them every test here skips with the reason.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from companion.files.plans import save_plan
from companion.sitl import survey
from companion.sitl.ardupilot import ArduPilotSitl, missing_reason
from companion.sitl.flight import flight_params, survey_clearance

SPEEDUP = {"copter": 20.0, "plane": 10.0}
MARGIN_M = {"copter": 5.0, "plane": 8.0}
PROFILE = {"copter": survey.COPTER, "plane": survey.PLANE}


def start_sitl(vehicle: str, **overrides: float) -> ArduPilotSitl:
    reason = missing_reason(vehicle)
    if reason:
        pytest.skip(reason)
    params = {**flight_params(vehicle, MARGIN_M[vehicle]), **overrides}
    return ArduPilotSitl(
        vehicle,
        speedup=SPEEDUP[vehicle],
        home=(survey.HOME.lat_deg, survey.HOME.lon_deg, survey.HOME.alt_m, 0.0),
        params=params,
    ).start()


def companion(*args: str, cwd: Path | None = None, timeout_s: float = 240.0) -> subprocess.CompletedProcess:
    """Run the companion command line as a user would (in `cwd`, where its backups go)."""
    return subprocess.run(
        [sys.executable, "-m", "companion", *args], capture_output=True, text=True, timeout=timeout_s, cwd=cwd
    )


def write_survey(tmp_path: Path, vehicle: str) -> Path:
    path = tmp_path / f"survey-{vehicle}.plan"
    save_plan(survey.survey_plan(PROFILE[vehicle]), path)
    return path


clearance_of = survey_clearance  # the flown track against the survey fence
