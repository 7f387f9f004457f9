"""A signal while the console scripts and `python -m` load: exit 130 (SIGINT) or 143 (SIGTERM) with one
line, never a traceback (companion/launch.py, planner/launch.py).

What the product guarantees starts when the launcher's `main` has installed its handlers; before that
the interpreter's own start and `import planner` are Python's, not ours. The test therefore does not
guess a delay after the start: it freezes the child (SIGSTOP), reads the handlers the kernel records for
it (`SigCgt` in /proc/PID/status) and sends the signal only once the launcher's SIGTERM handler is there
(Python installs none of its own for SIGTERM). From that moment on every outcome must be ours.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
# after the handlers are in place: at once (the modules still loading), then later (the command running
# or finished: --help exits 0)
DELAYS_S = (0.0, 0.02, 0.05, 0.1, 0.3)
TRIES = 20  # starts that may finish loading between two looks before the handlers are seen

COMMANDS = {
    "companion": [str(BIN / "companion"), "run", "--help"],
    "python -m companion": [sys.executable, "-m", "companion", "run", "--help"],
    "planner": [str(BIN / "planner"), "--help"],
    "python -m planner": [sys.executable, "-m", "planner", "--help"],
}

pytestmark = pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs Linux /proc")


def _catches(pid: int, signum: int) -> bool | None:
    """Whether the process has a handler for `signum` (None once it has gone)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    for line in status.splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    return None


def _signal_once_handled(cmd: list[str], signum: int, delay_s: float) -> tuple[int, str] | None:
    """Start `cmd`, send `signum` `delay_s` after the launcher's handlers are seen; (exit status, stderr),
    or None when the command finished loading before a look found them."""
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    seen = False
    try:
        while proc.poll() is None:
            os.kill(proc.pid, signal.SIGSTOP)
            seen = bool(_catches(proc.pid, signal.SIGTERM))
            if seen and delay_s == 0.0:
                os.kill(proc.pid, signum)  # delivered while frozen in the loading window, on SIGCONT
            os.kill(proc.pid, signal.SIGCONT)
            if seen:
                break
            time.sleep(0.001)
        if seen and delay_s > 0.0:
            time.sleep(delay_s)
            if proc.poll() is None:
                proc.send_signal(signum)
    except ProcessLookupError:
        pass
    _, err = proc.communicate(timeout=30)
    return (proc.returncode, err) if seen else None


def _run(name: str, signum: int, delay_s: float) -> tuple[int, str]:
    for _ in range(TRIES):
        got = _signal_once_handled(COMMANDS[name], signum, delay_s)
        if got is not None:
            return got
    pytest.fail(f"{name}: the launcher's handlers were never seen in {TRIES} starts")


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_sigint_once_the_launcher_runs_is_one_line_and_130(name):
    if not Path(COMMANDS[name][0]).exists():
        pytest.skip(f"{COMMANDS[name][0]} is not installed")
    prog = "planner" if "planner" in name else "companion"
    interrupted = 0
    for delay in DELAYS_S:
        code, err = _run(name, signal.SIGINT, delay)
        assert "Traceback" not in err and "Exception ignored" not in err, f"{name}, SIGINT +{delay} s:\n{err}"
        assert code in (0, 130), f"{name}, SIGINT {delay} s after the handlers: exit {code}\n{err}"
        if code == 130:
            interrupted += 1
            assert err == f"{prog}: interrupted\n", f"{name}, SIGINT +{delay} s: {err!r}"
    # at once is inside the loading window by construction: at least that one is an interrupt
    assert interrupted, f"{name}: no SIGINT interrupted it"


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_sigterm_while_loading_is_one_line_and_143(name):
    if not Path(COMMANDS[name][0]).exists():
        pytest.skip(f"{COMMANDS[name][0]} is not installed")
    prog = "planner" if "planner" in name else "companion"
    code, err = _run(name, signal.SIGTERM, 0.0)
    assert "Traceback" not in err and "Exception ignored" not in err, f"{name}, SIGTERM:\n{err}"
    assert (code, err) == (143, f"{prog}: terminated\n"), f"{name}, SIGTERM while loading: exit {code}\n{err}"
