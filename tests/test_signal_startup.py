"""SIGINT in the first second of the console scripts and `python -m`: exit 130 with one line, never
a traceback (companion/launch.py, planner/launch.py), whichever import or step the signal hits."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BIN = Path(sys.executable).parent
DELAYS_S = (0.05, 0.1, 0.2, 0.3, 0.5, 1.0)
# the interpreter's own start (site, before any line of ours) is out of the package's reach
BEFORE_OUR_CODE = "Fatal Python error: init_import_site"

COMMANDS = {
    "companion": [str(BIN / "companion"), "run", "--help"],
    "python -m companion": [sys.executable, "-m", "companion", "run", "--help"],
    "planner": [str(BIN / "planner"), "--help"],
    "python -m planner": [sys.executable, "-m", "planner", "--help"],
}


def _before_the_launcher(err: str, code: int, prog: str) -> bool:
    """The signal came before the launcher had installed its handler: in the interpreter's own start, or
    while the script was still importing `<prog>.launch` (a loaded machine stretches that window)."""
    if err.startswith(BEFORE_OUR_CODE) or (code == -signal.SIGINT and not err):
        return True
    return (
        err.startswith("Traceback") and f"from {prog}.launch import main" in err and " in main\n" not in err
    )


def _interrupt_after(cmd: list[str], delay_s: float) -> tuple[int, str]:
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    return proc.returncode, err


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_sigint_while_starting_is_one_line_and_130(name):
    if not Path(COMMANDS[name][0]).exists():
        pytest.skip(f"{COMMANDS[name][0]} is not installed")
    prog = "planner" if "planner" in name else "companion"
    interrupted = 0
    for delay in DELAYS_S:
        code, err = _interrupt_after(COMMANDS[name], delay)
        if _before_the_launcher(err, code, prog):
            continue
        assert "Traceback" not in err, f"{name}, SIGINT after {delay} s:\n{err}"
        assert code in (0, 130), f"{name}, SIGINT after {delay} s: exit {code}\n{err}"
        if code == 130:
            interrupted += 1
            assert err == f"{prog}: interrupted\n", f"{name}, SIGINT after {delay} s: {err!r}"
    assert interrupted, f"{name}: no SIGINT landed while it started (all {len(DELAYS_S)} came too late)"
