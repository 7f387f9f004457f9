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
from companion.geo.fence_world import fence_to_world
from companion.geo.geodesy import to_enu
from companion.geo.track import TrackClearance, track_clearance
from companion.sitl import survey
from companion.sitl.ardupilot import ArduPilotSitl, missing_reason
from companion.sitl.flight import Flight, flight_params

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


def clearance_of(flight: Flight, margin_m: float = 0.0) -> TrackClearance:
    """The flown track (airborne part) against the survey fence."""
    world = fence_to_world(survey.fence_items(), survey.HOME, None, margin_m)
    home = survey.HOME
    airborne = flight.track[flight.track[:, 3] > 2.0]
    enu = to_enu(list(zip(airborne[:, 1], airborne[:, 2], airborne[:, 3] + home.alt_m)), home)
    return track_clearance(world, enu)
