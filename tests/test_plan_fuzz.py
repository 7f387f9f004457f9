"""Hostile plan files: every malformed .plan and .waypoints class of issue 14 (tests/bad_plans.py)
refused before any transfer with an `InputError` naming the item and the rule; hypothesis fuzz over
.plan documents and .waypoints text: a Plan whose items pass or fail the upload rules with an
`InputError`, never another exception. Derandomized (tests/conftest.py "ci" profile)."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.errors import InputError
from companion.files.plans import load_plan, plan_from_json, plan_from_waypoints_text, plan_to_waypoints_text
from companion.mavlink.items import FENCE, MISSION, RALLY
from companion.transfer.validate import validate_fence_upload, validate_items
from tests.bad_plans import DEMO, demo_doc, write_bad_files

# the words of each file's message: the item and the rule
EXPECTED = {
    "lat-nan": "mission item 5 param5",
    "lat-null": "mission item 6 (seq 6): latitude/longitude is NaN",
    "lon-inf": "param6: inf is not finite",
    "alt-1e308": "altitude 1e+308",
    "command-70000": "command 70000 is not a MAV_CMD",
    "frame-300": "frame 300 is not a MAV_FRAME",
    "version-7": "plan: version 7",
    "mission-version-99": "mission: version 99",
    "deep-nesting": "nested too deeply",
    "utf16": "not UTF-8",
    "latin1": "not UTF-8",
    "circle-radius-0": "fence item seq 0: circle radius 0.0 must be positive",
    "circle-radius-negative": "circle radius -5.0",
    "circle-radius-nan": "geoFence circle 0 radius",
    "circle-radius-1e308": "param1 1e+308",
    "polygon-2-vertices": "at least 3 vertices",
    "polygon-self-intersecting": "self-intersecting",
    "polygon-collinear": "collinear",
    "polygon-repeated": "repeats the vertex",
    "inclusions-disjoint": "do not overlap",
    "wp-lat-nan": "waypoints line 7",
    "wp-command-70000": "command 70000",
    "wp-frame-99": "frame 99",
    "wp-current-7": "current must be 0 or 1",
}


def check_upload_rules(plan) -> None:
    """What every upload path runs before the first byte (raises `InputError`)."""
    validate_items(plan.mission, MISSION)
    validate_items(plan.rally, RALLY)
    if plan.fence:
        validate_items(plan.fence, FENCE)
        validate_fence_upload(plan.fence)


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory):
    return write_bad_files(tmp_path_factory.mktemp("bad"))


def test_every_bad_file_refused_naming_item_and_rule(bad_files):
    accepted, crashed, wrong = [], [], []
    for name, _, path in bad_files:
        try:
            check_upload_rules(load_plan(path))
            accepted.append(name)
        except InputError as exc:
            if name in EXPECTED and EXPECTED[name] not in str(exc):
                wrong.append((name, str(exc)))
            assert len(str(exc)) < 600
        except Exception as exc:  # noqa: BLE001 - the point of the test
            crashed.append((name, repr(exc)[:200]))
    assert not crashed
    assert not accepted
    assert not wrong
    assert len(bad_files) >= 60


def test_the_demo_plan_passes():
    check_upload_rules(load_plan(DEMO))


# ------------------------------------------------------------------ fuzz

_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(2**40), max_value=2**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=6),
    st.sampled_from([16, 22, 5001, 5002, 5003, 5004, 5000, 5100, 3, 0, 90.0, -180.0, 1e308, "SimpleItem"]),
)
_json = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=5), inner, max_size=4)
    ),
    max_leaves=12,
)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*prefix, i))


def _replace(value, path, new):
    if not path:
        return new
    out = dict(value) if isinstance(value, dict) else list(value)
    out[path[0]] = _replace(value[path[0]], path[1:], new)
    return out


_DEMO = demo_doc()
_DEMO_PATHS = list(_paths(_DEMO))


def _outcome(parse, text) -> None:
    try:
        plan = parse(text)
        check_upload_rules(plan)
    except InputError:
        return


@settings(max_examples=500)
@given(st.lists(st.tuples(st.sampled_from(_DEMO_PATHS), _json), min_size=1, max_size=4))
def test_fuzz_plan_document(changes):
    doc = _DEMO
    for path, new in changes:
        try:
            doc = _replace(doc, path, new)
        except (KeyError, IndexError, TypeError):
            continue
    _outcome(plan_from_json, json.dumps(doc))


_GOOD_WPL = plan_to_waypoints_text(load_plan(DEMO)).splitlines()
_field = st.one_of(
    st.sampled_from(
        ["nan", "inf", "-inf", "1e400", "1e308", "70000", "-1", "300", "99", "0", "1", "5.5", "1e30", ""]
    ),
    st.text(max_size=6),
    st.floats().map(repr),
    st.integers(-(2**33), 2**33).map(str),
)


@settings(max_examples=500)
@given(
    st.lists(
        st.tuples(st.integers(0, len(_GOOD_WPL) - 1), st.integers(0, 12), _field), min_size=1, max_size=5
    )
)
def test_fuzz_waypoints_text(changes):
    lines = [ln.split("\t") for ln in _GOOD_WPL]
    for line, field, value in changes:
        if field < len(lines[line]):
            lines[line][field] = value
        else:
            lines[line].append(value)
    _outcome(plan_from_waypoints_text, "\n".join("\t".join(f) for f in lines) + "\n")


@settings(max_examples=200)
@given(st.binary(max_size=300))
def test_fuzz_waypoints_bytes(raw):
    _outcome(plan_from_waypoints_text, raw.decode("utf-8", "replace"))


def test_nan_param_unchanged_survives():
    """QGC's null params (NaN, "unchanged") still load and pass the rules."""
    doc = demo_doc()
    doc["mission"]["items"][0]["params"][1] = None
    plan = plan_from_json(json.dumps(doc))
    assert math.isnan(plan.mission[1].params[1])
    check_upload_rules(plan)
