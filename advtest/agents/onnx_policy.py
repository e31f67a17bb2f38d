"""ONNX policies: run with onnxruntime (nothing is unpickled), and exported from SB3 zips.

An ONNX policy has one float input of shape ``(batch, observation size)`` and returns the
deterministic actions ``(batch, 4)`` as its first output. ``export_onnx`` writes one for an SB3
zip (PPO/A2C: the clipped Gaussian mean; SAC/TD3: the squashed action mapped onto the box, i.e.
SB3's ``predict(deterministic=True)``), built node by node with ``onnx.helper`` from the same
weights-only load that ``advtest run`` uses. Its metadata records ``advtest.role``,
``advtest.env_version`` and ``advtest.source_sha256``; a model whose metadata names another role
or env version than the run's is refused before any episode.
"""

from __future__ import annotations

import hashlib
import importlib
from pathlib import Path
from typing import Any

import numpy as np

import advtest.agents.policies as policies
from advtest.agents.imported import probe
from advtest.agents.policies import (
    LoadedPolicy,
    MlpActor,
    PolicyError,
    check_env_version,
    mlp_actor_from_sb3,
    read_policy_file,
    role_of_shape,
)

# onnx is an optional extra (advtest[onnx]): imported where a model is read or built.

OPSET = 17
IR_VERSION = 8
INPUT = "observation"
OUTPUT = "action"
_ONNX_ACTIVATIONS = {"Tanh": "Tanh", "ReLU": "Relu", "ELU": "Elu", "LeakyReLU": "LeakyRelu",
                     "Sigmoid": "Sigmoid"}


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:200]}"


def _require(module: str, label: str) -> Any:
    try:
        return importlib.import_module(module)
    except ImportError:
        raise PolicyError(f"{label}: ONNX support needs {module}: pip install "
                          "'advtest[onnx]'") from None


def _check_model(data: bytes, label: str) -> None:
    """Parse and check the model with ``onnx`` (when installed) before onnxruntime sees it."""
    try:
        import onnx
    except ImportError:
        return
    try:
        model = onnx.load_model_from_string(data)
        onnx.checker.check_model(model)
    except Exception as exc:  # noqa: BLE001 - DecodeError, ValidationError, ...
        raise PolicyError(f"{label}: not a valid ONNX model ({_one_line(exc)})") from None


class OnnxPolicy:
    """A policy served by an onnxruntime session.

    Args:
        data: The model's bytes.
        label: Name for messages.
        observation_size: Floats per observation the env gives.
        action_size: Floats per action the env needs.
    """

    def __init__(self, data: bytes, label: str, observation_size: int, action_size: int) -> None:
        ort = _require("onnxruntime", label)

        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        options.inter_op_num_threads = 1
        options.log_severity_level = 3
        _check_model(data, label)
        try:
            self._session = ort.InferenceSession(data, options,
                                                 providers=["CPUExecutionProvider"])
            inputs = self._session.get_inputs()
            outputs = self._session.get_outputs()
            self.metadata = dict(self._session.get_modelmeta().custom_metadata_map)
        except Exception as exc:  # noqa: BLE001 - invalid protobuf, unknown op, ...
            raise PolicyError(f"{label}: not a loadable ONNX model ({_one_line(exc)})") from None
        if not outputs:
            raise PolicyError(f"{label}: ONNX model has no output")
        if len(inputs) != 1:
            raise PolicyError(f"{label}: ONNX model has {len(inputs)} inputs "
                              f"({', '.join(i.name for i in inputs)}); a policy takes one, the "
                              "observation batch")
        (inp,) = inputs
        if inp.type != "tensor(float)":
            raise PolicyError(f"{label}: ONNX input {inp.name!r} is {inp.type}, expected "
                              "tensor(float)")
        shape = list(inp.shape)
        role = role_of_shape((observation_size,)) or "env"
        if len(shape) != 2 or shape[1] != observation_size:
            own = role_of_shape((shape[-1],)) if shape and isinstance(shape[-1], int) else None
            what = f"an ONNX {own} policy given as the {role}: " if own and own != role else ""
            raise PolicyError(f"{label}: {what}ONNX input {inp.name!r} has shape {shape}; the "
                              f"{role} observes ({observation_size},) floats, so the input "
                              f"must be [batch, {observation_size}]")
        self._fixed_batch = shape[0] if isinstance(shape[0], int) else None
        if self._fixed_batch not in (None, 1):
            raise PolicyError(f"{label}: ONNX input {inp.name!r} has a fixed batch of "
                              f"{shape[0]}; export it with a dynamic or unit batch")
        out_shape = list(outputs[0].shape)
        if out_shape and isinstance(out_shape[-1], int) and out_shape[-1] != action_size:
            raise PolicyError(f"{label}: ONNX output has shape {out_shape}; the action is "
                              f"({action_size},) floats")
        self._input = inp.name
        self._output = outputs[0].name

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for one observation or a batch."""
        x = np.asarray(observation, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        if self._fixed_batch == 1 and len(x) != 1:
            rows = [self._session.run([self._output], {self._input: x[i:i + 1]})[0]
                    for i in range(len(x))]
            actions = np.concatenate(rows, axis=0)
        else:
            actions = self._session.run([self._output], {self._input: x})[0]
        actions = np.asarray(actions, dtype=np.float32)
        return (actions[0] if single else actions), None


def load_onnx(path: Path, observation_space: Any, action_space: Any) -> LoadedPolicy:
    """An ONNX policy file, checked against the spaces (and its metadata) before any episode."""
    data = read_policy_file(path)
    policy = OnnxPolicy(data, str(path), int(np.prod(observation_space.shape)),
                        int(np.prod(action_space.shape)))
    meta = policy.metadata
    env_role = role_of_shape(observation_space.shape)
    declared = meta.get("advtest.role")
    if declared and env_role and declared != env_role:
        raise PolicyError(f"{path}: an ONNX {declared} policy given as the {env_role}; the "
                          f"{env_role} observes {tuple(observation_space.shape)}")
    if "advtest.env_version" in meta:
        try:
            version = int(meta["advtest.env_version"])
        except ValueError:
            raise PolicyError(f"{path}: unreadable advtest.env_version "
                              f"{meta['advtest.env_version']!r} in its metadata") from None
        check_env_version(str(path), {"env_version": version,
                                      "command": meta.get("advtest.command")})
    probe(str(path), policy, observation_space, action_space)
    return LoadedPolicy(policy, str(path), path, hashlib.sha256(data).hexdigest())


# --------------------------------------------------------------------------- export


def actor_to_onnx(actor: MlpActor, *, metadata: dict[str, str] | None = None) -> Any:
    """An ``onnx.ModelProto`` computing ``actor.predict`` for a batch."""
    onnx = _require("onnx", "export")
    from onnx import TensorProto, helper, numpy_helper

    nodes, inits = [], []
    current = INPUT
    for i, (weight, bias, activation) in enumerate(actor.layers):
        inits += [numpy_helper.from_array(weight.astype(np.float32), f"w{i}"),
                  numpy_helper.from_array(bias.astype(np.float32), f"b{i}")]
        nodes += [helper.make_node("MatMul", [current, f"w{i}"], [f"mm{i}"]),
                  helper.make_node("Add", [f"mm{i}", f"b{i}"], [f"z{i}"])]
        current = f"z{i}"
        if activation != "Identity":
            op = _ONNX_ACTIVATIONS[activation]
            attrs = {"alpha": 0.01} if op == "LeakyRelu" else ({"alpha": 1.0} if op == "Elu"
                                                                 else {})
            nodes.append(helper.make_node(op, [current], [f"h{i}"], **attrs))
            current = f"h{i}"
    low, high = actor.low.astype(np.float32), actor.high.astype(np.float32)
    if actor.head == "clip":
        inits += [numpy_helper.from_array(low, "low"), numpy_helper.from_array(high, "high")]
        nodes += [helper.make_node("Max", [current, "low"], ["lower"]),
                  helper.make_node("Min", ["lower", "high"], [OUTPUT])]
    else:  # low + 0.5 * (x + 1) * (high - low), in SB3's order of operations
        inits += [numpy_helper.from_array(np.array(1.0, np.float32), "one"),
                  numpy_helper.from_array(np.array(0.5, np.float32), "half"),
                  numpy_helper.from_array(low, "low"),
                  numpy_helper.from_array((high - low).astype(np.float32), "span")]
        nodes += [helper.make_node("Add", [current, "one"], ["plus1"]),
                  helper.make_node("Mul", ["half", "plus1"], ["halved"]),
                  helper.make_node("Mul", ["halved", "span"], ["spread"]),
                  helper.make_node("Add", ["low", "spread"], [OUTPUT])]
    n_in, n_out = actor.observation_size, int(low.shape[0])
    graph = helper.make_graph(
        nodes, "advtest_policy",
        [helper.make_tensor_value_info(INPUT, TensorProto.FLOAT, ["batch", n_in])],
        [helper.make_tensor_value_info(OUTPUT, TensorProto.FLOAT, ["batch", n_out])],
        initializer=inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET)],
                              producer_name="advtest")
    model.ir_version = IR_VERSION
    for key, value in (metadata or {}).items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, str(value)
    onnx.checker.check_model(model)
    return model


def export_onnx(spec: str, out: Path, *, trust: bool | None = None) -> Path:
    """Write the ONNX model of an SB3 policy (a shipped kind or a zip path) to ``out``.

    Raises:
        PolicyError: The policy cannot be loaded or is not an MLP advtest can export.
    """
    text = str(spec)
    path = Path(text) if text.endswith(".zip") else policies.shipped_policy_path(text)
    if not path.exists():
        raise PolicyError(f"{path}: no such policy file")
    data = read_policy_file(path)
    sha = hashlib.sha256(data).hexdigest()
    # A shipped manifest entry (by name, verified, or by content) vouches for the zip; a
    # manifest beside a user zip only tells its env version and role.
    trusted = policies.verify_shipped(path, data)
    if trusted is None:
        found = policies._entry_by_content(sha)
        trusted = found[1] if found else None
    info = trusted or policies._side_entry(path, sha) or {}
    model = policies.load_sb3_bytes(data, str(path), entry=trusted,
                                    trust=policies.trust_requested(trust))
    actor = mlp_actor_from_sb3(model)
    if actor is None:
        raise PolicyError(f"{path}: only MLP policies with a flatten extractor (PPO, A2C, SAC, "
                          "TD3) can be exported to ONNX")
    role = info.get("role") or role_of_shape(tuple(model.observation_space.shape))
    metadata = {"advtest.source": path.name, "advtest.source_sha256": sha}
    if info:  # unknown for a zip no manifest describes: then not recorded (nor checked)
        metadata["advtest.env_version"] = str(info.get("env_version", 0))
    if role:
        metadata["advtest.role"] = role
    if info.get("command"):
        metadata["advtest.command"] = " ".join(str(info["command"]).split())
    proto = actor_to_onnx(actor, metadata=metadata)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_bytes(proto.SerializeToString())
    tmp.replace(out)
    return out
