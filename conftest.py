"""Settings for every test run: hypothesis derandomised, so a run on a fresh clone is the same every time.

`HYPOTHESIS_PROFILE=explore` searches with fresh random seeds (long random
runs belong in bench/, not in the test command).
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("ci", derandomize=True, deadline=None, print_blob=True)
settings.register_profile("explore", deadline=None, max_examples=1000)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
