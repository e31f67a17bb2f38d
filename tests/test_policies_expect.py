"""``expect:`` sections may name an adversary policy file (relative to the scenario file)."""

from __future__ import annotations

import re
import shutil
import textwrap
from pathlib import Path

import pytest

import advtest.agents.policies as policies
from advtest.scenario.errors import ScenarioError
from advtest.scenario.loader import load_scenario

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

REPO = Path(__file__).resolve().parents[1]


def _adjacent_exit_with(expect: str) -> str:
    text = (REPO / "scenarios" / "adjacent_exit.yaml").read_text(encoding="utf-8")
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    return text + textwrap.dedent(expect)


def test_expect_keys_may_be_adversary_files(tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(_adjacent_exit_with("""
        expect:
          adversaries/mine.zip:
            - {metric: success_rate, op: ">=", value: 0.5}
          theirs.onnx:
            - {metric: success_rate, op: ">=", value: 0.5}
          safe:
            - {metric: success_rate, op: ">=", value: 0.5}
    """), encoding="utf-8")
    assert set(load_scenario(path).expect) == {"adversaries/mine.zip", "theirs.onnx", "safe"}


@pytest.mark.parametrize("key", ["bogus", "mine.pkl", '"\\x00.zip"'])
def test_other_expect_keys_are_located_errors(key: str, tmp_path: Path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text(_adjacent_exit_with(f"""
        expect:
          {key}:
            - {{metric: success_rate, op: ">=", value: 0.5}}
    """), encoding="utf-8")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert "a path to an adversary .zip or .onnx" in str(info.value)
    assert re.search(r"s\.yaml:\d+: expect\.", str(info.value))


def test_gate_against_an_adversary_zip_named_in_expect(pytester: pytest.Pytester) -> None:
    zero_sum = policies.shipped_policy_path("zero-sum")
    entry = policies.read_manifest().get(zero_sum.name, {})
    if not zero_sum.exists() or entry.get("env_version", 0) != policies.current_env_version():
        pytest.skip("no shipped zero-sum adversary for this env version")
    (pytester.path / "adversaries").mkdir()
    shutil.copy(zero_sum, pytester.path / "adversaries" / "rammer.zip")  # known by content
    (pytester.path / "gates").mkdir()
    (pytester.path / "gates" / "gate.yaml").write_text(_adjacent_exit_with("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.9}
          ../adversaries/rammer.zip:
            - {metric: success_rate, op: ">=", value: 0.9}
          ../adversaries/missing.zip:
            - {metric: success_rate, op: ">=", value: 0.9}
    """), encoding="utf-8")
    result = pytester.runpytest_subprocess("gates", "--advtest-victim", "scripted",
                                           "--advtest-episodes", "32", "-p", "no:randomly",
                                           "-v")
    # The scripted parker parks without an adversary and fails against the rammer.
    result.assert_outcomes(passed=1, failed=2)
    out = result.stdout.str()
    assert re.search(r"gate\.yaml::none::success_rate>=0\.9 PASSED", out), out
    assert re.search(r"rammer\.zip::success_rate>=0\.9 FAILED", out), out
    assert "advtest gate success_rate>=0.9 violated" in out
    assert "missing.zip: no such policy file" in out
