"""A numpy forward pass for SB3 MLP actor-critic policies: the deterministic action only.

SB3's ``predict`` costs a few hundred microseconds per call in tensor conversion and checks; the
runner and the adversary's env call the frozen policies at every step, so they use this instead.
It computes exactly SB3's deterministic action (the Gaussian mean, clipped to the action box) for
``MlpPolicy`` networks with a flatten extractor; anything else keeps SB3's own ``predict``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

_ACTIVATIONS = {
    "Tanh": np.tanh,
    "ReLU": lambda x: np.maximum(x, 0.0),
    "Identity": lambda x: x,
}


class NumpyMlpPolicy:
    """Deterministic actions of an SB3 ``ActorCriticPolicy`` MLP, in numpy float32."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray, Any]], low: np.ndarray,
                 high: np.ndarray) -> None:
        self._layers = layers
        self._low, self._high = low, high

    @classmethod
    def from_sb3(cls, model: Any) -> NumpyMlpPolicy | None:
        """Build from an SB3 model, or None if its policy is not a plain MLP actor-critic."""
        import torch.nn as nn
        from stable_baselines3.common.policies import ActorCriticPolicy
        from stable_baselines3.common.torch_layers import FlattenExtractor

        policy = getattr(model, "policy", None)
        if not isinstance(policy, ActorCriticPolicy) or not isinstance(
            policy.pi_features_extractor, FlattenExtractor
        ):
            return None
        # gSDE only changes the exploration noise: the deterministic action is the same mean.
        if getattr(policy, "squash_output", False):
            return None
        layers: list[tuple[np.ndarray, np.ndarray, Any]] = []
        pending: tuple[np.ndarray, np.ndarray] | None = None
        for module in list(policy.mlp_extractor.policy_net) + [policy.action_net]:
            if isinstance(module, nn.Linear):
                if pending is not None:
                    layers.append((*pending, _ACTIVATIONS["Identity"]))
                pending = (module.weight.detach().numpy().T.copy(),
                           module.bias.detach().numpy().copy())
            elif type(module).__name__ in _ACTIVATIONS and pending is not None:
                layers.append((*pending, _ACTIVATIONS[type(module).__name__]))
                pending = None
            else:
                return None
        if pending is not None:
            layers.append((*pending, _ACTIVATIONS["Identity"]))
        space = model.action_space
        return cls(layers, space.low.astype(np.float32), space.high.astype(np.float32))

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The clipped mean action for one observation or a batch."""
        x = np.asarray(observation, dtype=np.float32)
        single = x.ndim == 1
        if single:
            x = x[None, :]
        for weight, bias, activation in self._layers:
            x = activation(x @ weight + bias)
        x = np.clip(x, self._low, self._high)
        return (x[0] if single else x), None
