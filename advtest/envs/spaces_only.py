"""A gymnasium env that has only spaces: lets SB3 build or load a policy without a simulator."""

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
