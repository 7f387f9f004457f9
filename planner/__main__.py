"""`python -m planner ...` runs the command line (`planner.launch`: an interrupt is one line, exit 130)."""

import sys

from planner.launch import main

sys.exit(main())
