"""Loading policies: shipped SB3 zips verified against MANIFEST.yaml, user zips, agents by kind.

SB3 zips are code: ``load`` unpickles parts of them. A shipped policy is therefore checked
against the sha256 in ``policies/MANIFEST.yaml`` before anything in it is read, and its weights
are loaded with ``torch.load(weights_only=True)`` into a freshly built policy of the architecture
the manifest names (no unpickling of the zip's ``data`` entry). A user-supplied zip is loaded with
SB3's own loader, after a warning: only load zips you trust.
"""

from __future__ import annotations

import hashlib
import io
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from advtest.paths import policies_dir

MANIFEST = "MANIFEST.yaml"


class PolicyError(Exception):
    """A policy cannot be used: missing, corrupt, tampered with, or for other spaces."""


class PolicyPredictor(Protocol):
    """Anything with SB3's ``predict`` signature: SB3 models, scripted and random agents."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, Any]:
        """Actions for an observation or a batch of them."""
        ...


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def read_manifest(folder: Path | None = None) -> dict[str, Any]:
    """The manifest of a policy folder: ``{file name: entry}``; empty if there is none."""
    path = (folder or policies_dir()) / MANIFEST
    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
        return dict(data.get("policies", {}))
    except (OSError, UnicodeDecodeError, yaml.YAMLError, AttributeError, TypeError,
            ValueError) as exc:
        raise PolicyError(f"{path}: unreadable manifest ({type(exc).__name__}: "
                          f"{' '.join(str(exc).split())[:200]})") from None


@dataclass
class LoadedPolicy:
    """A loaded policy and where it came from."""

    predictor: PolicyPredictor
    label: str
    path: Path | None
    sha256: str | None


def shipped_policy_path(kind: str) -> Path:
    """File of a shipped policy kind: ``victim``, ``zero-sum``, ``safe``, ``victim_hardened``."""
    names = {
        "victim": "victim.zip",
        "zero-sum": "adversary_zero_sum.zip",
        "safe": "adversary_safe.zip",
        "safe-scratch": "adversary_safe_scratch.zip",
        "victim_hardened": "victim_hardened.zip",
        "hardened": "victim_hardened.zip",
    }
    if kind not in names:
        raise PolicyError(f"unknown shipped policy {kind!r}; known: {', '.join(names)}")
    return policies_dir() / names[kind]


def _check_zip(path: Path) -> None:
    if not path.exists():
        raise PolicyError(f"{path}: no such policy file")
    if not zipfile.is_zipfile(path):
        raise PolicyError(f"{path}: not a zip file (truncated or corrupt?)")
    try:
        with zipfile.ZipFile(path) as archive:
            bad = archive.testzip()
            names = set(archive.namelist())
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise PolicyError(f"{path}: corrupt zip ({exc})") from None
    if bad is not None:
        raise PolicyError(f"{path}: corrupt zip member {bad}")
    if "policy.pth" not in names:
        raise PolicyError(f"{path}: not a stable-baselines3 policy (no policy.pth)")


def _load_weights_only(path: Path, entry: dict[str, Any], observation_space: Any,
                       action_space: Any) -> Any:
    """Build the manifest's architecture and load only its tensors from the zip."""
    import torch
    from stable_baselines3 import PPO

    from advtest.train.common import dummy_env

    net_arch = entry.get("net_arch", [256, 256])
    model = PPO(
        "MlpPolicy",
        dummy_env(observation_space, action_space),
        policy_kwargs={"net_arch": dict(pi=list(net_arch), vf=list(net_arch)),
                       "log_std_init": -1.0},
        device="cpu",
    )
    try:
        with zipfile.ZipFile(path) as archive:
            state = torch.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu",
                               weights_only=True)
    except Exception as exc:  # noqa: BLE001 - weights_only refusing a pickle, torn data, ...
        raise PolicyError(f"{path}: policy.pth is not a plain tensor file: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
    try:
        model.policy.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError) as exc:
        detail = " ".join(str(exc).split())[:300]
        raise PolicyError(f"{path}: weights do not fit the manifest's architecture: {detail}"
                          ) from None
    return model


def load_sb3(path: Path, observation_space: Any, action_space: Any, *,
             trusted_entry: dict[str, Any] | None = None) -> Any:
    """Load an SB3 zip and check it acts in the given spaces."""
    _check_zip(path)
    if trusted_entry is not None and trusted_entry.get("algorithm", "PPO") == "PPO":
        model = _load_weights_only(path, trusted_entry, observation_space, action_space)
    else:
        import stable_baselines3 as sb3

        warnings.warn(
            f"loading {path} with stable-baselines3, which unpickles code: load only zips "
            "you trust", stacklevel=2)
        last: Exception | None = None
        model = None
        for name in ("PPO", "SAC", "TD3", "A2C", "DDPG"):
            try:
                model = getattr(sb3, name).load(str(path), device="cpu")
                break
            except Exception as exc:  # noqa: BLE001 - try the next algorithm, report the last
                last = exc
        if model is None:
            raise PolicyError(f"{path}: cannot be loaded by stable-baselines3: {last}")
    obs_shape = getattr(model.observation_space, "shape", None)
    if obs_shape != observation_space.shape:
        raise PolicyError(
            f"{path}: policy expects observations of shape {obs_shape}, this env gives "
            f"{observation_space.shape} (a policy for another env or role?)")
    act_shape = getattr(model.action_space, "shape", None)
    if act_shape != action_space.shape:
        raise PolicyError(
            f"{path}: policy acts with shape {act_shape}, this env needs {action_space.shape}")
    return model


def verify_shipped(path: Path) -> dict[str, Any] | None:
    """If ``path`` is a shipped policy, check its sha256 against the manifest; its entry."""
    folder = path.resolve().parent
    if folder != policies_dir().resolve():
        return None
    entry = read_manifest(folder).get(path.name)
    if entry is None:
        raise PolicyError(f"{path}: shipped policy has no entry in {MANIFEST}")
    actual = sha256_of(path)
    if actual != entry.get("sha256"):
        raise PolicyError(
            f"{path}: sha256 {actual[:12]}... does not match {MANIFEST} "
            f"({str(entry.get('sha256'))[:12]}...): refusing to load a modified policy")
    return entry


def load_policy(spec: str | Path, observation_space: Any, action_space: Any, *,
                seed: int = 0) -> LoadedPolicy:
    """A policy by kind (``random``, ``scripted``, ``none``, a shipped kind) or zip path."""
    from advtest.agents.scripted import RandomAgent, ScriptedExitAgent, ScriptedParker

    text = str(spec)
    if text == "random":
        return LoadedPolicy(RandomAgent(seed), "random", None, None)
    if text == "scripted-exit":
        return LoadedPolicy(ScriptedExitAgent(seed), "scripted-exit", None, None)
    if text == "scripted":
        return LoadedPolicy(ScriptedParker(), "scripted", None, None)
    path = Path(text)
    if not text.endswith(".zip"):
        path = shipped_policy_path(text)
        if not path.exists():
            raise PolicyError(
                f"shipped policy {text!r} is missing: {path} (train it with `advtest train`, "
                "see README)")
    entry = verify_shipped(path)
    if entry is None and not path.exists():
        raise PolicyError(f"{path}: no such policy file")
    model = load_sb3(path, observation_space, action_space, trusted_entry=entry)
    from advtest.agents.fast import NumpyMlpPolicy

    # The numpy forward pass gives SB3's deterministic action ~100x faster per call.
    predictor = NumpyMlpPolicy.from_sb3(model) or model
    # A shipped policy was hashed by verify_shipped already.
    sha256 = entry["sha256"] if entry is not None else sha256_of(path)
    return LoadedPolicy(predictor, text, path, sha256)
