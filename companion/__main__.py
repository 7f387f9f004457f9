"""`python -m companion`: the same command line as the `companion` console script
(`companion.launch`: an interrupt while the modules load is one line, exit 130, no traceback)."""

import sys

from companion.launch import main

sys.exit(main())
