"""Progress of a long benchmark run: one line on stderr, redrawn in place, only when stderr is a terminal.

Piped or captured output (a log, a test) stays clean: there nothing is
written at all. Drawing happens between timed plans, never inside one.

>>> import io
>>> p = Progress(3, stream=io.StringIO())  # not a terminal: silent
>>> p.enabled
False
>>> p.advance("fig9-rectangles subgoal"); p.done == 1
True
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

_REDRAW_S = 0.1  # at most ten redraws a second


class Progress:
    """`[done/total] label  elapsed, ETA` on one line of `stream` (default stderr)."""

    def __init__(
        self, total: int = 0, *, stream: TextIO | None = None, enabled: bool | None = None, title: str = ""
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty and isatty())
        self.enabled = enabled
        self.total = total
        self.done = 0
        self.title = title
        self._t0 = time.perf_counter()
        self._last_draw = 0.0
        self._width = 0  # of the line drawn last, to blank it out
        self._fixed = False

    def expect(self, total: int) -> None:
        """The whole run's steps, known up front: the stages' own `add` calls are then ignored."""
        self.total = total
        self._fixed = True

    def add(self, steps: int) -> None:
        """A stage announces its steps (ignored after `expect`)."""
        if not self._fixed:
            self.total += steps

    def advance(self, label: str, steps: int = 1) -> None:
        """`steps` more are done; `label` says what is running now."""
        self.done += steps
        now = time.perf_counter()
        if self.enabled and (now - self._last_draw >= _REDRAW_S or self.done >= self.total):
            self._last_draw = now
            self._draw(label, now - self._t0)

    def note(self, text: str) -> None:
        """A line that stays (a stage finished, a file written), printed above the progress line."""
        if not self.enabled:
            return
        self._clear()
        print(text, file=self.stream, flush=True)

    def close(self) -> None:
        """Blank the progress line."""
        if self.enabled:
            self._clear()

    def _draw(self, label: str, elapsed: float) -> None:
        total = max(self.total, self.done)
        eta = ""
        if 0 < self.done < total:
            eta = f", about {elapsed / self.done * (total - self.done):.0f} s left"
        head = f"{self.title}: " if self.title else ""
        line = f"{head}[{self.done}/{total}] {label}  {elapsed:.0f} s{eta}"
        pad = max(0, self._width - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._width = len(line)

    def _clear(self) -> None:
        if self._width:
            self.stream.write("\r" + " " * self._width + "\r")
            self.stream.flush()
            self._width = 0

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
