"""The integrator commands' argument parsing: FILE may follow the connection options."""

from pathlib import Path

import pytest

from companion.cli import parse_args


@pytest.mark.parametrize(
    "argv",
    [
        ["mission", "upload", "--connect", "udpout:127.0.0.1:1", "m.plan"],
        ["mission", "upload", "m.plan", "--connect", "udpout:127.0.0.1:1"],
        ["mission", "--connect", "udpout:127.0.0.1:1", "upload", "m.plan"],
    ],
)
def test_file_is_taken_wherever_it_stands(argv):
    args = parse_args(argv)
    assert args.action == "upload" and args.file == Path("m.plan")
    assert args.connect == "udpout:127.0.0.1:1"


def test_download_without_file_and_unknown_arguments_refused():
    assert parse_args(["fence", "download", "-c", "udpout:127.0.0.1:1"]).file is None
    with pytest.raises(SystemExit):
        parse_args(["mission", "upload", "-c", "udpout:127.0.0.1:1", "a.plan", "b.plan"])
    with pytest.raises(SystemExit):
        parse_args(["mission", "upload", "--bogus"])
