"""The `companion` command line: one connection-option set, FILE after the options, --json, help."""

import json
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


# ---------------------------------------------------------------- one connection-option set

VEHICLE_COMMANDS = [
    ["params"],
    ["mission", "download"],
    ["fence", "upload", "f.plan"],
    ["rally", "clear"],
    ["run"],
    ["plan-once"],
]


@pytest.mark.parametrize("command", VEHICLE_COMMANDS, ids=lambda c: c[0])
def test_every_vehicle_command_takes_the_same_connection_options(command, tmp_path):
    key = tmp_path / "key"
    argv = [
        *command,
        "--connect",
        "tcp:127.0.0.1:5760",
        "--signing-key-file",
        str(key),
        "--system-id",
        "7",
        "--component-id",
        "195",
        "--wait",
        "3",
        "--timeout",
        "0.5",
    ]
    args = parse_args(argv)
    assert (args.connect, args.signing_key_file) == ("tcp:127.0.0.1:5760", str(key))
    assert (args.system_id, args.component_id, args.wait, args.timeout) == (7, 195, 3.0, 0.5)
    assert parse_args([*command, "-c", "udpout:127.0.0.1:1"]).connect == "udpout:127.0.0.1:1"


@pytest.mark.parametrize("command", [*VEHICLE_COMMANDS, ["sim"]], ids=lambda c: c[0])
def test_signing_key_on_the_command_line_is_refused(command, capsys):
    with pytest.raises(SystemExit) as exit_:
        parse_args([*command, "--signing-key", "secret"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "--signing-key-file" in err and "process list" in err


def test_service_flags_reach_the_service_configuration(tmp_path):
    from companion.service.config import config_from_args

    args = parse_args(
        ["plan-once", "-c", "tcp:127.0.0.1:5760", "--system-id", "3", "--wait", "4", "--timeout", "0.7"]
    )
    conn = config_from_args(args).connection
    assert (conn.url, conn.system_id, conn.heartbeat_timeout_s, conn.transfer_timeout_s) == (
        "tcp:127.0.0.1:5760",
        3,
        4.0,
        0.7,
    )


def test_integrator_defaults_and_bad_values(tmp_path):
    from companion.cli.options import DEFAULT_CONNECT, connect_config, connect_url
    from companion.errors import InputError

    args = parse_args(["params"])
    assert connect_url(args) == DEFAULT_CONNECT
    cfg = connect_config(args)
    assert (cfg.system_id, cfg.component_id, cfg.signing, cfg.heartbeat_timeout_s) == (1, 191, None, 10.0)
    with pytest.raises(InputError, match="--system-id 0"):
        connect_config(parse_args(["params", "--system-id", "0"]))
    with pytest.raises(InputError, match="--wait"):
        connect_config(parse_args(["params", "--wait", "0"]))
    with pytest.raises(InputError, match="--signing-key-file .*cannot read"):
        connect_config(parse_args(["params", "--signing-key-file", str(tmp_path / "absent")]))
    empty = tmp_path / "empty"
    empty.write_text("\n")
    with pytest.raises(InputError, match="empty"):
        connect_config(parse_args(["params", "--signing-key-file", str(empty)]))


def test_version_and_help_name_every_argument_and_the_exit_status(capsys):
    import importlib.metadata

    from companion.cli import build_parser

    with pytest.raises(SystemExit) as exit_:
        parse_args(["--version"])
    assert exit_.value.code == 0
    assert importlib.metadata.version("geoplan") in capsys.readouterr().out
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        assert "exit status:" in (p.epilog or ""), name
        for action in p._actions:
            if action.help != "==SUPPRESS==":
                assert action.help, f"companion {name}: {action.dest} has no help"


# ---------------------------------------------------------------- against the simulated vehicle


async def _run(argv: list[str]) -> int:
    args = parse_args(argv)
    return await args.handler(args)


@pytest.fixture
async def sim_url():
    from companion.sim import SimConfig, SimVehicle

    sim = SimVehicle(SimConfig())
    await sim.start("udpin:127.0.0.1:0")
    assert sim.address is not None
    yield sim, f"udpout:127.0.0.1:{sim.address[1]}"
    await sim.stop()


async def test_params_json(sim_url, capsys):
    _, url = sim_url
    assert await _run(["params", "FENCE_MARGIN", "ROLL_LIMIT_DEG", "--json", "-c", url]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc["params"]) == {"FENCE_MARGIN", "ROLL_LIMIT_DEG"}
    assert isinstance(doc["params"]["FENCE_MARGIN"]["value"], (int, float))
    assert await _run(["params", "--set", "FENCE_MARGIN=12", "--json", "--connect", url]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc == {"set": {"FENCE_MARGIN": doc["set"]["FENCE_MARGIN"]}}
    assert doc["set"]["FENCE_MARGIN"]["value"] == pytest.approx(12.0)


async def test_mission_upload_and_download_json(sim_url, capsys, tmp_path, monkeypatch):
    sim, url = sim_url
    monkeypatch.chdir(tmp_path)  # the backup folder
    demo = Path(__file__).resolve().parents[1] / "companion" / "data" / "demo_survey.plan"
    assert await _run(["mission", "upload", str(demo), "--json", "-c", url]) == 0
    uploaded = json.loads(capsys.readouterr().out)
    assert uploaded["kind"] == "mission" and uploaded["count"] == len(sim.mission)
    assert await _run(["mission", "download", "--json", "-c", url]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["kind"] == "mission" and len(doc["items"]) == len(sim.mission)
    first = doc["items"][1]
    assert set(first) >= {"seq", "command", "frame", "params", "lat_deg", "lon_deg", "alt_m"}
    assert await _run(["mission", "download", "--connect", url]) == 0
    assert len(capsys.readouterr().out.splitlines()) == len(sim.mission)


async def test_signing_key_file_talks_to_a_signing_vehicle(tmp_path, capsys):
    from companion.mavlink.signing import key_from_text
    from companion.sim import SimConfig, SimVehicle

    key_file = tmp_path / "key"
    key_file.write_text("geoplan test passphrase\n")
    sim = SimVehicle(SimConfig(signing_key=key_from_text("geoplan test passphrase"), require_signing=True))
    await sim.start("udpin:127.0.0.1:0")
    try:
        assert sim.address is not None
        url = f"udpout:127.0.0.1:{sim.address[1]}"
        argv = ["params", "FENCE_MARGIN", "--json", "-c", url, "--signing-key-file", str(key_file)]
        assert await _run(argv) == 0
        assert "FENCE_MARGIN" in json.loads(capsys.readouterr().out)["params"]
    finally:
        await sim.stop()


def test_demo_takes_its_folder_profile_and_sitl_and_refuses_missing_binaries(tmp_path, capsys):
    from companion.cli import main

    args = parse_args(
        ["demo", "--out", str(tmp_path), "--profile", "plane", "--sitl", str(tmp_path / "none")]
    )
    assert args.out == tmp_path and args.profile == "plane" and args.sitl == tmp_path / "none"
    assert parse_args(["demo"]).sitl is None
    code = main(["demo", "--out", str(tmp_path), "--sitl", str(tmp_path / "none")])
    assert code == 2
    err = capsys.readouterr().err
    assert "GEOPLAN_ARDUPILOT_SITL" in err and str(tmp_path / "none") in err
    import os

    assert os.environ.get("GEOPLAN_ARDUPILOT_SITL") != str(tmp_path / "none")  # the process is left as it was
