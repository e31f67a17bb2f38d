"""Bad policy input: corrupt, truncated and foreign zips, policies of other spaces or roles,
shipped policies whose bytes no longer match MANIFEST.yaml (under any spelling, symlinks
included), zips that would need unpickling, and policies trained for another env version.

Each is refused with a ``PolicyError`` whose message names the file and the problem, and
``advtest run ... --victim BAD`` exits 1 with that one line before any episode runs.
"""

from __future__ import annotations

import hashlib
import io
import os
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
    "bad_data": "data entry is not stable-baselines3 JSON metadata",
    "adversary_shaped": "an adversary policy given as the victim: it observes (55,) (acts (4,)), "
                        "the victim observes (120,) and acts (4,)",
    "other_obs": "a policy for another env given as the victim: it observes (7,)",
    "other_action": "acts with shape (2,), the victim needs (4,)",
}


@pytest.mark.parametrize("kind", sorted(BAD))
def test_bad_victim_zip_is_a_clear_policy_error(zips: dict[str, Path], kind: str) -> None:
    with pytest.raises(PolicyError) as info:
        load_policy(str(zips[kind]), victim_observation_space(), action_space())
    message = str(info.value)
    assert BAD[kind] in message, message
    assert str(zips[kind]) in message and "\n" not in message


def test_victim_policy_passed_as_adversary_is_refused(zips: dict[str, Path]) -> None:
    with pytest.raises(PolicyError, match=r"a victim policy given as the adversary: it observes "
                                          r"\(120,\) \(acts \(4,\)\), the adversary observes "
                                          r"\(55,\)"):
        load_policy(str(zips["good"]), adversary_observation_space(), action_space())


def test_good_user_zip_loads_weights_only_and_acts_like_sb3(zips: dict[str, Path]) -> None:
    from stable_baselines3 import PPO

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "unpickles code" warning: nothing is unpickled
        loaded = load_policy(str(zips["good"]), victim_observation_space(), action_space())
    assert isinstance(loaded.predictor, policies.MlpActor)
    obs = np.random.default_rng(0).uniform(-2, 2, (9, 120)).astype(np.float32)
    actions, _ = loaded.predictor.predict(obs, deterministic=True)
    reference, _ = PPO.load(str(zips["good"]), device="cpu").predict(obs, deterministic=True)
    assert actions.shape == (9, 4)
    np.testing.assert_allclose(actions, reference, atol=1e-5)
    assert loaded.sha256 == sha256_of(zips["good"])


def test_sb3_loaders_are_never_called_without_trust(zips: dict[str, Path],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import stable_baselines3 as sb3

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("an SB3 unpickling loader was called")

    for name in ("PPO", "A2C", "SAC", "TD3", "DDPG"):
        monkeypatch.setattr(getattr(sb3, name), "load", refuse)
    load_policy(str(zips["good"]), victim_observation_space(), action_space())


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
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("advtest: ") and BAD[kind] in line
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
    from advtest.spaces import ENV_VERSION

    entry = {"sha256": sha, "algorithm": "PPO", "net_arch": SMALL_ARCH,
             "env_version": ENV_VERSION, **extra}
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
    assert main(["run", "nominal", "--victim", "victim", "--episodes", "1", "--workers", "1",
                 "--out", str(tmp_path / "run"), "--no-progress"]) == 1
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


# --------------------------------------------------------------------------- unpickling, trust


def _with_data(src: Path, dst: Path, edit) -> Path:
    """A copy of an SB3 zip whose JSON ``data`` entry went through ``edit``."""
    import json

    with zipfile.ZipFile(src) as archive, zipfile.ZipFile(dst, "w") as out:
        for item in archive.infolist():
            raw = archive.read(item)
            if item.filename == "data":
                data = json.loads(raw)
                edit(data)
                raw = json.dumps(data).encode()
            out.writestr(item, raw)
    return dst


def _payload(marker: Path) -> str:
    """A cloudpickle-style base64 field that appends a line to ``marker`` when unpickled."""
    import base64

    class Payload:
        def __reduce__(self):  # pragma: no cover - only ever run by an unpickler
            return (exec, (f"open({str(marker)!r}, 'a').write('ran\\n')",))

    return base64.b64encode(pickle.dumps(Payload(), protocol=2)).decode()


@pytest.fixture
def hostile_zip(zips: dict[str, Path], tmp_path: Path) -> tuple[Path, Path]:
    """A user zip whose policy_kwargs name a foreign extractor and carry a pickled payload."""
    marker = tmp_path / "payload_ran.txt"

    def edit(data: dict) -> None:
        data["policy_kwargs"] = {":type:": "<class 'dict'>", ":serialized:": _payload(marker),
                                 "features_extractor_class": "<class 'evil.Extractor'>"}

    return _with_data(zips["good"], tmp_path / "hostile.zip", edit), marker


def test_zip_needing_unpickling_is_refused_without_trust(
    hostile_zip: tuple[Path, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.delenv(policies.TRUST_ENV, raising=False)
    path, marker = hostile_zip
    with pytest.raises(PolicyError) as info:
        load_policy(str(path), victim_observation_space(), action_space())
    message = str(info.value)
    assert "features_extractor_class" in message and "evil.Extractor" in message
    assert "--trust-policy" in message and "ADVTEST_TRUST_POLICIES=1" in message
    assert not marker.exists(), "the zip's pickled payload ran"


def test_cli_refuses_it_in_one_line_and_trust_policy_unpickles_once(
    hostile_zip: tuple[Path, Path], tmp_path: Path
) -> None:
    """F11: the payload runs only with explicit trust, and then once (one algorithm's loader)."""
    path, marker = hostile_zip
    env = {k: v for k, v in os.environ.items() if k != policies.TRUST_ENV}
    command = [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim", str(path),
               "--episodes", "1", "--workers", "1", "--out", str(tmp_path / "run"),
               "--no-progress"]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=120, env=env)
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert "--trust-policy" in line and not marker.exists()
    proc = subprocess.run([*command, "--trust-policy"], capture_output=True, text=True,
                          timeout=120, env=env)
    assert marker.read_text() == "ran\n", proc.stderr  # unpickled by PPO.load alone, once


def test_trusted_zip_with_a_custom_activation_loads_with_its_one_algorithm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import stable_baselines3 as sb3
    import torch.nn as nn

    from advtest.train.common import dummy_env

    model = sb3.A2C("MlpPolicy", dummy_env(victim_observation_space(), action_space()),
                    policy_kwargs={"net_arch": [8], "activation_fn": nn.SiLU}, device="cpu")
    model.save(str(tmp_path / "silu.zip"))
    monkeypatch.delenv(policies.TRUST_ENV, raising=False)
    with pytest.raises(PolicyError, match=r"activation_fn .*SiLU.* is not a stock one.*"
                                          r"--trust-policy"):
        load_policy(str(tmp_path / "silu.zip"), victim_observation_space(), action_space())
    calls: list[str] = []
    for name in ("PPO", "A2C", "SAC", "TD3"):
        original = getattr(sb3, name).load
        monkeypatch.setattr(getattr(sb3, name), "load",
                            lambda *a, _n=name, _o=original, **k: calls.append(_n) or _o(*a, **k))
    monkeypatch.setenv(policies.TRUST_ENV, "1")
    loaded = load_policy(str(tmp_path / "silu.zip"), victim_observation_space(), action_space())
    assert calls == ["A2C"]
    obs = np.zeros((3, 120), np.float32)
    np.testing.assert_allclose(loaded.predictor.predict(obs, deterministic=True)[0],
                               model.predict(obs, deterministic=True)[0], atol=1e-6)


@pytest.mark.parametrize("algorithm", ["PPO", "A2C", "SAC", "TD3"])
def test_weights_only_load_matches_sb3_for_each_algorithm(algorithm: str, tmp_path: Path) -> None:
    import stable_baselines3 as sb3

    from advtest.train.common import dummy_env

    kwargs = {"buffer_size": 10} if algorithm in ("SAC", "TD3") else {}
    model = getattr(sb3, algorithm)("MlpPolicy", dummy_env(victim_observation_space(),
                                                           action_space()),
                                    policy_kwargs={"net_arch": [16, 8]}, device="cpu", seed=1,
                                    **kwargs)
    model.save(str(tmp_path / "p.zip"))
    zip_meta = policies.zip_metadata(zipfile.ZipFile(tmp_path / "p.zip"), "p")
    assert policies.algorithm_of(zip_meta) == (algorithm, True)
    loaded = load_policy(str(tmp_path / "p.zip"), victim_observation_space(), action_space())
    assert isinstance(loaded.predictor, policies.MlpActor)
    obs = np.random.default_rng(2).uniform(-3, 3, (17, 120)).astype(np.float32)
    np.testing.assert_allclose(loaded.predictor.predict(obs)[0],
                               model.predict(obs, deterministic=True)[0], atol=1e-5)


def test_a_fifo_as_victim_is_refused_without_blocking(tmp_path: Path) -> None:
    """F3: a FIFO named like a policy is not opened for a blocking read."""
    fifo = tmp_path / "victim.zip"
    os.mkfifo(fifo)
    with pytest.raises(PolicyError, match="not a regular file"):
        load_policy(str(fifo), victim_observation_space(), action_space())


# --------------------------------------------------------------------------- identity by content


def _small_other_zip(folder: Path) -> Path:
    return _save_ppo(folder / "other.zip", victim_observation_space(), action_space())


def test_symlink_under_a_shipped_name_is_verified_and_refused(
    shipped: Path, tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    """F1: policies/victim.zip -> another zip: the content is not the manifest's, refused."""
    from advtest.cli import main

    other = _small_other_zip(tmp_path)
    (shipped / "victim.zip").unlink()
    (shipped / "victim.zip").symlink_to(other)
    for spec in ("victim", str(shipped / "victim.zip"),
                 str(shipped / ".." / shipped.name / "victim.zip")):
        with pytest.raises(PolicyError, match="does not match MANIFEST.yaml .*refusing"):
            load_policy(spec, victim_observation_space(), action_space())
    out = tmp_path / "run"
    assert main(["run", "nominal", "--victim", str(shipped / "victim.zip"), "--episodes", "1",
                 "--workers", "1", "--out", str(out), "--no-progress"]) == 1
    assert "does not match MANIFEST.yaml" in capsys.readouterr().err
    assert not out.exists()


def test_symlinked_policies_folder_and_links_into_it_are_verified(shipped: Path,
                                                                  tmp_path: Path) -> None:
    alias = tmp_path / "alias"
    alias.symlink_to(shipped, target_is_directory=True)
    link = tmp_path / "mine.zip"
    link.symlink_to(shipped / "victim.zip")
    for spelling in (alias / "victim.zip", link):
        assert policies.shipped_name(spelling) == "victim.zip"
        assert load_policy(str(spelling), victim_observation_space(),
                           action_space()).sha256 == sha256_of(shipped / "victim.zip")
    with (shipped / "victim.zip").open("ab") as handle:
        handle.write(b"\0")
    for spelling in (alias / "victim.zip", link):
        with pytest.raises(PolicyError, match="does not match MANIFEST.yaml"):
            load_policy(str(spelling), victim_observation_space(), action_space())


def test_copy_of_a_shipped_zip_is_identified_by_content(shipped: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy.zip"
    shutil.copy(shipped / "victim.zip", copy)
    assert policies._entry_by_content(sha256_of(copy))[0] == "victim.zip"
    _write_manifest(shipped, sha256_of(copy), net_arch=[16, 16])  # the manifest's architecture
    with pytest.raises(PolicyError, match="do not fit the manifest's architecture"):
        load_policy(str(copy), victim_observation_space(), action_space())


def test_shipped_adversary_as_victim_names_the_role_and_both_spaces(
    shipped: Path, tmp_path: Path
) -> None:
    adversary = _save_ppo(shipped / "adversary_safe.zip", adversary_observation_space(),
                          action_space())
    from advtest.spaces import ENV_VERSION

    entries = {"victim.zip": {"sha256": sha256_of(shipped / "victim.zip"), "algorithm": "PPO",
                              "net_arch": SMALL_ARCH, "role": "victim",
                              "env_version": ENV_VERSION},
               "adversary_safe.zip": {"sha256": sha256_of(adversary), "algorithm": "PPO",
                                      "net_arch": SMALL_ARCH, "role": "adversary",
                                      "env_version": ENV_VERSION}}
    (shipped / "MANIFEST.yaml").write_text(yaml.safe_dump({"policies": entries}),
                                           encoding="utf-8")
    with pytest.raises(PolicyError) as info:
        load_policy("safe", victim_observation_space(), action_space())
    assert str(info.value) == (
        f"{adversary}: an adversary policy given as the victim: it observes (55,) (acts (4,)), "
        "the victim observes (120,) and acts (4,)")


# --------------------------------------------------------------------------- env versions


def test_shipped_policy_of_another_env_version_is_refused_with_its_command(
    shipped: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import advtest.envs

    monkeypatch.setattr(advtest.envs, "ENV_VERSION", 1, raising=False)
    _write_manifest(shipped, sha256_of(shipped / "victim.zip"), env_version=0,
                    command="advtest train victim --config configs/victim.yaml --out "
                            "policies/victim.zip")
    with pytest.raises(PolicyError) as info:
        load_policy("victim", victim_observation_space(), action_space())
    assert str(info.value) == (
        "victim: trained for env version 0, this advtest runs env version 1: observations or "
        "actions differ; retrain it: advtest train victim --config configs/victim.yaml --out "
        "policies/victim.zip")
    _write_manifest(shipped, sha256_of(shipped / "victim.zip"), env_version=1)
    assert load_policy("victim", victim_observation_space(), action_space()).label == "victim"


def test_env_version_is_read_defensively(monkeypatch: pytest.MonkeyPatch) -> None:
    import advtest.envs

    monkeypatch.delattr(advtest.envs, "ENV_VERSION", raising=False)
    assert policies.current_env_version() == 0
    monkeypatch.setattr(advtest.envs, "ENV_VERSION", 1, raising=False)
    assert policies.current_env_version() == 1


def test_user_zip_with_a_manifest_beside_it_is_version_checked(zips: dict[str, Path],
                                                               tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    folder.mkdir()
    shutil.copy(zips["good"], folder / "p.zip")
    entry = {"sha256": sha256_of(folder / "p.zip"), "env_version": 7,
             "command": "advtest train victim --out mine/p.zip"}
    (folder / "MANIFEST.yaml").write_text(yaml.safe_dump({"policies": {"p.zip": entry}}),
                                          encoding="utf-8")
    with pytest.raises(PolicyError, match=r"env version 7, this advtest runs env version \d+.*"
                                          r"retrain it: advtest train victim --out mine/p.zip"):
        load_policy(str(folder / "p.zip"), victim_observation_space(), action_space())
    entry["sha256"] = "0" * 64  # describes other bytes: not this zip's entry
    (folder / "MANIFEST.yaml").write_text(yaml.safe_dump({"policies": {"p.zip": entry}}),
                                          encoding="utf-8")
    load_policy(str(folder / "p.zip"), victim_observation_space(), action_space())


def test_zip_trained_on_another_action_box_is_refused(tmp_path: Path) -> None:
    """A v0 policy ([0, 1] throttle and brake) cannot silently drive a v1 env, and vice versa."""
    other = gym.spaces.Box(-np.ones(4, np.float32) * 2, np.ones(4, np.float32) * 2)
    path = _save_ppo(tmp_path / "wide.zip", victim_observation_space(), other)
    with pytest.raises(PolicyError, match=r"acts in the box \[-2.0, -2.0, -2.0, -2.0\] .. "
                                          r"\[2.0, 2.0, 2.0, 2.0\], this env's action box is "):
        load_policy(str(path), victim_observation_space(), action_space())
