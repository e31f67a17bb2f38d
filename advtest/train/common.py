"""Shared training helpers (kept out of the hot path: imports SB3 lazily)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class _SpacesOnly(gym.Env[np.ndarray, np.ndarray]):
    """An env that only has spaces: lets SB3 build a policy without a simulator."""

    def __init__(self, observation_space: Any, action_space: Any) -> None:
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # type: ignore[override]
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action: np.ndarray):  # type: ignore[override]
        return self.observation_space.sample(), 0.0, True, False, {}


def dummy_env(observation_space: Any, action_space: Any) -> gym.Env[np.ndarray, np.ndarray]:
    """A spaces-only env for building or loading a policy."""
    return _SpacesOnly(observation_space, action_space)


#: The PPO settings read from a config's ``ppo`` section (SB3 constructor / load overrides).
PPO_KEYS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
            "clip_range", "ent_coef")


def ppo_hyperparameters(ppo_section: dict[str, Any]) -> dict[str, Any]:
    """The SB3 PPO keyword arguments of a config's ``ppo`` section (KeyError names a gap)."""
    return {key: ppo_section[key] for key in PPO_KEYS}
