"""ONNX policies: ``advtest export --onnx`` matches SB3's deterministic actions to 1e-5, ONNX
victims run ``advtest run`` and the pytest gate, and malformed or mismatched models are one
``PolicyError`` line before any episode runs.
"""

from __future__ import annotations

import json
import re
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import advtest.agents.policies as policies
from advtest.agents.onnx_policy import actor_to_onnx, export_onnx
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

REPO = Path(__file__).resolve().parents[1]


def _sb3(algorithm: str, observation_space: gym.Space, path: Path, **policy_kwargs) -> object:
    import stable_baselines3 as sb3

    from advtest.train.common import dummy_env

    extra = {"buffer_size": 10} if algorithm in ("SAC", "TD3") else {}
    model = getattr(sb3, algorithm)("MlpPolicy", dummy_env(observation_space, action_space()),
                                    policy_kwargs={"net_arch": [32, 16], **policy_kwargs},
                                    device="cpu", seed=3, **extra)
    model.save(str(path))
    return model


def _observations(n: int, size: int) -> np.ndarray:
    # Beyond the box too: the exported clip/unscale must do what SB3's predict does.
    return np.random.default_rng(7).uniform(-4, 4, (n, size)).astype(np.float32)


@pytest.mark.parametrize("algorithm,kwargs", [
    ("PPO", {}), ("A2C", {}), ("SAC", {}), ("TD3", {}),
    ("PPO", {"activation_fn": "ReLU"}), ("SAC", {"activation_fn": "ELU"}),
])
def test_exported_actions_equal_sb3_to_1e_5(algorithm: str, kwargs: dict, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    import torch.nn as nn

    from advtest.cli import main

    kwargs = {k: getattr(nn, v) for k, v in kwargs.items()}
    model = _sb3(algorithm, victim_observation_space(), tmp_path / "p.zip", **kwargs)
    out = tmp_path / "p.onnx"
    assert main(["export", "--onnx", str(tmp_path / "p.zip"), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    onnx_policy = load_policy(str(out), victim_observation_space(), action_space()).predictor
    obs = _observations(257, 120)
    reference, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(onnx_policy.predict(obs)[0], reference, rtol=0, atol=1e-5)
    single, _ = onnx_policy.predict(obs[0])
    np.testing.assert_allclose(single, reference[0], rtol=0, atol=1e-5)


@pytest.mark.parametrize("kind", ["victim", "hardened", "zero-sum", "safe"])
def test_exported_shipped_policies_equal_sb3(kind: str, tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    path = policies.shipped_policy_path(kind)
    if not path.exists():
        pytest.skip(f"no shipped {path.name}")
    out = export_onnx(kind, tmp_path / f"{kind}.onnx")
    entry = policies.read_manifest()[path.name]
    space = victim_observation_space() if entry["role"] == "victim" else \
        adversary_observation_space()
    onnx_policy = policies.load_policy(str(out), space, action_space()) \
        if entry.get("env_version", 0) == policies.current_env_version() else None
    if onnx_policy is None:
        pytest.skip(f"{path.name} is for another env version")
    assert onnx_policy.predictor.metadata["advtest.role"] == entry["role"]
    assert onnx_policy.predictor.metadata["advtest.source_sha256"] == entry["sha256"]
    # The reference is SB3's own loader on the verified shipped file.
    reference = PPO.load(str(path), device="cpu")
    obs = _observations(200, space.shape[0])
    np.testing.assert_allclose(onnx_policy.predictor.predict(obs)[0],
                               reference.predict(obs, deterministic=True)[0], rtol=0, atol=1e-5)


def test_onnx_victim_runs_advtest_run(tmp_path: Path) -> None:
    from advtest.cli import main

    _sb3("PPO", victim_observation_space(), tmp_path / "p.zip")
    export_onnx(str(tmp_path / "p.zip"), tmp_path / "p.onnx")
    out = tmp_path / "run"
    assert main(["run", "nominal", "--victim", str(tmp_path / "p.onnx"), "--episodes", "3",
                 "--workers", "1", "--out", str(out), "--no-progress"]) == 0
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 3 and {r["victim"] for r in records} == {str(tmp_path / "p.onnx")}
    zip_out = tmp_path / "zip_run"
    assert main(["run", "nominal", "--victim", str(tmp_path / "p.zip"), "--episodes", "3",
                 "--workers", "1", "--out", str(zip_out), "--no-progress"]) == 0
    zip_records = [json.loads(line) for line in
                   (zip_out / "episodes.jsonl").read_text().splitlines()]
    assert [r["termination"] for r in records] == [r["termination"] for r in zip_records]


def test_pytest_gate_with_an_onnx_victim(pytester: pytest.Pytester, tmp_path: Path) -> None:
    path = policies.shipped_policy_path("victim")
    entry = policies.read_manifest().get(path.name, {})
    if not path.exists() or entry.get("env_version", 0) != policies.current_env_version():
        pytest.skip("no shipped victim for this env version")
    onnx_file = export_onnx("victim", pytester.path / "victim.onnx")
    text = (REPO / "scenarios" / "nominal.yaml").read_text()
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    pytester.makefile(".yaml", gate=text + textwrap.dedent("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.9}
    """))
    result = pytester.runpytest_subprocess("gate.yaml", "--advtest-victim", onnx_file.name,
                                "--advtest-episodes", "16", "-p", "no:randomly")
    result.assert_outcomes(passed=1)


# --------------------------------------------------------------------------- mismatches


def _raw_model(input_shape: list, n_inputs: int = 1, dtype: int | None = None) -> bytes:
    from onnx import TensorProto, helper

    dtype = TensorProto.FLOAT if dtype is None else dtype
    inputs = [helper.make_tensor_value_info(f"x{i}", dtype, input_shape) for i in range(n_inputs)]
    nodes = [helper.make_node("Identity", ["x0"], ["y"])]
    graph = helper.make_graph(nodes, "g", inputs,
                              [helper.make_tensor_value_info("y", dtype, input_shape)])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    return model.SerializeToString()


@pytest.mark.parametrize("name,data,message", [
    ("garbage", b"not a protobuf at all", "not a valid ONNX model"),
    ("narrow", _raw_model(["batch", 7]), "ONNX input 'x0' has shape ['batch', 7]; the victim "
                                         "observes (120,) floats, so the input must be "
                                         "[batch, 120]"),
    ("two_inputs", _raw_model(["batch", 120], 2), "has 2 inputs (x0, x1)"),
    ("doubles", _raw_model(["batch", 120], dtype=11), "is tensor(double), expected tensor(float)"),
    ("batch8", _raw_model([8, 120]), "fixed batch of 8"),
    ("echo", _raw_model(["batch", 120]), "ONNX output has shape ['batch', 120]; the action is "
                                         "(4,) floats"),
])
def test_bad_onnx_models_are_one_line_errors(name: str, data: bytes, message: str,
                                             tmp_path: Path) -> None:
    path = tmp_path / f"{name}.onnx"
    path.write_bytes(data)
    with pytest.raises(PolicyError) as info:
        load_policy(str(path), victim_observation_space(), action_space())
    assert message in str(info.value) and str(info.value).startswith(str(path))
    assert "\n" not in str(info.value)


def test_onnx_adversary_as_victim_names_the_roles(tmp_path: Path, capsys) -> None:
    from advtest.cli import main

    _sb3("PPO", adversary_observation_space(), tmp_path / "adv.zip")
    export_onnx(str(tmp_path / "adv.zip"), tmp_path / "adv.onnx")
    out = tmp_path / "run"
    assert main(["run", "nominal", "--victim", str(tmp_path / "adv.onnx"), "--episodes", "1",
                 "--workers", "1", "--out", str(out), "--no-progress"]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "an ONNX adversary policy given as the victim" in line
    assert "['batch', 55]" in line and "(120,)" in line
    assert not out.exists()


def test_onnx_of_another_env_version_is_refused(tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import advtest.envs

    model = _sb3("PPO", victim_observation_space(), tmp_path / "p.zip")
    actor = policies.mlp_actor_from_sb3(model)
    proto = actor_to_onnx(actor, metadata={"advtest.env_version": "0",
                                           "advtest.command": "advtest train victim"})
    (tmp_path / "old.onnx").write_bytes(proto.SerializeToString())
    monkeypatch.setattr(advtest.envs, "ENV_VERSION", 1, raising=False)
    with pytest.raises(PolicyError, match=r"trained for env version 0, this advtest runs env "
                                          r"version 1.*retrain it: advtest train victim"):
        load_policy(str(tmp_path / "old.onnx"), victim_observation_space(), action_space())


def test_export_refuses_what_it_cannot_export(tmp_path: Path, capsys) -> None:
    from advtest.cli import main

    assert main(["export", "--onnx", str(tmp_path / "none.zip"), "--out",
                 str(tmp_path / "x.onnx")]) == 1
    assert "no such policy file" in capsys.readouterr().err
    _sb3("PPO", victim_observation_space(), tmp_path / "p.zip")
    assert main(["export", "--onnx", str(tmp_path / "p.zip"), "--out",
                 str(tmp_path / "x.txt")]) == 1
    assert "--out must end in .onnx" in capsys.readouterr().err


def test_pytest_gate_with_an_untrained_onnx_victim_fails_on_the_data(
    pytester: pytest.Pytester, tmp_path: Path
) -> None:
    """Independent of the shipped policies: the gate runs the ONNX victim and judges its data."""
    _sb3("PPO", victim_observation_space(), tmp_path / "p.zip")
    export_onnx(str(tmp_path / "p.zip"), pytester.path / "untrained.onnx")
    text = (REPO / "scenarios" / "nominal.yaml").read_text()
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    pytester.makefile(".yaml", gate=text + textwrap.dedent("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.9}
    """))
    result = pytester.runpytest_subprocess("gate.yaml", "--advtest-victim", "untrained.onnx",
                                "--advtest-episodes", "16", "-p", "no:randomly")
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*advtest gate success_rate>=0.9 violated*",
                                 "*victim untrained.onnx*"])
