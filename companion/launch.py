"""The `companion` console script and `python -m companion`: an interrupt at any moment is one line.

The modules take about a second to load, and SIGINT (or SIGTERM) while they do would print a
KeyboardInterrupt traceback from whichever import it hit. `main` installs its handlers before it
imports anything of the companion's (the handlers are the planner's, `planner.launch`); `companion.cli.main` then puts the usual handling back, and
an interrupt that still escapes it (parsing the arguments, printing --help) is caught here too.
Exit status 130 for SIGINT, 143 for SIGTERM, with one line on stderr.
"""

from __future__ import annotations

import signal

from planner.launch import Interrupted, quiet_exit, stop_while_loading


def main() -> int:
    signal.signal(signal.SIGINT, stop_while_loading)
    signal.signal(signal.SIGTERM, stop_while_loading)
    try:
        from companion.cli.main import main as cli_main

        return cli_main()
    except Interrupted as exc:
        return quiet_exit(exc.signum, "companion")
    except KeyboardInterrupt:
        return quiet_exit(signal.SIGINT, "companion")
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the process is ending: a late Ctrl-C is no traceback
