"""Python policies by import path (``--victim package.module:factory``).

A good one runs ``advtest run`` and the pytest gate; every mismatch (missing module or
attribute, a factory that raises, no ``predict``, declared spaces of another role, a wrong
output shape, ``predict`` raising) is one ``PolicyError`` line before any episode runs.
"""

from __future__ import annotations

import json
import re
import sys
import textwrap
from pathlib import Path

import pytest

from advtest.agents.policies import PolicyError, load_policy
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.parking import action_space, victim_observation_space

pytest_plugins = ["pytester"]

# pytester's in-process runs restore sys.modules afterwards, and torch, onnx and onnxruntime
# cannot be imported twice in one process: import what the inner sessions need here.
import onnx  # noqa: E402, F401
import onnxruntime  # noqa: E402, F401
import stable_baselines3  # noqa: E402, F401
import torch  # noqa: E402, F401
import torch._dynamo  # noqa: E402, F401 (imported lazily by torch.manual_seed)
import tqdm.auto  # noqa: E402, F401

import advtest.agents.onnx_policy  # noqa: E402, F401
import advtest.agents.scripted  # noqa: E402, F401
import advtest.harness.lockstep  # noqa: E402, F401
import advtest.harness.study  # noqa: E402, F401

MODULE = '''
import numpy as np
import gymnasium as gym

from advtest.agents.scripted import ScriptedParker


def make_parker():
    return ScriptedParker()


def make_with_spaces(observation_space, action_space):
    class Still:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.tile(action_space.low, (len(obs), 1)), None
    return Still()


class Declared:
    observation_space = gym.spaces.Box(-1, 1, (55,), np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 4), np.float32), None


class WrongWidth:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.zeros((len(obs), 2), np.float32), None


class Raises:
    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        raise RuntimeError("planner not initialised")


def broken_factory():
    raise ValueError("no map loaded")


not_a_policy = 42
parker = ScriptedParker()


def weights_a():
    p = ScriptedParker()
    p.content_sha256 = "a" * 64
    return p


def weights_b():
    p = ScriptedParker()
    p.content_sha256 = "b" * 64
    return p
'''


@pytest.fixture
def module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> str:
    """A user module ``my_policies_<n>`` importable from a temp folder."""
    name = f"my_policies_{abs(hash(str(tmp_path))) % 10**8}"
    (tmp_path / f"{name}.py").write_text(MODULE, encoding="utf-8")
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def test_factory_object_and_space_aware_factory_load(module: str) -> None:
    from advtest.agents.scripted import ScriptedParker

    for attribute in ("make_parker", "parker", "make_with_spaces"):
        loaded = load_policy(f"{module}:{attribute}", victim_observation_space(), action_space())
        assert loaded.label == f"{module}:{attribute}" and loaded.sha256 is not None
        if attribute != "make_with_spaces":
            assert isinstance(loaded.predictor, ScriptedParker)


def test_declared_content_sha256_is_part_of_the_identity(module: str) -> None:
    """Same code, other weights: another victim_sha256 (records, reports, the attack cache)."""
    shas = {a: load_policy(f"{module}:{a}", victim_observation_space(), action_space()).sha256
            for a in ("make_parker", "weights_a", "weights_b")}
    assert len(set(shas.values())) == 3
    again = load_policy(f"{module}:weights_a", victim_observation_space(), action_space())
    assert again.sha256 == shas["weights_a"]


BAD = {
    "no_such_module_xyz:make": "cannot import module 'no_such_module_xyz'",
    "{m}:missing": "module '{m}' has no attribute 'missing'",
    "{m}:broken_factory": "calling broken_factory() raised ValueError: no map loaded",
    "{m}:not_a_policy": "int object is neither a policy (no predict method) nor a factory",
    "{m}:Declared": "an adversary policy given as the victim: it observes (55,) (acts (4,)), "
                    "the victim observes (120,) and acts (4,)",
    "{m}:WrongWidth": "returned actions of shape (2, 2), expected (2, 4)",
    "{m}:Raises": "raised RuntimeError: planner not initialised",
}


@pytest.mark.parametrize("spec", sorted(BAD))
def test_mismatches_are_one_line_policy_errors(module: str, spec: str) -> None:
    with pytest.raises(PolicyError) as info:
        load_policy(spec.format(m=module), victim_observation_space(), action_space())
    message = str(info.value)
    assert BAD[spec].format(m=module) in message, message
    assert message.startswith(spec.format(m=module)) and "\n" not in message


def test_victim_factory_as_adversary_is_refused_by_its_probe(module: str) -> None:
    # ScriptedParker reads victim observations: given 55 floats its predict fails, cleanly.
    with pytest.raises(PolicyError, match=r"predict on a batch of 2 adversary observations"):
        load_policy(f"{module}:make_parker", adversary_observation_space(), action_space())


def test_cli_run_with_an_imported_victim(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The module is found in the current folder, also by the worker processes."""
    import subprocess

    (tmp_path / "team_stack.py").write_text(MODULE, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run"
    env = {"PYTHONPATH": str(Path(__file__).resolve().parents[1]),
           "PATH": "/usr/bin:/bin"}
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim",
         "team_stack:make_parker", "--episodes", "4", "--workers", "2", "--out", str(out),
         "--no-progress"], capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 4 and {r["victim"] for r in records} == {"team_stack:make_parker"}
    assert sum(r["success"] for r in records) >= 3  # the scripted parker parks
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim", "team_stack:nope",
         "--episodes", "1", "--out", str(tmp_path / "bad"), "--no-progress"],
        capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line == "advtest: team_stack:nope: module 'team_stack' has no attribute 'nope'"
    assert not (tmp_path / "bad").exists()


def test_pytest_gate_with_an_imported_victim(pytester: pytest.Pytester) -> None:
    pytester.makepyfile(gate_policies=MODULE)
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "nominal.yaml").read_text()
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    pytester.makefile(".yaml", gate=text + textwrap.dedent("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.6}
    """))
    pytester.syspathinsert()
    result = pytester.runpytest_subprocess(
        "gate.yaml", "--advtest-victim", "gate_policies:make_parker", "--advtest-episodes", "16",
        "-p", "no:randomly")
    result.assert_outcomes(passed=1)
    result = pytester.runpytest_subprocess(
        "gate.yaml", "--advtest-victim", "gate_policies:WrongWidth", "--advtest-episodes", "16",
        "-p", "no:randomly")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*returned actions of shape (2, 2), expected (2, 4)*"])
