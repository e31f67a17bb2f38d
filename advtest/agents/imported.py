"""Python policies by import path: ``--victim package.module:make_policy``.

The attribute is either an object with ``predict`` (used as is) or a callable that returns one
(a factory or a class), called with the keyword arguments ``observation_space`` and
``action_space`` that its signature accepts. The object may declare ``observation_space`` /
``action_space`` (anything with a ``shape``); they must match the env's. Before any episode
runs, ``predict`` is called once on a batch of two observations (zeros clipped into the box) and
must return actions of shape ``(2, 4)``. The module is imported with the current folder on
``sys.path`` if it is not importable otherwise.
"""

from __future__ import annotations

import hashlib
import importlib
import inspect
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from advtest.agents.policies import LoadedPolicy, PolicyError, check_spaces, role_of_shape

# advtest.envs.state_obs (gymnasium, pydantic) only for policies that read the state observation.


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"


def _import(module_name: str, spec: str) -> Any:
    def attempt() -> Any:
        return importlib.import_module(module_name)

    try:
        return attempt()
    except ModuleNotFoundError as exc:
        missing = exc.name or module_name
        if not module_name.startswith(missing) or os.getcwd() in sys.path:
            raise PolicyError(f"{spec}: cannot import module {module_name!r} ({_one_line(exc)})"
                              ) from None
    except Exception as exc:  # noqa: BLE001 - any error in the user's module is one line
        raise PolicyError(f"{spec}: importing {module_name!r} raised {_one_line(exc)}") from None
    sys.path.insert(0, os.getcwd())  # as ``python -m`` would: the current folder
    try:
        return attempt()
    except ModuleNotFoundError as exc:
        raise PolicyError(f"{spec}: cannot import module {module_name!r} ({_one_line(exc)}); "
                          "is it on PYTHONPATH or in the current folder?") from None
    except Exception as exc:  # noqa: BLE001
        raise PolicyError(f"{spec}: importing {module_name!r} raised {_one_line(exc)}") from None


def resolve_object(spec: str, observation_space: Any, action_space: Any) -> Any:
    """The predictor ``spec`` (``module:attribute``) names, built if it is a factory."""
    module_name, _, attribute = spec.partition(":")
    target: Any = _import(module_name, spec)
    for part in attribute.split("."):
        if not hasattr(target, part):
            raise PolicyError(f"{spec}: module {module_name!r} has no attribute {attribute!r}")
        target = getattr(target, part)
    if callable(getattr(target, "predict", None)) and not inspect.isclass(target):
        return target
    if not callable(target):
        raise PolicyError(f"{spec}: {type(target).__name__} object is neither a policy (no "
                          "predict method) nor a factory")
    try:
        params = inspect.signature(target).parameters
    except (TypeError, ValueError):
        params = {}
    accepts_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    kwargs = {name: value for name, value in (("observation_space", observation_space),
                                               ("action_space", action_space))
              if accepts_any or name in params}
    try:
        built = target(**kwargs)
    except Exception as exc:  # noqa: BLE001 - the user's factory failing is one line
        raise PolicyError(f"{spec}: calling {attribute}() raised {_one_line(exc)}") from None
    if not callable(getattr(built, "predict", None)):
        raise PolicyError(f"{spec}: {attribute}() returned a {type(built).__name__}, which has "
                          "no predict method")
    return built


def probe(label: str, predictor: Any, observation_space: Any, action_space: Any) -> None:
    """Call ``predict`` once on two observations; refuse a failing or wrongly shaped answer."""
    obs = np.clip(np.zeros((2, *observation_space.shape), np.float32), observation_space.low,
                  observation_space.high).astype(np.float32)
    role = role_of_shape(observation_space.shape) or "policy"
    try:
        answer = predictor.predict(obs, deterministic=True)
    except Exception as exc:  # noqa: BLE001
        raise PolicyError(f"{label}: predict on a batch of 2 {role} observations "
                          f"{obs.shape} raised {_one_line(exc)}") from None
    actions = answer[0] if isinstance(answer, tuple) else answer
    try:
        shape = np.asarray(actions, dtype=np.float32).shape
    except (TypeError, ValueError):
        raise PolicyError(f"{label}: predict returned {type(actions).__name__}, not an array "
                          "of actions") from None
    want = (2, *action_space.shape)
    if shape != want:
        raise PolicyError(f"{label}: predict on a batch {obs.shape} of {role} observations "
                          f"returned actions of shape {shape}, expected {want}")


def _source_sha256(obj: Any) -> str | None:
    module = inspect.getmodule(type(obj)) if not inspect.ismodule(obj) else obj
    path = getattr(module, "__file__", None)
    if not path or not Path(path).is_file():
        return None
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_imported(spec: str, observation_space: Any, action_space: Any) -> LoadedPolicy:
    """A Python policy by ``module:attribute``, checked against the spaces before use."""
    predictor = resolve_object(spec, observation_space, action_space)
    if getattr(predictor, "observation_mode", "sensor") == "state":
        # Raw-state mode: the policy reads advtest.envs.state_obs frames, not the sensor.
        from advtest.envs.state_obs import state_observation_space

        observation_space = state_observation_space()
    declared_obs = getattr(getattr(predictor, "observation_space", None), "shape", None)
    declared_act = getattr(getattr(predictor, "action_space", None), "shape", None)
    if declared_obs is not None or declared_act is not None:
        check_spaces(spec, declared_obs if declared_obs is not None else observation_space.shape,
                     declared_act if declared_act is not None else action_space.shape,
                     observation_space, action_space)
    probe(spec, predictor, observation_space, action_space)
    module_name = spec.partition(":")[0]
    module = sys.modules.get(module_name)
    sha = _source_sha256(module or predictor)
    # A policy whose behaviour lives in data (weights it loaded) declares that data's sha256 as
    # ``content_sha256``; the identity is then both, so records, reports and the attack cache
    # tell two weight files run by the same code apart.
    content = getattr(predictor, "content_sha256", None)
    if isinstance(content, str) and content:
        sha = hashlib.sha256(f"{sha}:{content}".encode()).hexdigest()
    return LoadedPolicy(predictor, spec, None, sha)
