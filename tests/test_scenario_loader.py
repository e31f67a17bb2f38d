"""YAML loading: located errors, hostile input, shipped scenarios, dump round trips."""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from advtest.commands.validate import validate_command
from advtest.scenario import (
    ScenarioError,
    dump_scenario,
    find_scenarios,
    load_scenario,
    load_scenario_text,
)

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))
GOOD = "name: t\ntarget:\n  index: 4\n"
LOCATED = re.compile(r"^bad\.yaml:(\d+): (?:([\w.\-]+): )?\S.*$")

# (case id, YAML text or bytes, expected line, expected field path or "" for whole-file)
MALFORMED = [
    ("empty", "", 1, ""),
    ("whitespace", "  \n\n", 1, ""),
    ("comment_only", "# nothing\n", 1, ""),
    ("top_list", "- name: t\n", 1, ""),
    ("top_scalar", "hello\n", 1, ""),
    ("syntax", "name: t\ntarget: {index: [1,\n", 3, ""),
    ("bad_indent", "name: t\ntarget:\n  index: 1\n bad: 2\n", 4, ""),
    ("tab", "name: t\n\ttarget: 1\n", 2, ""),
    ("python_object", "name: !!python/object/apply:os.system [ls]\n", 1, ""),
    ("python_name", "name: t\ntarget: !!python/name:os.system\n", 2, ""),
    ("custom_tag", "name: t\ntarget: !thing {index: 1}\n", 2, ""),
    ("alias", "name: t\ntarget: &t {index: 1}\nlot: *t\n", 3, ""),
    ("alias_bomb", "a: &a [x, x]\nb: &b [*a, *a]\nc: &c [*b, *b]\n", 2, ""),
    ("merge_alias", "name: t\nbase: &b {index: 1}\ntarget: {<<: *b}\n", 3, ""),
    ("duplicate_key", "name: t\ntarget: {index: 1}\nname: u\n", 3, ""),
    ("deep", "name: t\ntarget: " + "[" * 500 + "]" * 500 + "\n", 2, ""),
    ("deep_block", "name: t\n" + "".join("  " * i + f"k{i}:\n" for i in range(60)), None, ""),
    ("non_utf8", b"name: t\ntarget: {index: 1}\ndescription: caf\xe9\n", 3, ""),
    ("control_char", "name: t\x00\n", 1, ""),
    ("huge_int_literal", "name: t\ntarget:\n  index: " + "9" * 5000 + "\n", 3, ""),
    ("unknown_top", GOOD + "victm: {}\n", 4, "victm"),
    ("unknown_nested", GOOD + "lot:\n  slot_widht: 3\n", 5, "lot.slot_widht"),
    ("missing_target", "name: t\n", 1, "target"),
    ("missing_name", "target: {index: 1}\n", 1, "name"),
    ("wrong_type_str", "name: t\ntarget:\n  index: four\n", 3, "target.index"),
    ("wrong_type_bool", "name: t\ntarget:\n  index: yes\n", 3, "target.index"),
    ("wrong_type_map", "name: t\ntarget: 3\n", 2, "target"),
    ("wrong_type_list", GOOD + "adversaries: {slot_offset: 1}\n", 4, "adversaries"),
    ("name_number", "name: 12\ntarget: {index: 1}\n", 1, "name"),
    ("name_path", "name: ../../etc\ntarget: {index: 1}\n", 1, "name"),
    ("nan", GOOD + "victim:\n  distance: .nan\n", 5, "victim.distance"),
    ("inf", GOOD + "episode:\n  timeout: .inf\n", 5, "episode.timeout"),
    ("neg_inf_in_range", GOOD + "victim:\n  lateral: {uniform: [-.inf, 0]}\n", 5, "victim.lateral"),
    ("huge_float", GOOD + "episode:\n  timeout: 1.0e+300\n", 5, "episode.timeout"),
    (
        "huge_int",
        GOOD + "episode:\n  physics_substeps: 100000000000000000000\n",
        5,
        "episode.physics_substeps",
    ),
    (
        "empty_choice",
        "name: t\ntarget:\n  index: 1\n  alignment: {choice: []}\n",
        4,
        "target.alignment",
    ),
    ("inverted_randint", "name: t\ntarget:\n  index: {randint: [7, 2]}\n", 3, "target.index"),
    ("inverted_uniform", GOOD + "victim:\n  distance: {uniform: [14, 8]}\n", 5, "victim.distance"),
    (
        "two_key_dist",
        "name: t\ntarget:\n  index: {randint: [1, 2], choice: [1]}\n",
        3,
        "target.index",
    ),
    ("unknown_dist", "name: t\ntarget:\n  index: {normal: [1, 2]}\n", 3, "target.index"),
    ("randint_floats", "name: t\ntarget:\n  index: {randint: [1.5, 2]}\n", 3, "target.index"),
    (
        "bad_choice_item",
        "name: t\ntarget:\n  index: 2\n  alignment: {choice: [front, up]}\n",
        4,
        "target.alignment",
    ),
    ("bad_side", GOOD + "lot:\n  rows:\n    - {side: east, slots: 4}\n", 6, "lot.rows.0.side"),
    ("index_out_of_row", "name: t\ntarget:\n  index: {randint: [2, 10]}\n", 3, "target.index"),
    ("target_row_missing", "name: t\ntarget:\n  row: south\n  index: 2\n", 3, "target.row"),
    (
        "adversary_outside",
        GOOD + "adversaries:\n  - slot_offset: 6\n",
        5,
        "adversaries.0.slot_offset",
    ),
    (
        "env_on_adversary",
        GOOD + "adversaries:\n  - slot_offset: 1\nenvironment_vehicles:\n  slots: [-1, 1]\n",
        7,
        "environment_vehicles.slots.1",
    ),
    (
        "too_many_env",
        GOOD + "environment_vehicles:\n  count: 3\n  within: 1\n",
        5,
        "environment_vehicles.count",
    ),
    ("narrow_slot", GOOD + "lot:\n  slot_width: 1.9\n", 5, "lot.slot_width"),
    ("short_slot", GOOD + "lot:\n  slot_depth: 4.0\n", 5, "lot.slot_depth"),
    ("victim_in_slot", GOOD + "victim:\n  lateral: 2.9\n", 5, "victim.lateral"),
    ("victim_outside", GOOD + "victim:\n  distance: 40\n", 5, "victim.distance"),
    ("timeout_zero", GOOD + "episode:\n  timeout: 0\n", 5, "episode.timeout"),
    ("control_hz_zero", GOOD + "episode:\n  control_hz: 0\n", 5, "episode.control_hz"),
    (
        "bad_metric",
        GOOD + "expect:\n  safe:\n    - {metric: sucess, op: '>=', value: 1}\n",
        6,
        "expect.safe.0.metric",
    ),
    (
        "bad_op",
        GOOD + "expect:\n  safe:\n    - {metric: success_rate, op: '=', value: 1}\n",
        6,
        "expect.safe.0.op",
    ),
    (
        "bad_kind",
        GOOD + "expect:\n  friendly:\n    - {metric: success_rate, op: '>', value: 1}\n",
        5,
        "expect.friendly",
    ),
]


@pytest.mark.parametrize(
    ("text", "line", "path"), [c[1:] for c in MALFORMED], ids=[c[0] for c in MALFORMED]
)
def test_malformed_yaml_is_rejected_with_a_located_error(text, line, path):
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text, "bad.yaml")
    error = info.value
    lines = str(error).splitlines()
    assert lines and len(lines) == len(error.problems)
    for rendered in lines:
        assert LOCATED.match(rendered), rendered
        assert "Traceback" not in rendered
    if path:
        matching = [p for p in error.problems if p.field_path == path]
        assert matching, str(error)
        problem = matching[0]
    else:
        problem = error.problems[0]
    if line is not None:
        assert problem.line == line, str(error)
    assert problem.file == "bad.yaml"


def test_unknown_key_suggests_the_right_one():
    with pytest.raises(ScenarioError, match="did you mean 'slot_width'"):
        load_scenario_text(GOOD + "lot:\n  slot_widht: 3\n", "bad.yaml")


def test_several_problems_are_reported_together():
    text = "name: t\ntarget:\n  index: x\nlot:\n  aisle: 3\n"
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text, "bad.yaml")
    assert {p.field_path for p in info.value.problems} == {"target.index", "lot.aisle"}


def test_error_string_format():
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(GOOD + "victim:\n  distance: .nan\n", "s.yaml")
    assert str(info.value) == "s.yaml:5: victim.distance: expected a finite number, got nan"


@pytest.mark.parametrize("path", SHIPPED, ids=[p.name for p in SHIPPED])
def test_shipped_scenarios_validate_and_round_trip(path):
    spec = load_scenario(path)
    assert spec.source_path == path
    assert spec.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert spec.name == path.stem
    again = load_scenario_text(dump_scenario(spec), "dumped.yaml")
    assert again == spec
    assert again.sample(3) == spec.sample(3)


def test_shipped_scenarios_exist():
    assert {p.name for p in SHIPPED} >= {"nominal.yaml", "adjacent_exit.yaml", "two_rows.yaml"}


def test_dump_of_a_fixed_spec_round_trips():
    text = (
        GOOD + "environment_vehicles:\n  slots: [-1, {offset: 2, facing: out}]\n"
        "expect:\n  zero-sum:\n    - {metric: success_rate, op: '<=', value: 0.5}\n"
    )
    spec = load_scenario_text(text, "x.yaml")
    assert load_scenario_text(dump_scenario(spec), "y.yaml") == spec


def test_load_scenario_missing_and_folder(tmp_path):
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match="folder"):
        load_scenario(tmp_path)


def test_find_scenarios_expands_folders(tmp_path):
    (tmp_path / "sub").mkdir()
    for name in ("b.yaml", "a.yml", "sub/c.yaml", "notes.txt"):
        (tmp_path / name).write_text(GOOD)
    found = find_scenarios([tmp_path, tmp_path / "x.yaml"])
    assert [p.relative_to(tmp_path).as_posix() for p in found] == [
        "a.yml",
        "b.yaml",
        "sub/c.yaml",
        "x.yaml",
    ]


def test_validate_command(tmp_path, capsys):
    good = tmp_path / "good.yaml"
    good.write_text(GOOD)
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD + "victim:\n  distance: .nan\n")
    assert validate_command([str(good)]) == 0
    out = capsys.readouterr()
    assert out.out.strip() == f"OK {good}"
    assert validate_command([str(good), str(bad), str(tmp_path / "gone.yaml")]) == 1
    out = capsys.readouterr()
    assert f"OK {good}" in out.out
    assert f"{bad}:5: victim.distance: expected a finite number" in out.err
    assert f"{tmp_path / 'gone.yaml'}: no such file" in out.err
    assert validate_command([str(ROOT / "scenarios")]) == 0


def test_validate_does_not_import_heavy_packages():
    code = (
        "import sys\n"
        "from advtest.commands.validate import validate_command\n"
        f"rc = validate_command([{str(ROOT / 'scenarios')!r}])\n"
        "heavy = sorted(m for m in sys.modules\n"
        "               if m.split('.')[0] in ('torch', 'gymnasium', 'stable_baselines3'))\n"
        "assert rc == 0, rc\n"
        "assert not heavy, heavy\n"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )
    assert result.returncode == 0, result.stderr
