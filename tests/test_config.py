"""The service's TOML configuration: defaults, overrides, refusals naming the key, flags over the file."""

from __future__ import annotations

import argparse

import pytest

from companion.cli.options import add_vehicle_options
from companion.service.config import (
    DEFAULT_URL,
    ConfigError,
    ServiceConfig,
    add_config_arguments,
    config_from_args,
    config_from_dict,
    load_config,
)


def test_defaults_work_without_a_file():
    cfg = load_config(None)
    assert cfg == ServiceConfig()
    assert cfg.connection.component_id == 191
    assert cfg.signing_key() is None


def test_file_overrides_only_what_it_names(tmp_path):
    f = tmp_path / "geoplan.toml"
    f.write_text(
        'log_level = "debug"\n[connection]\nurl = "/dev/ttyAMA0,921600"\n[planning]\nmargin_m = 8\n'
        '[limits]\nr1_m = 35.5\n[watch]\nuse_plan_ids = false\n[backup]\ndir = "/tmp/b"\n'
    )
    cfg = load_config(f)
    assert cfg.connection.url == "/dev/ttyAMA0,921600"
    assert cfg.connection.system_id == 1
    assert cfg.planning.margin_m == 8.0 and isinstance(cfg.planning.margin_m, float)
    assert cfg.limits.r1_m == 35.5 and cfg.limits.r2_m is None
    assert cfg.watch.use_plan_ids is False
    assert cfg.backup.dir == "/tmp/b"
    assert cfg.log_level == "DEBUG"


@pytest.mark.parametrize(
    "doc, key",
    [
        ({"conection": {}}, "conection"),
        ({"connection": {"ulr": "x"}}, "connection.ulr"),
        ({"connection": {"system_id": "one"}}, "connection.system_id"),
        ({"connection": {"component_id": 0}}, "connection.component_id"),
        ({"planning": {"margin_m": -1}}, "planning.margin_m"),
        ({"planning": {"margin_m": True}}, "planning.margin_m"),
        ({"watch": {"use_plan_ids": 1}}, "watch.use_plan_ids"),
        ({"upload": {"attempts": 0}}, "upload.attempts"),
        ({"log_level": "LOUD"}, "log_level"),
    ],
)
def test_bad_values_name_the_key(doc, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        config_from_dict(doc)


def test_bad_toml_and_missing_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[connection\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(f)
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(tmp_path / "absent.toml")


def test_signing_key_file(tmp_path):
    key = tmp_path / "key"
    key.write_text("a passphrase\n")
    cfg = config_from_dict({"connection": {"signing_key_file": str(key)}})
    assert len(cfg.signing_key()) == 32
    with pytest.raises(ConfigError, match="signing_key_file"):
        config_from_dict({"connection": {"signing_key_file": str(tmp_path / "none")}}).signing_key()


def test_flags_override_the_file(tmp_path):
    f = tmp_path / "geoplan.toml"
    f.write_text('[connection]\nurl = "udpin:0.0.0.0:14550"\n[planning]\nmargin_m = 8\n')
    parser = argparse.ArgumentParser()
    add_vehicle_options(parser, default_connect=DEFAULT_URL)
    add_config_arguments(parser)
    args = parser.parse_args(
        ["--config", str(f), "--connect", "tcp:127.0.0.1:5760", "--r2", "40", "--backup-dir", "b"]
    )
    cfg = config_from_args(args)
    assert cfg.connection.url == "tcp:127.0.0.1:5760"
    assert cfg.planning.margin_m == 8.0
    assert cfg.limits.r2_m == 40.0
    assert cfg.backup.dir == "b"
