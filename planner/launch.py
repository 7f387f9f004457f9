"""The `planner` console script and `python -m planner`: an interrupt at any moment is one line.

The modules take about a second to load, and SIGINT (or SIGTERM) while they do would print a
KeyboardInterrupt traceback from whichever import it hit. `main` installs its handlers before it
imports anything of the planner's (`planner/__init__.py` loads its names lazily), and
then takes SIGINT as KeyboardInterrupt again: one while planning or printing is caught here too.
Exit status 130 for SIGINT, 143 for SIGTERM, with one line on stderr.
"""

from __future__ import annotations

import os
import signal


class Interrupted(BaseException):
    """A signal while loading: a BaseException, so no `except Exception` in an import swallows it."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def stop_while_loading(signum: int, frame: object) -> None:
    """Raise `Interrupted`, unless the signal landed in a weakref callback of the import system (its
    exception would be printed as "Exception ignored" and lost): then raise it 5 ms later, from SIGALRM."""
    code = getattr(frame, "f_code", None)
    if code is not None and code.co_name == "cb" and "importlib" in code.co_filename:
        signal.signal(signal.SIGALRM, lambda _s, f: stop_while_loading(signum, f))
        signal.setitimer(signal.ITIMER_REAL, 0.005)
        return
    raise Interrupted(signum)


def quiet_exit(signum: int, prog: str = "planner") -> int:
    """One line on stderr (written directly: a print could be the call the signal interrupted)."""
    word = "interrupted" if signum == signal.SIGINT else "terminated"
    os.write(2, f"{prog}: {word}\n".encode())
    return 128 + signum


def main() -> int:
    signal.signal(signal.SIGINT, stop_while_loading)
    signal.signal(signal.SIGTERM, stop_while_loading)
    try:
        from planner.cli import main as cli_main

        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        return cli_main()
    except Interrupted as exc:
        return quiet_exit(exc.signum)
    except KeyboardInterrupt:
        return quiet_exit(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # the process is ending: a late Ctrl-C is no traceback
