"""The `companion` command line (`main`): integrator commands in `commands`, the service's in `service_commands`."""

from companion.cli.main import build_parser, main, parse_args

__all__ = ["build_parser", "main", "parse_args"]
