"""What the planner's command lines share: the help layout that keeps the exit-status table, the version.

Light on purpose (argparse and importlib only): `planner --version` and
`planner bench --help` load no planning code for it.
"""

from __future__ import annotations

import argparse
import importlib.metadata


class HelpFormatter(argparse.HelpFormatter):
    """argparse's wrapping for descriptions and help, with an epilog table (`exit status:`) kept as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("exit status:"):
            return "\n".join(indent + line for line in text.splitlines())
        return super()._fill_text(text, width, indent)


def package_version() -> str:
    """geoplan's installed version (the package metadata), or "unknown" when run from a bare tree."""
    try:
        return importlib.metadata.version("geoplan")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"
