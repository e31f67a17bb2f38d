"""advtest falsify: Hypothesis search over a scenario's free parameters for victim failures."""

from __future__ import annotations

import dataclasses
import json
import re
import shlex
import subprocess
import sys
from pathlib import Path

from hypothesis import HealthCheck, given, settings

from advtest.cli import main
from advtest.falsify import EXIT_FOUND, FailingCase, Falsifier, falsify_command, fixed_scenarios
from advtest.scenario import dump_scenario, load_scenario, load_scenario_text

REPO = Path(__file__).resolve().parents[1]
ADJACENT = REPO / "scenarios" / "adjacent_exit.yaml"
DISTRIBUTIONS = re.compile(r"\b(uniform|randint|choice)\b")


def _no_distributions(path: Path) -> bool:
    # Everything after the name and description (which may quote the source's path).
    return not DISTRIBUTIONS.search(path.read_text().split("\nlot:")[1])


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(fixed_scenarios(load_scenario(ADJACENT)))
def test_fixed_scenarios_stay_within_the_distributions(spec):
    text = dump_scenario(spec)
    assert not DISTRIBUTIONS.search(text.split("lot:")[1])
    assert load_scenario_text(text) == spec
    assert spec.expect is None
    assert 2 <= spec.target.index <= 7 and spec.target.alignment in ("front", "rear")
    (adversary,) = spec.adversaries
    assert adversary.slot_offset in (-1, 1) and adversary.facing in ("in", "out")
    assert 10 <= spec.victim.distance <= 16 and -1 <= spec.victim.lateral <= 1
    (parked,) = spec.environment_vehicles.slots
    assert parked.offset == -adversary.slot_offset  # within 1, the other neighbour


def _check_written(out: Path, printed: str, tmp_path: Path) -> None:
    written = sorted(out.glob("*.yaml"))
    assert written, printed
    assert "DID NOT REPRODUCE" not in printed and "reproduced" in printed
    commands = re.findall(r"^\s+(advtest run .* --episodes 1 --seed \d+)$", printed, re.M)
    assert len(commands) == len(written)
    for path, command in zip(written, commands, strict=True):
        assert _no_distributions(path)
        load_scenario(path)  # valid
        # The printed command, run through the CLI, fails the same way.
        replay = tmp_path / f"replay-{path.stem}"
        assert main(shlex.split(command)[1:] + ["--out", str(replay)]) == 0
        results = json.loads((replay / "results.json").read_text())
        (condition,) = results["conditions"].values()
        assert condition["metrics"]["success_rate"] == 0.0


def test_finds_a_reproducing_failure_of_the_scripted_parker(tmp_path, capsys):
    # adjacent_exit with the victim starting near the north edge of the aisle, close to the
    # target: the scripted parker fails about one episode in five there against a random
    # adversary (about one in twenty over the whole scenario).
    text = ADJACENT.read_text().replace(
        "lateral: {uniform: [-1.0, 1.0]}", "lateral: {uniform: [0.7, 1.0]}").replace(
        "distance: {uniform: [10, 16]}", "distance: {uniform: [10, 12]}")
    path = tmp_path / "adjacent_exit_north.yaml"
    path.write_text(text)
    out = tmp_path / "found"
    status = falsify_command(str(path), adversary="random", victim="scripted",
                             max_examples=40, seed=0, out=out)
    printed = capsys.readouterr().out
    assert status == 0, printed
    _check_written(out, printed, tmp_path)


def test_cli_finds_a_failure_in_adjacent_exit(tmp_path):
    # A fresh process: Hypothesis mixes constants of the imported local modules into its
    # draws, so a search is reproducible per process setup, not inside an arbitrary test run.
    out = tmp_path / "found"
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "falsify", str(ADJACENT), "--victim", "scripted",
         "--adversary", "random", "--max-examples", "100", "--seed", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr
    _check_written(out, proc.stdout, tmp_path)


def test_search_is_deterministic_and_shrinks(tmp_path):
    # The scripted parker cannot park within 3 s: every example fails (a timeout).
    text = ADJACENT.read_text().replace("episode: {timeout: 120,", "episode: {timeout: 3,")
    path = tmp_path / "short.yaml"
    path.write_text(text)
    spec = load_scenario(path)
    runs = []
    for _ in range(2):
        falsifier = Falsifier(spec, victim="scripted", adversary="random")
        runs.append(falsifier.search(max_examples=10, seed=3))
    first, second = runs
    # One minimal case per failure mode: a timeout parking nose-in and one reversing in.
    assert [c.mode for c in first] == ["timeout-front", "timeout-rear"]
    assert [(c.spec, c.run_seed) for c in first] == [(c.spec, c.run_seed) for c in second]
    for case, alignment in zip(first, ("front", "rear"), strict=True):
        # Each shrunk to the simplest draw of its mode: the lowest target index, the first
        # choices, the seed 0.
        assert case.run_seed == 0
        assert case.spec.target.index == 2 and case.spec.target.alignment == alignment
        assert case.spec.adversaries[0].slot_offset == -1
        assert case.spec.adversaries[0].facing == "in"
        assert case.spec.victim.distance == 10.0


def test_cli_reports_no_failure_cleanly(tmp_path, capsys):
    text = (REPO / "scenarios" / "nominal.yaml").read_text()
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.M | re.S)
    text = text.replace("count: {randint: [0, 2]}", "count: 0").replace(
        "index: {randint: [2, 7]}", "index: 4").replace(
        "alignment: {choice: [front, rear]}", "alignment: front").replace(
        "distance: {uniform: [10, 16]}", "distance: 12").replace(
        "lateral: {uniform: [-1.0, 1.0]}", "lateral: 0").replace(
        "heading: {uniform: [-10, 10]}", "heading: 0")
    path = tmp_path / "easy.yaml"
    path.write_text(text)
    assert main(["falsify", str(path), "--victim", "scripted", "--max-examples", "3",
                 "--out", str(tmp_path / "none")]) == 0
    printed = capsys.readouterr().out
    assert "1 episodes of" in printed and "0 minimal failing case(s)" in printed
    assert not (tmp_path / "none").exists()


def _short_timeout(tmp_path: Path) -> Path:
    # The scripted parker cannot park within 3 s: every example fails (a timeout).
    path = tmp_path / "short.yaml"
    path.write_text(ADJACENT.read_text().replace("episode: {timeout: 120,",
                                                 "episode: {timeout: 3,"))
    return path


def test_fail_on_found_exits_non_zero_when_failures_are_found(tmp_path, capsys):
    path = _short_timeout(tmp_path)
    common = ["falsify", str(path), "--victim", "scripted", "--max-examples", "3"]
    assert main([*common, "--out", str(tmp_path / "a")]) == 0  # default unchanged
    capsys.readouterr()
    assert main([*common, "--out", str(tmp_path / "b"), "--fail-on-found"]) == EXIT_FOUND
    printed = capsys.readouterr().out
    # Every distinct mode gets its own minimal YAML, with its mode in the header.
    written = sorted((tmp_path / "b").glob("*.yaml"))
    modes = [p.read_text().split("(mode ")[1].split(")")[0] for p in written]
    assert len(set(modes)) == len(modes) == len(re.findall(r"^  \[", printed, re.M))
    assert {"timeout-front", "timeout-rear"} <= set(modes)
    # No single parameter makes a 3 s episode long enough.
    for mode in ("timeout-front", "timeout-rear"):
        assert re.search(rf"\[{mode}\].*\n    deciding: none", printed), printed
    # Nothing failing, --fail-on-found still exits 0 (see test_cli_reports_no_failure_cleanly).


def test_deciding_parameters_name_the_parameter_that_flips_the_outcome(monkeypatch):
    spec = load_scenario(ADJACENT)
    falsifier = Falsifier(spec, victim="scripted", adversary="none")
    template = falsifier.play(next(iter(_fixed(spec, 1))), 0)

    def outcome(fixed, run_seed):
        # A victim that fails exactly when it starts more than 13 m from the target.
        fails = fixed.victim.distance > 13.0
        return dataclasses.replace(template, success=not fails,
                                   termination="timeout" if fails else "success")

    monkeypatch.setattr(falsifier.episodes, "play_many",
                        lambda cases: [outcome(f, s) for f, s in cases])
    failing_spec, passing_spec = _fixed(spec, 2)
    failing_spec = _with(failing_spec, victim={"distance": 15.5, "lateral": 0.4,
                                               "heading": 3.0})
    passing_spec = _with(passing_spec, victim={"distance": 11.0, "lateral": -0.2,
                                               "heading": -4.0})
    falsifier.passing.append((passing_spec, 0))
    case = FailingCase(failing_spec, 0, outcome(failing_spec, 0))
    changes = falsifier.deciding_parameters(case)
    assert [c.parameter for c in changes] == ["victim.distance"]
    # The passing neighbour's value is tried first.
    assert changes[0].failing_value == 15.5 and changes[0].passing_value == 11.0
    assert changes[0].describe() == "victim.distance: 15.5 -> 11.0"
    # A case that every single change leaves failing has no deciding parameter.
    monkeypatch.setattr(falsifier.episodes, "play_many",
                        lambda cases: [outcome(_with(f, victim={"distance": 15.5}), s)
                                       for f, s in cases])
    assert falsifier.deciding_parameters(case) == []


def _fixed(spec, n):
    from hypothesis import find

    found = []

    def collect(fixed):
        found.append(fixed)
        return len(found) >= n

    find(fixed_scenarios(spec), collect, settings=settings(database=None, max_examples=50))
    return found[:n]


def _with(spec, **sections):
    data = spec.model_dump(mode="json", exclude_none=True)
    for key, values in sections.items():
        data[key].update(values)
    return type(spec).model_validate(data)
