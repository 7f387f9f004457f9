"""The companion's error roots.

- `CompanionError`: every error the companion raises on purpose.
- `InputError`: bad input (a plan file, a fence, a config, a parameter or
  option value); the message names the item and the rule it breaks. The
  fence, plan-file, config, limits, geodesy and mission-planning errors
  derive from it, and it is a `ValueError` as they were.

MAVLink link and transfer errors (`companion.mavlink.errors.LinkError` and
its subclasses) derive from `CompanionError` too.
"""

from __future__ import annotations

from pathlib import Path


class CompanionError(Exception):
    """An error the companion raises on purpose."""


class InputError(CompanionError, ValueError):
    """Bad input: the message names the item and the rule."""


def read_bounded(path: Path, limit: int, what: str, error: type[InputError]) -> bytes:
    """The bytes of a file the user names, refused as `error` (naming the file) when it cannot be read
    or holds more than `limit` bytes: too big for `what`, it is the wrong file."""
    try:
        with path.open("rb") as f:
            raw = f.read(limit + 1)
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror or exc}") from None
    if len(raw) > limit:
        raise error(f"{path}: over {limit} bytes, not {what}")
    return raw


__all__ = ["CompanionError", "InputError", "read_bounded"]
