"""Hostile service configurations (issue 14): hypothesis over TOML documents and files.

Every document is either accepted, carrying its values, or refused with one `ConfigError` line that
names the key and the rule; never another exception. The oracle here is independent of
`companion.service.config.RULES`: no field takes a wrong type, a non-finite, negative or huge number,
an unknown key or an unknown enum word, and sane values of every field are accepted.
Derandomized (tests/conftest.py "ci" profile).
"""

from __future__ import annotations

import datetime as dt
import json
import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.cli.main import main
from companion.service.config import _SECTIONS, ConfigError, ServiceConfig, config_from_dict, load_config
from planner.planning import methods

# ---------------------------------------------------------------- what each field is, and sane values

_r = st.floats  # shorthand: a sane float range


def _f(lo: float, hi: float) -> st.SearchStrategy[float]:
    return _r(lo, hi, allow_nan=False, allow_infinity=False)


SANE: dict[str, st.SearchStrategy[Any]] = {
    "connection.url": st.sampled_from(
        ["udpin:0.0.0.0:14550", "udpout:10.0.0.2:14550", "tcp:127.0.0.1:5760", "/dev/ttyAMA0,921600"]
    ),
    "connection.system_id": st.integers(1, 255),
    "connection.component_id": st.integers(1, 255),
    "connection.target_system": st.integers(0, 255),
    "connection.signing_key_file": st.sampled_from(["", "/etc/geoplan/key"]),
    "connection.heartbeat_timeout_s": _f(0.1, 3600),
    "connection.transfer_timeout_s": _f(0.1, 60),
    "connection.transfer_retries": st.integers(0, 20),
    "connection.transfer_patience_s": _f(0, 600),
    "connection.param_timeout_s": _f(0.1, 60),
    "planning.margin_m": _f(0, 500),
    "planning.method": st.sampled_from(sorted(methods())),
    "planning.circle_sagitta_m": _f(0.01, 50),
    "limits.r1_m": _f(0, 2000),
    "limits.r2_m": _f(0, 2000),
    "limits.speed_ms": _f(0.5, 100),
    "limits.r1_param": st.sampled_from(["WP_LOITER_RAD", "NAV_LOITER_RAD"]),
    "limits.r1_scale": _f(0.01, 100),
    "limits.r2_param": st.just("TECS_VERT_ACC"),
    "limits.r2_scale": _f(0.01, 100),
    "limits.speed_param": st.sampled_from(["WPNAV_SPEED", "AIRSPEED_CRUISE"]),
    "limits.speed_scale": _f(0.01, 100),
    "limits.clearance_m": _f(0, 100),
    "upload.attempts": st.integers(1, 10),
    "upload.restore_attempts": st.integers(1, 10),
    "upload.restore_backoff_s": _f(0, 60),
    "watch.poll_interval_s": _f(0.1, 60),
    "watch.use_plan_ids": st.booleans(),
    "watch.full_check_every": st.integers(1, 100),
    "watch.backoff_initial_s": _f(0.1, 10),
    "watch.backoff_max_s": _f(10, 600),
    "backup.dir": st.sampled_from(["geoplan-backups", "/var/lib/geoplan/backups"]),
    "backup.keep": st.integers(0, 200),
    "inflight.policy": st.sampled_from(["defer", "refuse", "replan"]),
    "inflight.return_route": st.booleans(),
}
KNOWN = {f"{s}.{f.name}": f for s, cls in _SECTIONS.items() for f in fields(cls)}
ENUMS = {"inflight.policy": {"defer", "refuse", "replan"}, "planning.method": set(methods())}


def test_every_field_has_sane_values_here():
    """The oracle covers every field (a new field must be added above)."""
    assert set(SANE) == set(KNOWN)


def _kind(where: str) -> str:
    """bool, int, float or str: the field's type as the dataclass writes it."""
    text = str(KNOWN[where].type)
    return next(k for k in ("bool", "float", "int", "str") if text.startswith(k) or f" {k}" in text)


def must_refuse(where: str, value: Any) -> bool:
    """True when no reading of the rules can accept `value` for the key `where`."""
    if where not in KNOWN:
        return True
    kind = _kind(where)
    if kind == "bool":
        return not isinstance(value, bool)
    if kind == "str":
        return not isinstance(value, str) or (where in ENUMS and value not in ENUMS[where])
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return True
    if kind == "int" and not isinstance(value, int):
        return True
    try:
        number = float(value)
    except OverflowError:
        return True
    return not math.isfinite(number) or number < 0 or number > 1e9


# ---------------------------------------------------------------- hostile values and documents

_scalar = st.one_of(
    st.booleans(),
    st.integers(),
    st.integers(-(2**70), 2**70),
    st.sampled_from([0, -1, 1, 255, 256, 65536, 2**31, 2**63 - 1, -(2**63), 10**400]),
    st.floats(),
    st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308, 5e-324, -0.0, 0.0]),
    st.text(max_size=12),
    st.sampled_from(["", "defer", "DEFER", "replan ", "refuse\x00", "nan", "1", "true", "udpin:x"]),
    st.datetimes(min_value=dt.datetime(1000, 1, 1)),
    st.dates(min_value=dt.date(1000, 1, 1)),
    st.times(),
)
_value = st.recursive(
    _scalar,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=6,
)
_keys = st.one_of(st.sampled_from(sorted(KNOWN)), st.text(max_size=8).map(lambda k: f"connection.{k}"))


@st.composite
def sane_docs(draw) -> dict[str, dict[str, Any]]:
    """A document setting a few fields to sane values."""
    chosen = draw(st.lists(st.sampled_from(sorted(SANE)), unique=True, max_size=8))
    doc: dict[str, dict[str, Any]] = {}
    for where in chosen:
        section, key = where.split(".")
        doc.setdefault(section, {})[key] = draw(SANE[where])
    return doc


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, (int, str)):
        return json.dumps(v)
    if isinstance(v, (dt.datetime, dt.date, dt.time)):
        return v.isoformat()
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(doc: dict[str, Any]) -> str:
    """TOML text of `doc`: top-level values first, then one [table] per section."""
    head = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    body = []
    for k, table in doc.items():
        if isinstance(table, dict):
            body.append(f"[{json.dumps(k)}]")
            body += [f"{json.dumps(key)} = {_toml_value(v)}" for key, v in table.items()]
    return "\n".join(head + body) + "\n"


def _outcome(fn, *args) -> ServiceConfig | ConfigError:
    """The config, or the ConfigError (one line, `key: rule`); any other exception fails the test."""
    try:
        return fn(*args)
    except ConfigError as exc:
        text = str(exc)
        assert text and "\n" not in text and ": " in text, text
        return exc


def _names(message: str, where: str) -> bool:
    section, _, key = where.partition(".")
    related = {"watch.backoff_initial_s": "watch.backoff_max_s"}.get(where, where)
    return any(
        message.startswith(prefix)
        for prefix in (f"{where}: ", f"{section}.{key!r}: ", f"{related}: ", f"[{section}]: ")
    )


def _load_text(tmp_path: Path, text: bytes) -> ServiceConfig | ConfigError:
    f = tmp_path / "geoplan.toml"
    f.write_bytes(text)
    return _outcome(load_config, f)


# ---------------------------------------------------------------- the suites


@settings(max_examples=150)
@given(sane_docs())
def test_fuzz_sane_documents_are_accepted_and_carried(doc):
    cfg = _outcome(config_from_dict, doc)
    assert isinstance(cfg, ServiceConfig), f"refused a sane document: {cfg}"
    for section, table in doc.items():
        for key, value in table.items():
            assert getattr(getattr(cfg, section), key) == value


@settings(max_examples=400)
@given(sane_docs(), _keys, _value)
def test_fuzz_one_hostile_value_is_refused_naming_the_key(doc, where, value):
    section, _, key = where.partition(".")
    doc = {**doc, section: {**doc.get(section, {}), key: value}}
    got = _outcome(config_from_dict, doc)
    if isinstance(got, ConfigError):
        assert _names(str(got), where), f"{where} = {value!r}: {got}"
    else:
        assert not must_refuse(where, value), f"{where} = {value!r} was accepted"
        assert getattr(getattr(got, section), key) == value


@settings(max_examples=200)
@given(sane_docs(), _keys, _value)
def test_fuzz_toml_files_read_as_their_documents(tmp_path_factory, doc, where, value):
    """A file gives what its document gives; text TOML cannot hold is refused as not valid TOML."""
    section, _, key = where.partition(".")
    doc = {**doc, section: {**doc.get(section, {}), key: value}}
    text = to_toml(doc)
    got = _load_text(tmp_path_factory.mktemp("cfg"), text.encode("utf-8", "surrogatepass"))
    try:
        parsed = tomllib.loads(text)
    except (ValueError, RecursionError):
        assert isinstance(got, ConfigError) and "not " in str(got), got
        return
    want = _outcome(config_from_dict, parsed)
    assert type(got) is type(want) and str(got) == str(want)


@settings(max_examples=200)
@given(sane_docs(), st.data())
def test_fuzz_truncated_and_corrupted_files(tmp_path_factory, doc, data):
    raw = bytearray(to_toml({**doc, "log_level": "info"}).encode())
    cut = data.draw(st.integers(0, len(raw)))
    raw = raw[:cut]
    for _ in range(data.draw(st.integers(0, 3))):
        at = data.draw(st.integers(0, len(raw)))
        raw[at:at] = data.draw(st.binary(min_size=1, max_size=4))
    got = _load_text(tmp_path_factory.mktemp("cfg"), bytes(raw))
    if isinstance(got, ConfigError) and not str(got).startswith(str(tmp_path_factory.getbasetemp())):
        assert str(got).split(":")[0] in {*KNOWN, "log_level"} or "unknown" in str(got), got


@settings(max_examples=100)
@given(st.binary(max_size=200))
def test_fuzz_binary_files(tmp_path_factory, raw):
    _load_text(tmp_path_factory.mktemp("cfg"), raw)


@pytest.mark.parametrize(
    "raw, words",
    [
        (b"\xff\xfe[\x00c\x00]\x00", "not UTF-8 text (TOML files are UTF-8): byte 0xff at offset 0"),
        (b'[connection]\nurl = "udpin:0.0.0.0:1', "not valid TOML: Unterminated string"),
        (b"x = " + b"[" * 5000 + b"]" * 5000, "not valid TOML: arrays or tables nested too deeply"),
        (b"[planning]\nmargin_m = 1" + b"0" * 5000, "not valid TOML: an integer of over 4300 digits"),
        (b"[planning]\nmargin_m = nan", "planning.margin_m: nan must be 0 .. 1000000 m"),
        (b"[planning]\nmargin_m = 1" + b"0" * 400, "planning.margin_m: 100000"),
        (b"[connection]\nheartbeat_timeout_s = inf", "connection.heartbeat_timeout_s: inf must be over 0"),
        (b'[connection]\nurl = "bogus"', "connection.url: 'bogus' is not a connection string"),
        (b"[limits]\nr1_m = -5", "limits.r1_m: -5.0 must be 0 .. 1000000 m"),
        (b'[limits]\nr1_param = ""', "limits.r1_param: '' must be a parameter name"),
        (b"[upload]\nrestore_backoff_s = nan", "upload.restore_backoff_s: nan must be 0 .. 86400 s"),
        (b"[backup]\nkeep = 9223372036854775807", "backup.keep: 9223372036854775807 must be 0 .. 1000000"),
        (b'[inflight]\npolicy = "sometimes"', "inflight.policy: 'sometimes' must be \"defer\""),
        (b'[planning]\nmethod = "magic"', "planning.method: 'magic' is not a planner method"),
        (b"[watch]\npoll_interval_s = 1979-05-27", "watch.poll_interval_s: expected a number"),
        (b'[[connection]]\nurl = "x"', "[connection]: must be a table"),
        (b'"\\u001b[31m" = 1', "'\\x1b[31m': unknown section"),
    ],
)
def test_companion_run_refuses_a_bad_config_in_one_line(tmp_path, capsys, monkeypatch, raw, words):
    """What the operator sees: `companion run --config FILE` exits 1 with one line, no traceback."""

    class Accepted:  # a config that passes must not start the service (it would wait for a vehicle)
        def __init__(self, config):
            raise AssertionError(f"accepted: {config}")

    monkeypatch.setattr("companion.service.service.Service", Accepted)
    f = tmp_path / "geoplan.toml"
    f.write_bytes(raw)
    assert main(["run", "--config", str(f)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith("companion run: error: ") and words in err, err
