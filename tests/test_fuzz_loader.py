"""Fuzzing the scenario loader: any input is a spec or a located ``ScenarioError``, quickly.

Inputs: random text and bytes, random YAML-ish structures, and the shipped scenarios mutated
(keys deleted, duplicated, retyped; values swapped; huge numbers, NaN/inf, deep nesting,
anchors and aliases, tags, non-UTF-8 bytes). Every problem line must read
``file:line: field.path: message`` (line and field path optional), never another exception,
and every load must finish within ``MAX_LOAD_S``.
"""

from __future__ import annotations

import copy
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from advtest.scenario import ScenarioError, load_scenario_text

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {p.stem: p.read_text(encoding="utf-8")
           for p in sorted((ROOT / "scenarios").glob("*.yaml"))}
FILENAME = "fuzz.yaml"
#: One problem per line: ``file:line: field.path: message`` (line, field path optional).
PROBLEM_LINE = re.compile(r"^[^:\n]+:(\d+:)? \S.*$")
#: A single load must never take longer than this (hangs, quadratic blow-ups, bombs).
MAX_LOAD_S = 1.0

FUZZ = settings(max_examples=150, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


def check_load(text: str | bytes) -> None:
    """Load ``text``: accepted, or rejected with located lines only; within the time bound."""
    start = time.perf_counter()
    try:
        load_scenario_text(text, FILENAME)
    except ScenarioError as exc:
        message = str(exc)
        assert message, "empty ScenarioError"
        for line in message.split("\n"):
            assert PROBLEM_LINE.match(line), f"unlocated problem line {line!r} in {message!r}"
            assert line.startswith(FILENAME + ":"), line
        for problem in exc.problems:
            assert problem.line is None or problem.line >= 1, problem
    elapsed = time.perf_counter() - start
    assert elapsed < MAX_LOAD_S, f"load took {elapsed:.2f} s"


# --------------------------------------------------------------------------- strategies


def yaml_scalars() -> st.SearchStrategy[Any]:
    """Scalars a YAML author might write, the hostile ones included."""
    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(10**30), max_value=10**30),
        st.floats(allow_nan=True, allow_infinity=True),
        st.text(max_size=20),
        st.sampled_from(["north", "south", "front", "rear", "in", "out", "uniform", "randint",
                         "choice", ".nan", ".inf", "-.inf", "1e400", "0x10", "~", "null"]),
    )


def yaml_values(*, max_leaves: int = 20) -> st.SearchStrategy[Any]:
    """Nested lists and mappings of scalars, keys drawn partly from the spec's own names."""
    keys = st.one_of(st.sampled_from(sorted(_SPEC_KEYS)), st.text(max_size=8))
    return st.recursive(
        yaml_scalars(),
        lambda children: st.one_of(
            st.lists(children, max_size=4),
            st.dictionaries(keys, children, max_size=4),
        ),
        max_leaves=max_leaves,
    )


_SPEC_KEYS = {
    "name", "description", "lot", "slot_width", "slot_depth", "aisle_width", "rows", "side",
    "slots", "end_margin", "wall_thickness", "target", "row", "index", "alignment",
    "environment_vehicles", "count", "within", "facing", "offset", "adversaries", "slot_offset",
    "victim", "distance", "lateral", "heading", "episode", "timeout", "control_hz",
    "physics_substeps", "success", "position", "speed", "vehicle", "length", "width",
    "wheelbase", "rear_overhang", "max_steer", "max_steer_rate", "max_accel", "max_brake",
    "max_speed", "max_reverse_speed", "adversary_vehicle", "expect", "uniform", "randint",
    "choice",
}

HOSTILE_VALUES: list[Any] = [
    None, True, "", "x" * 300, -1, 0, 10**400, -(10**400), 1e308, float("nan"), float("inf"),
    float("-inf"), [], {}, [[[[]]]], {"uniform": [5, 1]}, {"uniform": [float("nan"), 1]},
    {"randint": [0, 10**20]}, {"choice": []}, {"choice": [None]}, {"uniform": [1, 2], "x": 1},
    {"randint": [1.5, 2.5]}, "<script>alert(1)</script>", "../../etc/passwd",
]

HOSTILE_TEXT: list[str] = [
    "9" * 5000, ".nan", ".inf", "-.inf", "1e99999", "0x" + "f" * 400, "&a x", "*a",
    "!!binary aGk=", "!!python/object:os.system", "!tag 1", "!!set {a, b}", "!!omap [a: 1]",
    "!!timestamp 2001-12-14", "!!timestamp nope", "!!bool maybe", "!!int x", "!!seq x",
    "!!map x",
    "[" * 40 + "]" * 40, "{" * 40 + "}" * 40, "? [a, b]\n: 1", "|\n  multi\n  line",
    "'unterminated", "\"\\x00\"", "\"\\uffff\"", "<<: {index: 1}", "2001-12-14", "!!float nan",
    "!!int 12", "!!str 12", "-" * 3, "...", "%YAML 1.1\n---\nname: t",
]


@st.composite
def mutated_scenarios(draw: st.DrawFn) -> str:
    """A shipped scenario with a few structural mutations applied to its parsed tree."""
    data = yaml.safe_load(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))])
    for _ in range(draw(st.integers(min_value=1, max_value=3))):
        data = _mutate(draw, data)
    if not isinstance(data, dict):
        return yaml.safe_dump(data)
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    found = [prefix]
    if isinstance(node, dict):
        for key, value in node.items():
            found += _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            found += _paths(value, (*prefix, i))
    return found


def _get(node: Any, path: tuple) -> Any:
    for part in path:
        node = node[part]
    return node


def _mutate(draw: st.DrawFn, data: Any) -> Any:
    paths = _paths(data)
    path = draw(st.sampled_from(paths))
    op = draw(st.sampled_from(["delete", "duplicate", "retype", "swap", "hostile", "nest",
                               "rename"]))
    if not path:
        return copy.deepcopy(draw(st.sampled_from(HOSTILE_VALUES))) if op == "hostile" else data
    parent, key = _get(data, path[:-1]), path[-1]
    if op == "delete":
        del parent[key]
    elif op == "duplicate" and isinstance(parent, list):
        parent.insert(key, parent[key])
    elif op == "duplicate" and isinstance(parent, dict):
        parent[f"{key}_copy"] = parent[key]
    elif op == "retype":
        value = parent[key]
        parent[key] = [value] if not isinstance(value, list) else {"v": value}
    elif op == "swap":
        other = draw(st.sampled_from(paths))
        if other and other[: len(path)] != path and path[: len(other)] != other:
            other_value = _get(data, other)
            parent[key], _get(data, other[:-1])[other[-1]] = other_value, parent[key]
    elif op == "hostile":
        parent[key] = copy.deepcopy(draw(st.sampled_from(HOSTILE_VALUES)))
    elif op == "nest":
        value = parent[key]
        for _ in range(draw(st.integers(min_value=1, max_value=40))):
            value = {"uniform": value} if draw(st.booleans()) else [value]
        parent[key] = value
    elif op == "rename" and isinstance(parent, dict):
        parent[draw(st.text(min_size=1, max_size=10))] = parent.pop(key)
    return data


@st.composite
def textual_mutations(draw: st.DrawFn) -> str | bytes:
    """A shipped scenario edited as text: a line replaced, duplicated, or hostile text injected."""
    lines = SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))].splitlines()
    i = draw(st.integers(min_value=0, max_value=len(lines) - 1))
    op = draw(st.sampled_from(["inject", "duplicate", "delete", "indent", "anchor", "bytes",
                               "tag"]))
    line = lines[i]
    if op == "inject" and ":" in line:
        head = line.split(":", 1)[0]
        lines[i] = f"{head}: {draw(st.sampled_from(HOSTILE_TEXT))}"
    elif op == "duplicate":
        lines.insert(i, line)
    elif op == "delete":
        del lines[i]
    elif op == "indent":
        lines[i] = " " * draw(st.integers(min_value=1, max_value=5)) + line
    elif op == "anchor" and ":" in line:
        head, tail = line.split(":", 1)
        lines[i] = f"{head}: &anchor{tail}"
        lines.append(f"{head.strip()}_again: *anchor")
    elif op == "tag" and ":" in line:
        head, tail = line.split(":", 1)
        tag = draw(st.sampled_from(["!!str", "!!int", "!!float", "!!map", "!!seq", "!!binary",
                                    "!custom", "!!python/tuple"]))
        lines[i] = f"{head}: {tag}{tail}"
    text = "\n".join(lines) + "\n"
    if op == "bytes":
        raw = bytearray(text.encode("utf-8"))
        position = draw(st.integers(min_value=0, max_value=len(raw)))
        raw[position:position] = draw(st.binary(min_size=1, max_size=4))
        return bytes(raw)
    return text


# --------------------------------------------------------------------------- properties


@FUZZ
@given(st.text(max_size=300))
def test_random_text_is_accepted_or_located(text: str) -> None:
    check_load(text)


@FUZZ
@given(st.binary(max_size=300))
def test_random_bytes_are_accepted_or_located(raw: bytes) -> None:
    check_load(raw)


@FUZZ
@given(yaml_values())
def test_random_yaml_structures_are_accepted_or_located(value: Any) -> None:
    try:
        text = yaml.safe_dump(value, allow_unicode=True)
    except yaml.YAMLError:
        return
    check_load(text)


@FUZZ
@given(st.dictionaries(st.sampled_from(sorted(_SPEC_KEYS)), yaml_values(max_leaves=8),
                       max_size=8))
def test_random_top_level_mappings_are_accepted_or_located(value: dict[str, Any]) -> None:
    check_load(yaml.safe_dump(value, allow_unicode=True))


@FUZZ
@given(mutated_scenarios())
def test_structurally_mutated_scenarios_are_accepted_or_located(text: str) -> None:
    check_load(text)


@FUZZ
@given(textual_mutations())
def test_textually_mutated_scenarios_are_accepted_or_located(text: str | bytes) -> None:
    check_load(text)


@pytest.mark.parametrize("hostile", HOSTILE_TEXT)
@pytest.mark.parametrize("key", ["name", "target.index", "lot.slot_width", "victim.distance",
                                 "episode.timeout", "lot.rows"])
def test_hostile_text_at_every_kind_of_field(key: str, hostile: str) -> None:
    data = yaml.safe_load(SHIPPED["adjacent_exit"])
    *parents, leaf = key.split(".")
    node = data
    for part in parents:
        node = node[part]
    node[leaf] = "__HOSTILE__"
    text = yaml.safe_dump(data, sort_keys=False)
    body = hostile.replace("\n", "\n    ") if "\n" in hostile else hostile
    check_load(text.replace("'__HOSTILE__'", body).replace("__HOSTILE__", body))


@pytest.mark.parametrize("depth", [31, 32, 33, 100, 5000])
def test_deep_nesting_is_bounded(depth: int) -> None:
    check_load("name: t\ntarget:\n  index: " + "[" * depth + "1" + "]" * depth + "\n")
    check_load("name: t\ntarget: " + "{a: " * depth + "1" + "}" * depth + "\n")


def test_billion_laughs_is_rejected_quickly() -> None:
    lines = ["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    text = "\n".join(lines) + "\n"
    check_load(text)
    with pytest.raises(ScenarioError, match="alias"):
        load_scenario_text(text, FILENAME)


def test_large_file_is_rejected_quickly() -> None:
    check_load("name: t\ndescription: '" + "x" * (2 << 20) + "'\n")
    check_load(b"name: t\n" + b"# padding\n" * 200_000)


# --------------------------------------------------------------------------- the CLI

BAD_FILES = {
    "syntax.yaml": "name: t\ntarget: {index: [1,\n",
    "bytes.yaml": b"name: t\ndescription: caf\xe9\ntarget: {index: 1}\n",
    "alias.yaml": "name: t\ntarget: &t {index: 1}\nlot: *t\n",
    "nan.yaml": "name: t\ntarget: {index: 1}\nvictim: {distance: .nan}\n",
    "tag.yaml": "name: !!python/object/apply:os.system [ls]\ntarget: {index: 1}\n",
    "huge.yaml": "name: t\ntarget: {index: " + "9" * 5000 + "}\n",
}


def test_validate_command_on_bad_files_exits_1_without_traceback(tmp_path: Path) -> None:
    for name, content in BAD_FILES.items():
        path = tmp_path / name
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "advtest.cli", "validate", str(tmp_path)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    output = proc.stderr + proc.stdout
    for name in BAD_FILES:
        assert name in output, (name, output)
    problem_lines = [line for line in output.splitlines() if line.startswith(str(tmp_path))]
    assert len(problem_lines) >= len(BAD_FILES)
    for line in problem_lines:
        assert PROBLEM_LINE.match(line), line


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        # Regressions found by the fuzzers above.
        ("name: !!seq t\ntarget: {index: 1}\n", r"^fuzz\.yaml:1: .*needs a list"),
        ("name: t\ntarget: !!map 3\n", r"^fuzz\.yaml:2: .*needs a mapping"),
        ("name: t\ndescription: !!timestamp nope\ntarget: {index: 1}\n",
         r"^fuzz\.yaml:2: cannot read this !!timestamp value"),
        ("name: t\ntarget: {index: !!bool maybe}\n", r"^fuzz\.yaml:2: cannot read this !!bool"),
        ('name: t\ntarget: {index: 1}\n"bad\\nkey": 1\n', r"^fuzz\.yaml:3: 'bad\\nkey': unknown"),
        ('name: t\ntarget: {index: 1}\n" ": 1\n', r"^fuzz\.yaml:3: ' ': unknown key"),
    ],
)
def test_fuzz_regressions_are_located(text: str, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text, FILENAME)
    assert any(re.search(expected, line) for line in str(info.value).split("\n")), str(info.value)
    check_load(text)
