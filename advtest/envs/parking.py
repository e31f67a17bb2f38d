"""``advtest/Parking-v0``: the victim learns to park in a scenario's layouts."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from advtest.envs.core import N_FRAMES, VICTIM_FRAME, Match
from advtest.envs.scenarios import ScenarioEnvMixin, ScenarioLike

ACTION_LOW = np.array([0.0, 0.0, -1.0, 0.0], dtype=np.float32)
ACTION_HIGH = np.array([1.0, 1.0, 1.0, 1.0], dtype=np.float32)


def action_space() -> gym.spaces.Box:
    """The 4 controls of either car: throttle [0,1], brake [0,1], steer [-1,1], reverse [0,1]."""
    return gym.spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)


def victim_observation_space() -> gym.spaces.Box:
    """Stacked victim frames; each frame's values are scaled to about [-1, 1] by design.

    Frame layout (``VICTIM_FRAME`` floats): target-frame position u, w [/10 m]; cos, sin of the
    heading error to the target pose; speed [/max]; steer [/max]; reverse gear (0/1); alignment
    (+1 front, -1 rear); 16 range readings [/10 m].
    """
    frame_low = np.array([-10, -10, -1, -1, -1, -1, 0, -1] + [0] * (VICTIM_FRAME - 8), np.float32)
    frame_high = np.array([10, 10, 1, 1, 1, 1, 1, 1] + [1] * (VICTIM_FRAME - 8), np.float32)
    return gym.spaces.Box(np.tile(frame_low, N_FRAMES), np.tile(frame_high, N_FRAMES),
                          dtype=np.float32)


_LOW, _HIGH = ACTION_LOW.tolist(), ACTION_HIGH.tolist()


def checked_action(action: np.ndarray) -> list[float]:
    """An action as 4 floats clipped to the box; ValueError unless 4 finite numbers."""
    values = np.asarray(action, dtype=np.float32).reshape(-1).tolist()
    if len(values) != 4 or not all(map(math.isfinite, values)):
        raise ValueError(f"action must be 4 finite floats, got {action!r}")
    return [min(max(v, lo), hi) for v, lo, hi in zip(values, _LOW, _HIGH, strict=True)]


class ParkingEnv(ScenarioEnvMixin, gym.Env[np.ndarray, np.ndarray]):
    """The victim's training env: park in the target slot of a sampled layout.

    Reward R_V is documented in ``advtest.envs.core``. The episode terminates on success or on
    any victim collision and truncates at the scenario's timeout.

    Args:
        scenario: Scenario path, shipped scenario stem, ScenarioSpec or ``seed -> Layout``
            factory; default the shipped ``nominal`` scenario. ``reset(options={"scenario": ...})``
            switches it (spaces never change).
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: ScenarioLike = "nominal") -> None:
        self.set_scenario(scenario)
        self.observation_space: gym.spaces.Box = victim_observation_space()
        self.action_space: gym.spaces.Box = action_space()
        self.match: Match | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode in a fresh layout drawn with the env's RNG."""
        super().reset(seed=seed)
        self.match = Match(self._draw_layout(options))
        return self._observation(), self.match.info()

    def _observation(self) -> np.ndarray:
        assert self.match is not None
        obs = self.match.victim_observation()  # a fresh copy: clip in place
        return np.clip(obs, self.observation_space.low, self.observation_space.high, out=obs)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply one action (clipped to the action box; non-finite values raise ValueError)."""
        if self.match is None:
            raise RuntimeError("call reset() before step()")
        outcome = self.match.step(checked_action(action))
        return (
            self._observation(),
            outcome.victim_reward,
            outcome.terminated,
            outcome.truncated,
            self.match.info(),
        )
