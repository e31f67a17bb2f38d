"""Bad policy input: corrupt, truncated and foreign zips, policies of other spaces or roles,
and shipped policies whose bytes no longer match MANIFEST.yaml.

Each is refused with a ``PolicyError`` whose message names the file and the problem, and
``advtest run ... --victim BAD`` exits 1 with that one line before any episode runs.
"""

from __future__ import annotations

import hashlib
import io
import pickle
import shutil
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import advtest.agents.policies as policies
from advtest.agents.policies import PolicyError, load_policy, sha256_of
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.parking import action_space, victim_observation_space

SMALL_ARCH = [8]


def _save_ppo(path: Path, observation_space: gym.Space, action: gym.Space) -> Path:
    from stable_baselines3 import PPO

    from advtest.train.common import dummy_env

    model = PPO("MlpPolicy", dummy_env(observation_space, action),
                policy_kwargs={"net_arch": dict(pi=SMALL_ARCH, vf=SMALL_ARCH),
                               "log_std_init": -1.0},
                device="cpu", seed=0)
    model.save(str(path))
    return path


@pytest.fixture(scope="module")
def zips(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Good and bad policy files, built once."""
    folder = tmp_path_factory.mktemp("zips")
    good = _save_ppo(folder / "victim_small.zip", victim_observation_space(), action_space())
    raw = good.read_bytes()
    files = {
        "good": good,
        "adversary_shaped": _save_ppo(folder / "adversary_small.zip",
                                      adversary_observation_space(), action_space()),
        "other_obs": _save_ppo(folder / "other_obs.zip",
                               gym.spaces.Box(-1, 1, (7,), np.float32), action_space()),
        "other_action": _save_ppo(folder / "other_action.zip", victim_observation_space(),
                                  gym.spaces.Box(-1, 1, (2,), np.float32)),
    }
    (folder / "truncated.zip").write_bytes(raw[: len(raw) // 2])
    files["truncated"] = folder / "truncated.zip"
    corrupt = bytearray(raw)
    for i in range(300, min(len(corrupt), 3000), 5):
        corrupt[i] ^= 0xFF
    (folder / "corrupt.zip").write_bytes(bytes(corrupt))
    files["corrupt"] = folder / "corrupt.zip"
    (folder / "text.zip").write_text("not a zip at all\n", encoding="utf-8")
    files["text"] = folder / "text.zip"
    (folder / "empty.zip").write_bytes(b"")
    files["empty"] = folder / "empty.zip"
    with zipfile.ZipFile(folder / "foreign.zip", "w") as archive:
        archive.writestr("readme.txt", "a zip, but not a stable-baselines3 one")
    files["foreign"] = folder / "foreign.zip"
    # A zip whose 'data' entry is garbage: SB3's loader fails on it.
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(folder / "bad_data.zip", "w") as dst:
        for item in src.infolist():
            dst.writestr(item, b"{not json" if item.filename == "data" else src.read(item))
    files["bad_data"] = folder / "bad_data.zip"
    return files


BAD = {
    "truncated": "not a zip file",
    "corrupt": "corrupt zip",
    "text": "not a zip file",
    "empty": "not a zip file",
    "foreign": "no policy.pth",
    "bad_data": "cannot be loaded by stable-baselines3",
    "adversary_shaped": "expects observations of shape (55,)",
    "other_obs": "expects observations of shape (7,)",
    "other_action": "acts with shape (2,)",
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_victim_zip_is_a_clear_policy_error(zips: dict[str, Path], kind: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(PolicyError) as info:
            load_policy(str(zips[kind]), victim_observation_space(), action_space())
    message = str(info.value)
    assert BAD[kind] in message, message
    assert str(zips[kind]) in message and "\n" not in message


def test_victim_policy_passed_as_adversary_is_refused(zips: dict[str, Path]) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        with pytest.raises(PolicyError, match=r"shape \(120,\), this env gives \(55,\)"):
            load_policy(str(zips["good"]), adversary_observation_space(), action_space())


def test_good_user_zip_loads_with_a_warning(zips: dict[str, Path]) -> None:
    with pytest.warns(UserWarning, match="only zips you trust"):
        loaded = load_policy(str(zips["good"]), victim_observation_space(), action_space())
    obs = np.zeros((3, *victim_observation_space().shape), dtype=np.float32)
    actions, _ = loaded.predictor.predict(obs, deterministic=True)
    assert np.asarray(actions).shape == (3, 4)
    assert loaded.sha256 == sha256_of(zips["good"])


@pytest.mark.parametrize("kind", ["truncated", "corrupt", "foreign", "adversary_shaped",
                                  "other_obs"])
def test_run_with_a_bad_victim_exits_1_before_any_episode(
    zips: dict[str, Path], kind: str, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    from advtest.cli import main

    out = tmp_path / "run"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        code = main(["run", "nominal", "--victim", str(zips[kind]), "--episodes", "2",
                     "--workers", "1", "--out", str(out), "--no-progress"])
    assert code == 1
    err = capsys.readouterr().err
    (line,) = err.strip().splitlines()
    assert line.startswith("advtest: ") and BAD[kind] in line
    assert not out.exists(), "the run started before the policy was checked"


def test_run_with_a_bad_victim_subprocess_has_no_traceback(zips: dict[str, Path],
                                                           tmp_path: Path) -> None:
    kind = "adversary_shaped"
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim", str(zips[kind]),
         "--episodes", "2", "--workers", "1", "--out", str(tmp_path / kind), "--no-progress"],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    # The last line is the error; before it only the "load only zips you trust" warning.
    *before, line = proc.stderr.strip().splitlines()
    assert line.startswith("advtest: ") and BAD[kind] in line
    assert all("UserWarning" in b or b.startswith(" ") for b in before), before
    assert not (tmp_path / kind).exists()


# --------------------------------------------------------------------------- shipped policies


@pytest.fixture
def shipped(tmp_path: Path, zips: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> Path:
    """A shipped-policies folder in tmp holding a small victim.zip and its manifest."""
    folder = tmp_path / "policies"
    folder.mkdir()
    shutil.copy(zips["good"], folder / "victim.zip")
    _write_manifest(folder, sha256_of(folder / "victim.zip"))
    monkeypatch.setattr(policies, "policies_dir", lambda: folder)
    monkeypatch.setattr("advtest.paths.policies_dir", lambda: folder)
    return folder


def _write_manifest(folder: Path, sha: str, **extra: object) -> None:
    entry = {"sha256": sha, "algorithm": "PPO", "net_arch": SMALL_ARCH, **extra}
    (folder / "MANIFEST.yaml").write_text(yaml.safe_dump({"policies": {"victim.zip": entry}}),
                                          encoding="utf-8")


def test_shipped_policy_loads_weights_only_without_warning(shipped: Path) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)  # no "unpickles code" warning
        loaded = load_policy("victim", victim_observation_space(), action_space())
    assert loaded.path == shipped / "victim.zip"
    obs = np.zeros((2, *victim_observation_space().shape), dtype=np.float32)
    assert np.asarray(loaded.predictor.predict(obs, deterministic=True)[0]).shape == (2, 4)


def test_tampered_shipped_policy_is_refused(shipped: Path) -> None:
    with (shipped / "victim.zip").open("ab") as handle:
        handle.write(b"\0")  # one byte appended: still a valid zip, another sha256
    for spec in ("victim", str(shipped / "victim.zip")):
        with pytest.raises(PolicyError) as info:
            load_policy(spec, victim_observation_space(), action_space())
        message = str(info.value)
        assert "does not match MANIFEST.yaml" in message and "refusing" in message
        assert sha256_of(shipped / "victim.zip")[:12] in message


def test_manifest_with_another_sha_is_refused(shipped: Path, tmp_path: Path,
                                              capsys: pytest.CaptureFixture) -> None:
    from advtest.cli import main

    _write_manifest(shipped, "0" * 64)
    with pytest.raises(PolicyError, match=r"sha256 [0-9a-f]{12}\.\.\. does not match .*000000"):
        load_policy("victim", victim_observation_space(), action_space())
    assert main(["run", "nominal", "--episodes", "1", "--workers", "1", "--out",
                 str(tmp_path / "run"), "--no-progress"]) == 1
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "does not match MANIFEST.yaml" in line
    assert not (tmp_path / "run").exists()


def test_shipped_policy_without_manifest_entry_is_refused(shipped: Path) -> None:
    (shipped / "MANIFEST.yaml").write_text("policies: {}\n", encoding="utf-8")
    with pytest.raises(PolicyError, match="no entry in MANIFEST.yaml"):
        load_policy("victim", victim_observation_space(), action_space())


@pytest.mark.parametrize("text", ["policies: [", "policies: 3\n", "- a\n- b\n", "\xff\xfe"])
def test_malformed_manifest_is_a_policy_error(shipped: Path, text: str) -> None:
    (shipped / "MANIFEST.yaml").write_bytes(text.encode("latin-1"))
    with pytest.raises(PolicyError, match="MANIFEST.yaml"):
        load_policy("victim", victim_observation_space(), action_space())


class _Boom:
    def __reduce__(self):  # pragma: no cover - never unpickled by advtest
        return (print, ("unpickled code ran",))


def test_matching_sha_with_pickled_code_is_still_not_unpickled(
    shipped: Path, capsys: pytest.CaptureFixture
) -> None:
    """A manifest edited to match a zip whose policy.pth holds code: weights_only refuses."""
    victim = shipped / "victim.zip"
    buffer = io.BytesIO()
    with zipfile.ZipFile(victim) as src, zipfile.ZipFile(buffer, "w") as dst:
        for item in src.infolist():
            code = pickle.dumps(_Boom(), protocol=2)
            dst.writestr(item, code if item.filename == "policy.pth" else src.read(item))
    victim.write_bytes(buffer.getvalue())
    _write_manifest(shipped, hashlib.sha256(buffer.getvalue()).hexdigest())
    with pytest.raises(PolicyError, match="not a plain tensor file"):
        load_policy("victim", victim_observation_space(), action_space())
    assert "unpickled code ran" not in capsys.readouterr().out


def test_manifest_architecture_mismatch_is_a_policy_error(shipped: Path) -> None:
    _write_manifest(shipped, sha256_of(shipped / "victim.zip"), net_arch=[16, 16])
    with pytest.raises(PolicyError, match="do not fit the manifest's architecture") as info:
        load_policy("victim", victim_observation_space(), action_space())
    assert "\n" not in str(info.value)


def test_missing_shipped_policy_names_the_train_command(shipped: Path) -> None:
    with pytest.raises(PolicyError, match="advtest train"):
        load_policy("zero-sum", adversary_observation_space(), action_space())
