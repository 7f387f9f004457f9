"""`python -m companion`: the same command line as the `companion` console script.

SIGINT and SIGTERM while the modules are still loading end the process at once (exit 130 / 143),
without a traceback; `companion.cli.main` then puts the usual handling back.
"""

import signal
import sys


def _stop_while_loading(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


signal.signal(signal.SIGINT, _stop_while_loading)
signal.signal(signal.SIGTERM, _stop_while_loading)

from companion.cli import main  # noqa: E402 - after the handlers: loading takes about a second

sys.exit(main())
