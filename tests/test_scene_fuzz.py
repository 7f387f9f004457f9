"""Hostile scene input: every malformed class of issue 14 refused with a `SceneError` naming the item
and the rule, never another exception; `planner check` and `planner plan` exit 2 on each without a
traceback. The hypothesis runs are derandomized (the "ci" profile of tests/conftest.py)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.errors import PlannerError
from planner.scene import Scene, SceneError, parse_json

GOOD = {
    "format": 1,
    "name": "fuzz",
    "dim": 2,
    "bounds": {"min": [0, 0], "max": [10, 10]},
    "start": [1, 1],
    "goal": [9, 9],
    "vehicle": {"clearance": 0.5},
    "obstacles": [{"type": "circle", "center": [5, 5], "radius": 1}],
}


def _with(**changes) -> dict:
    d = json.loads(json.dumps(GOOD))
    d.update(changes)
    return d


def _obstacle(**fields) -> dict:
    return _with(obstacles=[fields])


# (name, the file's bytes, a piece the message must hold)
BAD_FILES: list[tuple[str, bytes, str]] = [
    ("deep-list", b"[" * 50_000 + b"]" * 50_000, "nested too deeply"),
    ("deep-object", b'{"a":' * 50_000 + b"1" + b"}" * 50_000, "nested too deeply"),
    (
        "digits-5000",
        json.dumps(_with(start=[1, 1])).replace("[1, 1]", "[1" + "0" * 5000 + ", 1]").encode(),
        "start[0]: must be finite and within +-1e+09, got an integer of 5001 digits",
    ),
    (
        "float-1e400",
        json.dumps(GOOD).replace('"radius": 1', '"radius": 1e400').encode(),
        "obstacles[0] (circle).radius: must be finite",
    ),
    (
        "nan",
        json.dumps(GOOD).replace('"radius": 1', '"radius": NaN').encode(),
        "radius: must be finite and within +-1e+09, got nan",
    ),
    (
        "infinity",
        json.dumps(GOOD).replace('"radius": 1', '"radius": -Infinity').encode(),
        "radius: must be finite and within +-1e+09, got -inf",
    ),
    ("latin1", json.dumps(_with(name="caf\u00e9"), ensure_ascii=False).encode("latin-1"), "not UTF-8"),
    ("utf16", json.dumps(GOOD).encode("utf-16"), "not UTF-8"),
    ("utf16-le-nobom", json.dumps(GOOD).encode("utf-16-le"), "not UTF-8"),
    ("utf8-bom", b"\xef\xbb\xbf" + json.dumps(GOOD).encode(), "byte-order mark"),
    ("not-json", b"{format: 1}", "not JSON"),
    ("empty", b"", "not JSON"),
    ("list-top", b"[1, 2]", "JSON object"),
    (
        "type-list",
        json.dumps(_obstacle(type=["circle"], center=[5, 5], radius=1)).encode(),
        "obstacles[0]: type",
    ),
    (
        "type-object",
        json.dumps(_obstacle(type={"a": 1}, center=[5, 5], radius=1)).encode(),
        "obstacles[0]: type",
    ),
    ("type-number", json.dumps(_obstacle(type=3, center=[5, 5], radius=1)).encode(), "obstacles[0]: type"),
    ("dim-float", json.dumps(_with(dim=2.0)).encode(), "dim"),
    ("dim-true", json.dumps(_with(dim=True)).encode(), "dim"),
    ("format-true", json.dumps(_with(format=True)).encode(), "format"),
    ("format-float", json.dumps(_with(format=1.0)).encode(), "format"),
    ("unknown-key", json.dumps(_with(colour="red")).encode(), "colour"),
    (
        "unknown-bounds-key",
        json.dumps(_with(bounds={"min": [0, 0], "max": [10, 10], "z": 1})).encode(),
        "bounds",
    ),
    (
        "unknown-obstacle-key",
        json.dumps(_obstacle(type="circle", center=[5, 5], radius=1, r=2)).encode(),
        "'r'",
    ),
    ("unknown-vehicle-key", json.dumps(_with(vehicle={"clearance": 0.5, "speed": 3})).encode(), "speed"),
    (
        "bounds-1e308",
        json.dumps(_with(bounds={"min": [-1e308, -1e308], "max": [1e308, 1e308]})).encode(),
        "bounds.min[0]: must be finite and within +-1e+09",
    ),
    (
        "circle-1e308",
        json.dumps(_obstacle(type="circle", center=[1e308, 1e308], radius=1)).encode(),
        "obstacles[0] (circle).center[0]: must be finite",
    ),
    ("radius-1e300", json.dumps(_obstacle(type="circle", center=[50, 50], radius=1e300)).encode(), "radius"),
    (
        "yaw-1e20",
        json.dumps(_obstacle(type="rectangle", center=[5, 5], size=[1, 1], yaw=1e20)).encode(),
        "yaw",
    ),
    ("clearance-1e300", json.dumps(_with(vehicle={"clearance": 1e300})).encode(), "clearance"),
    ("start-at-clearance", json.dumps(_obstacle(type="circle", center=[2.5, 1], radius=1)).encode(), "start"),
    (
        "goal-at-clearance",
        json.dumps(_obstacle(type="rectangle", center=[9, 7.5], size=[2, 2])).encode(),
        "goal",
    ),
    ("bool-coordinate", json.dumps(_with(start=[True, 1])).encode(), "start[0]"),
    ("string-coordinate", json.dumps(_with(goal=["9", 9])).encode(), "goal[0]"),
    ("obstacles-object", json.dumps(_with(obstacles={"type": "circle"})).encode(), "obstacles"),
    ("vertices-2", json.dumps(_obstacle(type="polygon", vertices=[[4, 4], [6, 6]])).encode(), "3 vertices"),
    (
        "vertices-repeated",
        json.dumps(_obstacle(type="polygon", vertices=[[4, 4], [4, 4], [6, 6], [4, 6]])).encode(),
        "convex",
    ),
]


@pytest.mark.parametrize("name,raw,piece", BAD_FILES, ids=[b[0] for b in BAD_FILES])
def test_bad_file_refused_naming_the_rule(name, raw, piece, tmp_path):
    f = tmp_path / f"{name}.json"
    f.write_bytes(raw)
    with pytest.raises(SceneError) as info:
        Scene.load(f)
    assert piece in str(info.value)
    assert len(str(info.value)) < 600  # a hostile value is not echoed in full


def test_far_obstacle_outside_the_bounds_is_harmless():
    d = _with()
    d["obstacles"].append({"type": "circle", "center": [1e9, -1e9], "radius": 1})
    assert len(Scene.from_dict(d).obstacles) == 2


def test_points_just_past_the_clearance_accepted():
    assert Scene.from_dict(_obstacle(type="circle", center=[2.5 + 1e-9, 1], radius=1))


def test_from_dict_takes_python_values_json_cannot_hold():
    for bad in (float("nan"), float("inf"), 10**5000, 1e308):
        with pytest.raises(SceneError):
            Scene.from_dict(_with(start=[bad, 1]))


# ------------------------------------------------------------------- fuzz

_leaf = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**40), max_value=10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(
        ["circle", "rectangle", "polygon", "ellipse", "box", "sphere", "cylinder", "cone", "prism"]
    ),
)
_json = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5), st.dictionaries(st.text(max_size=6), inner, max_size=5)
    ),
    max_leaves=20,
)
_keys = st.sampled_from(
    [
        "format",
        "dim",
        "bounds",
        "start",
        "goal",
        "vehicle",
        "obstacles",
        "name",
        "type",
        "center",
        "radius",
        "size",
        "yaw",
        "vertices",
        "axes",
        "base",
        "height",
        "z",
        "min",
        "max",
        "clearance",
        "r1",
        "r2",
    ]
)


def _mutate(data: st.DataObject, value):
    """`value` with a few of its parts replaced by arbitrary JSON."""
    if isinstance(value, dict) and value and data.draw(st.booleans()):
        key = data.draw(st.sampled_from(sorted(value)))
        out = dict(value)
        choice = data.draw(st.integers(0, 3))
        if choice == 0:
            out[key] = data.draw(_json)
        elif choice == 1:
            del out[key]
        elif choice == 2:
            out[data.draw(_keys)] = data.draw(_json)
        else:
            out[key] = _mutate(data, value[key])
        return out
    if isinstance(value, list) and value and data.draw(st.booleans()):
        i = data.draw(st.integers(0, len(value) - 1))
        out = list(value)
        out[i] = data.draw(_json) if data.draw(st.booleans()) else _mutate(data, value[i])
        return out
    return data.draw(_json) if data.draw(st.integers(0, 4)) == 0 else value


_SEEDS = [
    GOOD,
    {
        "format": 1,
        "dim": 3,
        "bounds": {"min": [0, 0, 0], "max": [10, 10, 10]},
        "start": [1, 1, 1],
        "goal": [9, 9, 9],
        "vehicle": {"clearance": 0.2, "r1": 1, "r2": 1},
        "obstacles": [
            {"type": "box", "center": [5, 5, 5], "size": [1, 2, 3], "yaw": 10},
            {"type": "prism", "vertices": [[2, 6], [3, 6], [3, 7]], "z": [0, 4]},
            {"type": "cylinder", "base": [7, 3, 0], "radius": 1, "height": 5},
            {"type": "ellipsoid", "center": [3, 3, 6], "axes": [1, 1, 2]},
        ],
    },
]


def _load_or_refuse(value) -> None:
    try:
        scene = Scene.from_dict(value)
    except (SceneError, PlannerError):
        return
    assert isinstance(scene, Scene)


@settings(max_examples=400)
@given(st.data())
def test_fuzz_scene_dict_is_a_scene_or_a_scene_error(data):
    value = data.draw(st.sampled_from(_SEEDS))
    for _ in range(data.draw(st.integers(1, 4))):
        value = _mutate(data, value)
    _load_or_refuse(value)


@settings(max_examples=300)
@given(st.binary(max_size=200) | st.text(max_size=200).map(str.encode))
def test_fuzz_scene_bytes_is_json_or_a_scene_error(raw):
    try:
        value = parse_json(raw)
    except SceneError:
        return
    _load_or_refuse(value)


@settings(max_examples=200)
@given(st.data())
def test_fuzz_scene_text_with_hostile_numbers(data):
    text = json.dumps(data.draw(st.sampled_from(_SEEDS)))
    number = data.draw(
        st.sampled_from(
            ["1e400", "-1e400", "NaN", "Infinity", "-Infinity", "1" * 5000, "1e308", "-0", "1e-400"]
        )
    )
    digits = [i for i, c in enumerate(text) if c.isdigit() and not text[i - 1].isdigit()]
    at = data.draw(st.sampled_from(digits))
    end = at
    while end < len(text) and (text[end].isdigit() or text[end] in ".eE-+"):
        end += 1
    try:
        value = parse_json(text[:at] + number + text[end:])
    except SceneError:
        return
    _load_or_refuse(value)


# ------------------------------------------------------------------- the command line

CLI_CASES = [
    b
    for b in BAD_FILES
    if b[0]
    in {
        "deep-list",
        "digits-5000",
        "float-1e400",
        "nan",
        "latin1",
        "utf16",
        "type-list",
        "type-object",
        "dim-float",
        "format-true",
        "unknown-key",
        "bounds-1e308",
        "circle-1e308",
        "start-at-clearance",
        "vertices-repeated",
        "empty",
    }
]


def test_cli_check_and_plan_exit_2_without_a_traceback(tmp_path):
    files = []
    for name, raw, _ in CLI_CASES:
        f = tmp_path / f"{name}.json"
        f.write_bytes(raw)
        files.append(f)
    failures = []
    for command in ("check", "plan"):
        # one interpreter runs every file (CPU is scarce), each through planner.cli.main in a fresh
        # process would cost 1 s apiece; a native crash would still end the child with a signal
        script = (
            "import sys, contextlib, io\n"
            "from planner.cli import main\n"
            "for f in sys.argv[2:]:\n"
            "    err = io.StringIO()\n"
            "    with contextlib.redirect_stderr(err):\n"
            "        rc = main([sys.argv[1], f])\n"
            "    print(repr((f, rc, err.getvalue())))\n"
        )
        run = subprocess.run(
            [sys.executable, "-c", script, command, *map(str, files)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr[-2000:]
        assert "Traceback" not in run.stderr
        for line in run.stdout.splitlines():
            if not line.startswith("("):
                continue
            f, rc, err = eval(line)  # noqa: S307 - our own repr
            if rc != 2 or "Traceback" in err or Path(f).stem not in err:
                failures.append((command, Path(f).stem, rc, err[-300:]))
    assert not failures


def test_cli_subprocess_one_bad_file_each_command(tmp_path):
    f = tmp_path / "dim-float.json"
    f.write_bytes(json.dumps(_with(dim=2.0)).encode())
    for command in ("check", "plan"):
        run = subprocess.run(
            [sys.executable, "-m", "planner", command, str(f)], capture_output=True, text=True, timeout=120
        )
        assert run.returncode == 2
        assert "Traceback" not in run.stderr
        assert "dim" in run.stderr
