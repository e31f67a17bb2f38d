"""Hostile policy files, generated: any corruption of a zip's bytes or of its JSON metadata, and
of an ONNX model's bytes, is a ``PolicyError`` (or a clean load), never another exception, and
never runs code."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from advtest.agents.policies import PolicyError, load_policy
from advtest.envs.parking import action_space, victim_observation_space


class _Files(dict):
    def __repr__(self) -> str:  # keep Hypothesis' failure reports short
        return f"<policy files {sorted(self)}>"


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    from stable_baselines3 import PPO

    from advtest.agents.onnx_policy import export_onnx
    from advtest.train.common import dummy_env

    folder = tmp_path_factory.mktemp("fuzz")
    PPO("MlpPolicy", dummy_env(victim_observation_space(), action_space()),
        policy_kwargs={"net_arch": [8]}, device="cpu", seed=0).save(str(folder / "p.zip"))
    export_onnx(str(folder / "p.zip"), folder / "p.onnx")
    return _Files(zip=(folder / "p.zip").read_bytes(), onnx=(folder / "p.onnx").read_bytes())


def _load(data: bytes, suffix: str, tmp_path: Path) -> None:
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(data)
    try:
        loaded = load_policy(str(path), victim_observation_space(), action_space())
    except PolicyError as exc:
        assert "\n" not in str(exc) and str(exc).startswith(str(path))
        return
    actions, _ = loaded.predictor.predict(np.zeros((2, 120), np.float32))
    assert np.asarray(actions).shape == (2, 4)


edits = st.lists(st.tuples(st.integers(0, 10**6), st.integers(0, 255)), min_size=1, max_size=8)


@settings(max_examples=60)
@given(edits=edits, cut=st.one_of(st.none(), st.integers(0, 10**6)))
def test_corrupted_zip_bytes(good: dict[str, bytes], tmp_path_factory, edits, cut) -> None:
    data = bytearray(good["zip"])
    for position, value in edits:
        data[position % len(data)] = value
    if cut is not None:
        data = data[: cut % len(data)]
    _load(bytes(data), ".zip", tmp_path_factory.mktemp("z"))


json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats() | st.text(max_size=40),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=12), inner,
                                                                max_size=4),
    max_leaves=12)
KEYS = ["observation_space", "action_space", "policy_kwargs", "policy_class", "use_sde",
        "clip_range"]


@settings(max_examples=60)
@given(key=st.sampled_from(KEYS), subkey=st.one_of(st.none(), st.sampled_from(
    ["_shape", "low", "high", ":type:", "net_arch", "activation_fn", "__module__"])),
    value=json_values)
def test_hostile_zip_metadata(good: dict[str, bytes], tmp_path_factory, key, subkey,
                              value) -> None:
    import io

    src = zipfile.ZipFile(io.BytesIO(good["zip"]))
    meta = json.loads(src.read("data"))
    if subkey is not None and isinstance(meta.get(key), dict):
        meta[key][subkey] = value
    else:
        meta[key] = value
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, json.dumps(meta) if item.filename == "data" else src.read(item))
    _load(out.getvalue(), ".zip", tmp_path_factory.mktemp("m"))


@settings(max_examples=60)
@given(edits=edits, cut=st.one_of(st.none(), st.integers(0, 10**6)))
def test_corrupted_onnx_bytes(good: dict[str, bytes], tmp_path_factory, edits, cut) -> None:
    data = bytearray(good["onnx"])
    for position, value in edits:
        data[position % len(data)] = value
    if cut is not None:
        data = data[: cut % len(data)]
    _load(bytes(data), ".onnx", tmp_path_factory.mktemp("o"))
