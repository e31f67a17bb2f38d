"""Loading policies behind one ``predict`` protocol: SB3 zips, ONNX models, Python objects.

Policy sources (``load_policy``'s ``spec``):

- a kind: ``random``, ``scripted``, or a shipped policy (``victim``, ``hardened``, ``zero-sum``,
  ``safe``, ``zero-sum-family``, ``safe-family``, ``safe-scratch``);
- a stable-baselines3 ``.zip`` path;
- an ``.onnx`` path (run with onnxruntime: no pickle anywhere, ``advtest.agents.onnx_policy``);
- ``package.module:attribute``, a factory or an object with ``predict``
  (``advtest.agents.imported``).

SB3 zips are code: SB3's own loader unpickles parts of them. advtest never does so unless asked:

- A zip is identified by its content. A file under a shipped name (``policies/victim.zip`` under
  any spelling, through a symlink or not) must have the sha256 that ``policies/MANIFEST.yaml``
  records for that name, or it is refused; any zip whose sha256 is a manifest entry's is that
  shipped policy.
- Weights are read with ``torch.load(weights_only=True)`` into a freshly built policy of the
  architecture that the manifest entry, else the zip's JSON metadata, names (PPO, A2C, SAC and
  TD3 MLP policies with a flatten extractor). Nothing in the zip is unpickled.
- A zip that needs unpickling (a custom policy class, feature extractor or unknown setting) is
  refused unless the user opts in with ``--trust-policy`` or ``ADVTEST_TRUST_POLICIES=1``; then
  SB3 loads it with the one algorithm its metadata names (never several in turn).
- A policy whose manifest entry (the shipped manifest, or one beside a user zip with the same
  sha256) records an ``env_version`` other than ``advtest.envs.ENV_VERSION`` is refused, with the
  command that retrains it.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import re
import stat
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from advtest.paths import policies_dir

# torch, stable-baselines3 and gymnasium are imported inside the functions that build or load SB3
# policies (and advtest.envs, spec_contract and agents.scripted, which pull in gymnasium): loading
# an .onnx, scripted or imported policy, and `advtest --help`/`validate`, stay free of them.
# agents.imported and agents.onnx_policy import this module: imported on use (a cycle).

MANIFEST = "MANIFEST.yaml"
#: Environment variable that, set to ``1``, allows unpickling path-loaded zips.
TRUST_ENV = "ADVTEST_TRUST_POLICIES"
#: Largest policy file advtest reads (bytes).
MAX_POLICY_BYTES = 1 << 30
_TRUST_HINT = (f"pass --trust-policy (or set {TRUST_ENV}=1) to let stable-baselines3 unpickle "
               "it, which runs code from the file")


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


@dataclass
class LoadedPolicy:
    """A loaded policy and where it came from."""

    predictor: PolicyPredictor
    label: str
    path: Path | None
    sha256: str | None


# --------------------------------------------------------------------------- files


def read_policy_file(path: Path) -> bytes:
    """The bytes of a regular file, opened without blocking (a FIFO or device is refused)."""
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise PolicyError(f"{path}: no such policy file") from None
    except OSError as exc:
        raise PolicyError(f"{path}: cannot open policy file ({exc.strerror})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise PolicyError(f"{path}: not a regular file")
        if info.st_size > MAX_POLICY_BYTES:
            raise PolicyError(f"{path}: {info.st_size} bytes, more than the "
                              f"{MAX_POLICY_BYTES} a policy file may have")
        with os.fdopen(fd, "rb", closefd=True) as handle:
            fd = -1
            return handle.read(MAX_POLICY_BYTES + 1)
    finally:
        if fd >= 0:
            os.close(fd)


def sha256_of(path: Path) -> str:
    """Hex sha256 of a file's bytes."""
    digest = hashlib.sha256()
    with path.open("rb") as handle:
        for chunk in iter(lambda: handle.read(1 << 20), b""):
            digest.update(chunk)
    return digest.hexdigest()


def builtin_sha256(victim: str) -> str:
    """The identity of a victim that is code, not weights (``scripted``): by advtest's version.

    What ``advtest attack`` keys such a victim's cache entries by.
    """
    from advtest import __version__

    return hashlib.sha256(f"builtin:{victim}:{__version__}".encode()).hexdigest()


def victim_identity(victim: str, recorded_sha256: str | None) -> str | None:
    """What an attack's ``victim_sha256`` would be for a run's victim (None if unknown).

    A run records its victim file's sha256; the scripted parker has no file, so it is
    identified as the attack cache identifies it (``builtin_sha256``).
    """
    if recorded_sha256 is None and victim == "scripted":
        return builtin_sha256(victim)
    return recorded_sha256


def read_manifest(folder: Path | None = None) -> dict[str, Any]:
    """The manifest of a policy folder: ``{file name: entry}``; empty if there is none."""
    path = (folder or policies_dir()) / MANIFEST
    if not path.exists():
        return {}
    try:
        # libyaml's safe loader when PyYAML has it (8x faster on the 16 kB manifest, which
        # every policy load and every run worker reads): the same documents, the same data.
        loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=loader) or {}  # noqa: S506
        entries = dict(data.get("policies", {}))
        if not all(isinstance(e, dict) for e in entries.values()):
            raise TypeError("every entry must be a mapping")
        return entries
    except (OSError, UnicodeDecodeError, yaml.YAMLError, AttributeError, TypeError,
            ValueError) as exc:
        raise PolicyError(f"{path}: unreadable manifest ({type(exc).__name__}: "
                          f"{' '.join(str(exc).split())[:200]})") from None


SHIPPED_NAMES = {
    "victim": "victim.zip",
    "zero-sum": "adversary_zero_sum.zip",
    "safe": "adversary_safe.zip",
    "zero-sum-family": "adversary_zero_sum_family.zip",
    "safe-family": "adversary_safe_family.zip",
    "safe-scratch": "adversary_safe_scratch.zip",
    "victim_hardened": "victim_hardened.zip",
    "hardened": "victim_hardened.zip",
    "victim_family": "victim_family.zip",
    "victim_rl": "victim_rl.zip",
}


def shipped_policy_path(kind: str) -> Path:
    """File of a shipped policy kind (a key of ``SHIPPED_NAMES``).

    ``victim_family`` is victim v2 (the lot family), ``victim_rl`` its PPO-trained twin.
    """
    if kind not in SHIPPED_NAMES:
        raise PolicyError(f"unknown shipped policy {kind!r}; known: {', '.join(SHIPPED_NAMES)}")
    return policies_dir() / SHIPPED_NAMES[kind]


def shipped_name(path: Path) -> str | None:
    """The shipped file name ``path`` stands for, if any, under every spelling.

    A path whose folder is the shipped-policies folder (lexically, after resolving ``..``, or
    after resolving symlinks) stands for the shipped file of its own name; a symlink from
    elsewhere into that folder stands for its target's name.
    """
    folder = policies_dir()
    folders = {Path(os.path.abspath(folder)), folder.resolve()}
    lexical = Path(os.path.abspath(path))
    if lexical.parent in folders or lexical.parent.resolve() in folders:
        return lexical.name
    resolved = path.resolve()
    if resolved.parent in folders:
        return resolved.name
    return None


def verify_shipped(path: Path, data: bytes | None = None) -> dict[str, Any] | None:
    """If ``path`` is under a shipped name, its manifest entry once its sha256 matches; else None.

    Raises:
        PolicyError: The name has no manifest entry, or the content's sha256 is not the entry's.
    """
    name = shipped_name(path)
    if name is None:
        return None
    entry = read_manifest().get(name)
    if entry is None:
        raise PolicyError(f"{path}: shipped policy {name} has no entry in {MANIFEST}")
    actual = hashlib.sha256(read_policy_file(path) if data is None else data).hexdigest()
    if actual != entry.get("sha256"):
        raise PolicyError(
            f"{path}: sha256 {actual[:12]}... does not match {MANIFEST} "
            f"({str(entry.get('sha256'))[:12]}...) for {name}: refusing to load a modified "
            "or substituted policy")
    return entry


def _entry_by_content(sha: str) -> tuple[str, dict[str, Any]] | None:
    for name, entry in read_manifest().items():
        if entry.get("sha256") == sha:
            return name, entry
    return None


def _side_entry(path: Path, sha: str) -> dict[str, Any] | None:
    """The entry of a manifest beside a user zip that records this very content, if any."""
    try:
        entry = read_manifest(path.parent).get(path.name)
    except PolicyError:
        return None
    return entry if entry is not None and entry.get("sha256") == sha else None


# --------------------------------------------------------------------------- roles, versions


def current_env_version() -> int:
    """``advtest.envs.ENV_VERSION`` (0 before versioned envs)."""
    import advtest.envs

    return int(getattr(advtest.envs, "ENV_VERSION", 0))


def check_env_version(label: str, entry: dict[str, Any]) -> None:
    """Refuse a policy trained for another env version than this advtest's."""
    trained = entry.get("env_version", 0)
    current = current_env_version()
    if trained != current:
        command = entry.get("command") or "advtest train ... (see README)"
        raise PolicyError(
            f"{label}: trained for env version {trained}, this advtest runs env version "
            f"{current}: observations or actions differ; retrain it: {' '.join(command.split())}")


def role_of_shape(shape: tuple[int, ...] | None) -> str | None:
    """``victim`` or ``adversary`` if ``shape`` is that role's observation shape."""
    from advtest.spec_contract import ROLES, observation_shape

    for role in ROLES:
        if tuple(shape or ()) == observation_shape(role):
            return role
    return None


def _describe(role: str | None, shape: Any) -> str:
    return f"the {role} observes {tuple(shape)}" if role else f"this env observes {tuple(shape)}"


def check_spaces(label: str, policy_obs: Any, policy_act: Any, observation_space: Any,
                 action_space: Any, *, policy_role: str | None = None) -> None:
    """Refuse a policy whose observation or action shape is not the env's, naming the roles."""
    env_role = role_of_shape(observation_space.shape)
    obs_shape = tuple(policy_obs) if policy_obs is not None else None
    act_shape = tuple(policy_act) if policy_act is not None else None
    own_role = policy_role or role_of_shape(obs_shape)
    if obs_shape != tuple(observation_space.shape) or (
            policy_role and env_role and policy_role != env_role):
        what = f"an {own_role} policy" if own_role == "adversary" else (
            f"a {own_role} policy" if own_role else "a policy for another env")
        given = f" given as the {env_role}" if env_role else ""
        raise PolicyError(
            f"{label}: {what}{given}: it observes {obs_shape} (acts {act_shape}), "
            f"{_describe(env_role, observation_space.shape)} and acts "
            f"{tuple(action_space.shape)}")
    if act_shape != tuple(action_space.shape):
        raise PolicyError(
            f"{label}: acts with shape {act_shape}, {'the ' + env_role if env_role else 'this env'}"
            f" needs {tuple(action_space.shape)} (observes {obs_shape})")


def check_action_box(label: str, policy_space: Any, action_space: Any) -> None:
    """Refuse a policy trained on another action box (e.g. for another env version)."""
    low, high = getattr(policy_space, "low", None), getattr(policy_space, "high", None)
    if low is None or high is None or not hasattr(action_space, "low"):
        return
    if not (np.allclose(low, action_space.low) and np.allclose(high, action_space.high)):
        raise PolicyError(
            f"{label}: acts in the box {np.asarray(low).tolist()} .. "
            f"{np.asarray(high).tolist()}, this env's action box is "
            f"{action_space.low.tolist()} .. {action_space.high.tolist()} (trained for "
            f"another env version? this advtest runs env version {current_env_version()}; see "
            "`advtest spec victim`)")


# --------------------------------------------------------------------------- numpy actors

_NP_ACTIVATIONS = {
    "Tanh": np.tanh,
    "ReLU": lambda x: np.maximum(x, 0.0),
    "ELU": lambda x: np.where(x > 0, x, np.expm1(np.minimum(x, 0.0))),
    "LeakyReLU": lambda x: np.where(x > 0, x, 0.01 * x),
    "Sigmoid": lambda x: 1.0 / (1.0 + np.exp(-x)),
    "Identity": lambda x: x,
}


class MlpActor:
    """A deterministic MLP actor in numpy float32: SB3's deterministic action, ~100x faster.

    Args:
        layers: ``(weight (in, out), bias (out,), activation name)`` per linear layer.
        head: ``clip``: clip the output to the box (PPO/A2C: the Gaussian mean); ``unscale``:
            map an output in [-1, 1] linearly onto the box (SAC/TD3's squashed actions).
        low: Action box lower bounds.
        high: Action box upper bounds.
    """

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray, str]], head: str,
                 low: np.ndarray, high: np.ndarray) -> None:
        if head not in ("clip", "unscale"):
            raise ValueError(f"head must be 'clip' or 'unscale', got {head!r}")
        self.layers = layers
        self.head = head
        self.low = np.asarray(low, np.float32)
        self.high = np.asarray(high, np.float32)
        self._fns = [_NP_ACTIVATIONS[name] for _, _, name in layers]

    @property
    def observation_size(self) -> int:
        """Input width."""
        return int(self.layers[0][0].shape[0])

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The deterministic action for one observation or a batch."""
        x = np.asarray(observation, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        for (weight, bias, _), fn in zip(self.layers, self._fns, strict=True):
            x = fn(x @ weight + bias).astype(np.float32, copy=False)
        if self.head == "clip":
            x = np.clip(x, self.low, self.high)
        else:
            x = self.low + 0.5 * (x + 1.0) * (self.high - self.low)
        return (x[0] if single else x), None


def mlp_actor_from_sb3(model: Any, *, allow_sde: bool = False) -> MlpActor | None:
    """The numpy actor of an SB3 MLP model (PPO/A2C, SAC, TD3), or None if it is not one.

    ``allow_sde`` accepts an on-policy model trained with gSDE: gSDE only shapes exploration,
    so the deterministic action is still the clipped mean (the trainer's co-policy uses this;
    loading and export keep refusing it).
    """
    import torch.nn as nn
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import FlattenExtractor

    policy = getattr(model, "policy", None)
    space = getattr(model, "action_space", None)
    if policy is None or space is None or not hasattr(space, "low"):
        return None

    def walk(modules: list[Any]) -> list[tuple[np.ndarray, np.ndarray, str]] | None:
        layers: list[tuple[np.ndarray, np.ndarray, str]] = []
        pending: tuple[np.ndarray, np.ndarray] | None = None
        for module in modules:
            if isinstance(module, nn.Linear):
                if pending is not None:
                    layers.append((*pending, "Identity"))
                pending = (module.weight.detach().numpy().T.astype(np.float32).copy(),
                           module.bias.detach().numpy().astype(np.float32).copy())
            elif type(module).__name__ in _NP_ACTIVATIONS and pending is not None:
                if type(module).__name__ == "LeakyReLU" and module.negative_slope != 0.01:
                    return None
                if type(module).__name__ == "ELU" and module.alpha != 1.0:
                    return None
                layers.append((*pending, type(module).__name__))
                pending = None
            else:
                return None
        if pending is not None:
            layers.append((*pending, "Identity"))
        return layers or None

    if isinstance(policy, ActorCriticPolicy):
        if not isinstance(policy.pi_features_extractor, FlattenExtractor):
            return None
        if getattr(policy, "squash_output", False) or (
                getattr(policy, "use_sde", False) and not allow_sde):
            return None
        layers = walk(list(policy.mlp_extractor.policy_net) + [policy.action_net])
        head = "clip"
    else:
        actor = getattr(policy, "actor", None)
        if actor is None or not isinstance(getattr(actor, "features_extractor", None),
                                           FlattenExtractor):
            return None
        if hasattr(actor, "latent_pi"):  # SAC: tanh(mu(latent)) then unscale
            if getattr(actor, "use_sde", False):
                return None
            layers = walk(list(actor.latent_pi) + [actor.mu])
            if layers is not None and layers[-1][2] == "Identity":
                layers[-1] = (layers[-1][0], layers[-1][1], "Tanh")
            else:
                layers = None
        elif isinstance(getattr(actor, "mu", None), nn.Sequential):  # TD3: mu ends in Tanh
            layers = walk(list(actor.mu))
            if layers is not None and layers[-1][2] != "Tanh":
                layers = None
        else:
            return None
        head = "unscale"
    if layers is None:
        return None
    return MlpActor(layers, head, space.low, space.high)


# --------------------------------------------------------------------------- SB3 zips


class _NeedsUnpickling(Exception):
    """Weights-only loading does not suffice for this zip (the message says why)."""


_ALGORITHMS = {
    ("stable_baselines3.common.policies", "ActorCriticPolicy"): "PPO/A2C",
    ("stable_baselines3.sac.policies", "SACPolicy"): "SAC",
    ("stable_baselines3.td3.policies", "TD3Policy"): "TD3",
}
_MODULE_ALGORITHMS = {
    "stable_baselines3.common.policies": "PPO/A2C",
    "stable_baselines3.sac.policies": "SAC",
    "stable_baselines3.td3.policies": "TD3",
    "stable_baselines3.dqn.policies": "DQN",
}
_CLASS_RE = re.compile(r"^<class '([\w.]+)'>$")
_TORCH_ACTIVATION_RE = re.compile(r"^<class 'torch\.nn\.modules\.activation\.(\w+)'>$")
_FLATTEN = "stable_baselines3.common.torch_layers.FlattenExtractor"
#: policy_kwargs keys a weights-only rebuild understands (others need the policy's own code).
_PLAIN_KWARGS = {"net_arch", "log_std_init", "ortho_init", "share_features_extractor",
                 "normalize_images", "n_critics", "clip_mean", "full_std", "use_expln",
                 "squash_output", "use_sde"}
_IGNORED_KWARGS = {"optimizer_class", "optimizer_kwargs"}  # training only


def _zip_members(data: bytes, label: str) -> zipfile.ZipFile:
    if not zipfile.is_zipfile(io.BytesIO(data)):
        raise PolicyError(f"{label}: not a zip file (truncated or corrupt?)")
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        if sum(i.file_size for i in archive.infolist()) > 4 * MAX_POLICY_BYTES:
            raise PolicyError(f"{label}: zip members unpack to more than "
                              f"{4 * MAX_POLICY_BYTES} bytes")
        bad = archive.testzip()
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        raise PolicyError(f"{label}: corrupt zip ({' '.join(str(exc).split())[:200]})") from None
    if bad is not None:
        raise PolicyError(f"{label}: corrupt zip member {bad}")
    if "policy.pth" not in archive.namelist():
        raise PolicyError(f"{label}: not a stable-baselines3 policy (no policy.pth)")
    return archive


def zip_metadata(archive: zipfile.ZipFile, label: str) -> dict[str, Any]:
    """The zip's ``data`` entry parsed as JSON (never its pickled fields)."""
    if "data" not in archive.namelist():
        raise PolicyError(f"{label}: not a stable-baselines3 policy (no data entry)")
    try:
        meta = json.loads(archive.read("data").decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise PolicyError(f"{label}: its data entry is not stable-baselines3 JSON metadata "
                          f"({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise PolicyError(f"{label}: its data entry is not stable-baselines3 JSON metadata")
    return meta


def algorithm_of(meta: dict[str, Any]) -> tuple[str | None, bool]:
    """The SB3 algorithm the metadata names and whether its policy class is a stock one."""
    policy_class = meta.get("policy_class")
    if not isinstance(policy_class, dict):
        return None, False
    module = str(policy_class.get("__module__"))
    name = None
    for value in policy_class.values():
        match = re.match(r"^<function (\w+)\.__init__ at ", str(value))
        if match:
            name = match.group(1)
            break
    family = _ALGORITHMS.get((module, name))
    stock = family is not None
    family = family or _MODULE_ALGORITHMS.get(module)
    if family == "PPO/A2C":
        family = "PPO" if "clip_range" in meta else "A2C"
    return family, stock


def _box_from_meta(meta: dict[str, Any], key: str, *, need_bounds: bool) -> Any:
    import gymnasium as gym

    space = meta.get(key)
    if not isinstance(space, dict) or space.get(":type:") != "<class 'gymnasium.spaces.box.Box'>":
        kind = space.get(":type:") if isinstance(space, dict) else type(space).__name__
        raise _NeedsUnpickling(f"its {key} is not a gymnasium Box ({kind})")
    shape = space.get("_shape")
    if not isinstance(shape, list) or not 0 < len(shape) <= 8 or not all(
            isinstance(n, int) and not isinstance(n, bool) and 0 < n <= 1 << 20 for n in shape):
        raise _NeedsUnpickling(f"its {key} has no readable shape")
    size = int(np.prod(shape, dtype=np.int64))
    if size > 1 << 20:
        raise _NeedsUnpickling(f"its {key} has {size} elements")

    def bound(name: str, fill: float) -> np.ndarray | None:
        text = space.get(name) if space.get(name) is not None else space.get(f"{name}_repr")
        try:
            values = [float(v) for v in str(text).replace("[", " ").replace("]", " ").split()]
        except ValueError:
            return None
        if len(values) == 1:
            values = values * size
        if len(values) != size:
            return None
        return np.array(values, np.float32).reshape(shape)

    low, high = bound("low", -np.inf), bound("high", np.inf)
    if low is None or high is None:
        if need_bounds:
            raise _NeedsUnpickling(f"its {key} bounds are not readable")
        low, high = np.full(shape, -np.inf, np.float32), np.full(shape, np.inf, np.float32)
    try:
        return gym.spaces.Box(low, high, dtype=np.float32)
    except (ValueError, TypeError) as exc:
        raise _NeedsUnpickling(f"its {key} is not a valid box "
                               f"({' '.join(str(exc).split())[:120]})") from None


def _policy_kwargs(meta: dict[str, Any], entry: dict[str, Any] | None) -> dict[str, Any]:
    import torch.nn as nn

    raw = meta.get("policy_kwargs") or {}
    if not isinstance(raw, dict):
        raise _NeedsUnpickling("its policy_kwargs are not readable")
    kwargs: dict[str, Any] = {}
    for key, value in raw.items():
        if key in (":type:", ":serialized:") or key in _IGNORED_KWARGS:
            continue
        if key in _PLAIN_KWARGS:
            kwargs[key] = value
        elif key == "activation_fn":
            match = _TORCH_ACTIVATION_RE.match(str(value))
            if not match or match.group(1) not in _NP_ACTIVATIONS:
                raise _NeedsUnpickling(f"its activation_fn {value!r} is not a stock one")
            kwargs[key] = getattr(nn, match.group(1))
        elif key == "features_extractor_class":
            if _CLASS_RE.match(str(value)) is None or _FLATTEN not in str(value):
                raise _NeedsUnpickling(f"its features_extractor_class is {value!r}")
        elif key == "features_extractor_kwargs":
            if value:
                raise _NeedsUnpickling("it has features_extractor_kwargs")
        else:
            raise _NeedsUnpickling(f"its policy_kwargs set {key!r}")
    if kwargs.get("use_sde") or meta.get("use_sde"):
        raise _NeedsUnpickling("it uses generalized state-dependent exploration (use_sde)")
    if kwargs.get("squash_output"):
        raise _NeedsUnpickling("it squashes outputs")
    kwargs.pop("use_sde", None)
    kwargs.pop("squash_output", None)
    if entry is not None and entry.get("net_arch") is not None:
        arch = list(entry["net_arch"])
        kwargs["net_arch"] = dict(pi=arch, vf=arch) if "clip_range" in meta or \
            "vf_coef" in meta else arch
    return kwargs


def _rebuild(meta: dict[str, Any], state: dict[str, Any], entry: dict[str, Any] | None,
             label: str) -> Any:
    """An SB3 model of the architecture the manifest entry / metadata names, with ``state``."""
    import stable_baselines3 as sb3

    from advtest.envs.spaces_only import dummy_env

    algorithm, stock = algorithm_of(meta)
    if entry is not None and entry.get("algorithm"):
        # The shipped manifest names the algorithm; the class must still be a stock one.
        stock = stock or "policy_class" not in meta
        algorithm = str(entry["algorithm"])
    if algorithm not in ("PPO", "A2C", "SAC", "TD3") or not stock:
        raise _NeedsUnpickling(f"its policy class is not a stock PPO, A2C, SAC or TD3 MLP "
                               f"policy ({algorithm or 'unknown'})")
    obs_space = _box_from_meta(meta, "observation_space", need_bounds=False)
    act_space = _box_from_meta(meta, "action_space", need_bounds=True)
    kwargs = _policy_kwargs(meta, entry)
    try:
        model = getattr(sb3, algorithm)("MlpPolicy", dummy_env(obs_space, act_space),
                                        policy_kwargs=kwargs, device="cpu",
                                        **({"buffer_size": 1} if algorithm in ("SAC", "TD3")
                                           else {}))
    except Exception as exc:  # noqa: BLE001 - any settings SB3 cannot build from
        raise _NeedsUnpickling(f"its settings do not rebuild a {algorithm} MLP policy "
                               f"({' '.join(str(exc).split())[:160]})") from None
    try:
        model.policy.load_state_dict(state)
    except (RuntimeError, TypeError, AttributeError, KeyError) as exc:
        source = "the manifest's" if entry is not None and entry.get("net_arch") else \
            "its metadata's"
        detail = " ".join(str(exc).split())[:300]
        raise PolicyError(f"{label}: weights do not fit {source} architecture ({algorithm} "
                          f"{kwargs.get('net_arch')}): {detail}") from None
    return model


def _read_state(archive: zipfile.ZipFile, label: str) -> dict[str, Any]:
    import torch

    try:
        state = torch.load(io.BytesIO(archive.read("policy.pth")), map_location="cpu",
                           weights_only=True)
    except Exception as exc:  # noqa: BLE001 - weights_only refusing a pickle, torn data, ...
        raise PolicyError(f"{label}: policy.pth is not a plain tensor file: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None
    if not isinstance(state, dict):
        raise PolicyError(f"{label}: policy.pth is not a state dict")
    return state


def load_sb3_bytes(data: bytes, label: str, *, entry: dict[str, Any] | None = None,
                   trust: bool = False) -> Any:
    """An SB3 model from a zip's bytes: weights only when that suffices, else only if trusted.

    Args:
        data: The zip's bytes (read once: what was hashed is what is loaded).
        label: Name for messages.
        entry: Its manifest entry, if the shipped manifest vouches for it.
        trust: Whether the user allowed SB3's unpickling loader for this zip.

    Raises:
        PolicyError: Corrupt, not SB3, weights that do not fit, or untrusted code needed.
    """
    archive = _zip_members(data, label)
    meta = zip_metadata(archive, label)
    try:
        return _rebuild(meta, _read_state(archive, label), entry, label)
    except _NeedsUnpickling as reason:
        if entry is not None or not trust:
            raise PolicyError(f"{label}: cannot be loaded from its weights alone ({reason}); "
                              + ("its manifest entry does not describe it" if entry is not None
                                 else _TRUST_HINT)) from None
    algorithm, _ = algorithm_of(meta)
    if algorithm is None:
        raise PolicyError(f"{label}: its metadata names no stable-baselines3 algorithm "
                          "(policy class from another package): load it in Python and pass "
                          "--victim package.module:factory")
    import stable_baselines3 as sb3

    try:
        return getattr(sb3, algorithm).load(io.BytesIO(data), device="cpu")
    except Exception as exc:  # noqa: BLE001 - one algorithm, the one its metadata names
        raise PolicyError(f"{label}: cannot be loaded by stable-baselines3 {algorithm}: "
                          f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}") from None


def load_sb3(path: Path, observation_space: Any, action_space: Any, *,
             trusted_entry: dict[str, Any] | None = None, trust: bool = False) -> Any:
    """Load an SB3 zip from a path and check that it acts in the given spaces."""
    model = load_sb3_bytes(read_policy_file(path), str(path), entry=trusted_entry, trust=trust)
    check_spaces(str(path), getattr(model.observation_space, "shape", None),
                 getattr(model.action_space, "shape", None), observation_space, action_space,
                 policy_role=(trusted_entry or {}).get("role"))
    return model


# --------------------------------------------------------------------------- entry point

_IMPORT_RE = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(\.[A-Za-z_]\w*)*$")


def trust_requested(trust: bool | None = None) -> bool:
    """Whether unpickling path-loaded zips is allowed: ``trust`` or ``ADVTEST_TRUST_POLICIES=1``."""
    return bool(trust) or os.environ.get(TRUST_ENV, "").strip() == "1"


def is_import_spec(text: str) -> bool:
    """Whether ``text`` reads as ``package.module:attribute``."""
    return bool(_IMPORT_RE.match(text))


def load_policy(spec: str | Path, observation_space: Any, action_space: Any, *,
                seed: int = 0, trust: bool | None = None) -> LoadedPolicy:
    """A policy by kind, zip path, ONNX path or ``module:attribute``, checked against the spaces.

    Args:
        spec: ``random``, ``scripted``, a shipped kind, a ``.zip`` or ``.onnx`` path, or
            ``package.module:attribute``.
        observation_space: The env's observation space for this role.
        action_space: The env's action space.
        seed: Seed of the random agent.
        trust: Allow SB3's unpickling loader for path-loaded zips that need it (default: the
            ``ADVTEST_TRUST_POLICIES`` environment variable).

    Raises:
        PolicyError: One line naming the policy and the problem, before any episode runs.
    """
    from advtest.agents.scripted import RandomAgent, ScriptedExitAgent, ScriptedParker

    text = str(spec)
    if text == "random":
        return LoadedPolicy(RandomAgent(seed), "random", None, None)
    if text == "scripted-exit":
        return LoadedPolicy(ScriptedExitAgent(seed), "scripted-exit", None, None)
    if text == "scripted":
        return LoadedPolicy(ScriptedParker(), "scripted", None, None)
    if is_import_spec(text) and not Path(text).exists():
        from advtest.agents.imported import load_imported

        return load_imported(text, observation_space, action_space)
    if text.endswith(".onnx"):
        from advtest.agents.onnx_policy import load_onnx

        return load_onnx(Path(text), observation_space, action_space)
    path = Path(text)
    if not text.endswith(".zip"):
        path = shipped_policy_path(text)
        if not path.exists():
            raise PolicyError(
                f"shipped policy {text!r} is missing: {path} (train it with `advtest train`, "
                "see README)")
    data = read_policy_file(path)
    sha = hashlib.sha256(data).hexdigest()
    entry = verify_shipped(path, data)
    if entry is None:
        found = _entry_by_content(sha)
        entry = found[1] if found else None
    if entry is not None:
        check_env_version(text, entry)
    else:
        side = _side_entry(path, sha)
        if side is not None and "env_version" in side:  # older training manifests lack it
            check_env_version(text, side)
    model = load_sb3_bytes(data, str(path), entry=entry, trust=trust_requested(trust))
    check_spaces(str(path), getattr(model.observation_space, "shape", None),
                 getattr(model.action_space, "shape", None), observation_space, action_space,
                 policy_role=(entry or {}).get("role"))
    check_action_box(str(path), model.action_space, action_space)
    # The numpy forward pass gives SB3's deterministic action ~100x faster per call.
    predictor = mlp_actor_from_sb3(model) or model
    return LoadedPolicy(predictor, text, path, sha)
