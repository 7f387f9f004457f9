"""The companion's error roots.

- `CompanionError`: every error the companion raises on purpose.
- `InputError`: bad input (a plan file, a fence, a config, a parameter or
  option value); the message names the item and the rule it breaks. The
  fence, plan-file, config, limits, geodesy and mission-planning errors
  derive from it, and it is a `ValueError` as they were.

MAVLink link and transfer errors (`companion.mavlink.errors.LinkError` and
its subclasses) derive from `CompanionError` too.
"""


class CompanionError(Exception):
    """An error the companion raises on purpose."""


class InputError(CompanionError, ValueError):
    """Bad input: the message names the item and the rule."""


__all__ = ["CompanionError", "InputError"]
