"""``advtest/Parking-v1``: the victim learns to park in a scenario's layouts.

Spaces and the action's meaning are defined in ``advtest.spaces``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from advtest.envs.core import Match, checked_weights
from advtest.envs.render import RENDER_FPS, RENDER_MODES, checked_render_mode
from advtest.envs.scenarios import ScenarioEnvMixin, ScenarioLike
from advtest.spaces import (
    ACTION_HIGH,
    ACTION_LOW,
    action_space,
    checked_action,
    victim_observation_space,
)

__all__ = ["ACTION_HIGH", "ACTION_LOW", "SHAPING_TERMS", "ParkingEnv", "action_space",
           "checked_action", "checked_shaping", "victim_observation_space"]


#: The training shaping terms outside R_V (``ParkingEnv`` keywords, each default 0).
SHAPING_TERMS = ("alignment_bonus", "collision_penalty")


def checked_shaping(terms: Mapping[str, Any] | None, where: str = "shaping") -> dict[str, float]:
    """Every shaping term as a float (absent: 0), checked by ``advtest.envs.core.checked_weights``.

    ValueError on an unknown name or a value that is not a finite number >= 0 (named
    ``where.name`` in the message).
    """
    given = checked_weights({} if terms is None else terms, SHAPING_TERMS, where)
    return {name: given.get(name, 0.0) for name in SHAPING_TERMS}


class ParkingEnv(ScenarioEnvMixin, gym.Env[np.ndarray, np.ndarray]):
    """The victim's training env: park in the target slot of a sampled layout.

    Reward R_V is documented in ``advtest.envs.core``. The episode terminates on success or on
    any victim collision and truncates at the scenario's timeout.

    Args:
        scenario: Scenario path, shipped scenario stem, ScenarioSpec or ``seed -> Layout``
            factory; default the shipped ``nominal`` scenario. ``reset(options={"scenario": ...})``
            switches it (spaces never change).
        alignment_bonus: Training shaping outside R_V, default 0 (the reward is then R_V
            exactly): a successful step earns ``alignment_bonus * Match.alignment_share()``
            more, so parking square is worth up to ``1 + alignment_bonus`` rather than 1. The
            success test is unchanged (it accepts the scenario's heading tolerance), and the
            study's R_V, which a zero-sum adversary negates, never includes this term.
        collision_penalty: Training shaping outside R_V, default 0: a step that ends in a
            victim collision costs ``collision_penalty`` more than R_V's -1 (so that an
            alignment bonus does not make a collision relatively cheaper than a success).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}

    def __init__(self, scenario: ScenarioLike = "nominal", alignment_bonus: float = 0.0,
                 collision_penalty: float = 0.0, render_mode: str | None = None) -> None:
        self.render_mode = checked_render_mode(render_mode)
        shaping = checked_shaping({"alignment_bonus": alignment_bonus,
                                   "collision_penalty": collision_penalty}, where="")
        self.alignment_bonus = shaping["alignment_bonus"]
        self.collision_penalty = shaping["collision_penalty"]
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
        """Apply one normalised action (clipped to the box; non-finite values raise ValueError)."""
        if self.match is None:
            raise RuntimeError("call reset() before step()")
        outcome = self.match.step(checked_action(action))
        reward = outcome.victim_reward
        if self.alignment_bonus and outcome.termination == "success":
            reward += self.alignment_bonus * self.match.alignment_share()
        elif self.collision_penalty and outcome.termination == "victim_collision":
            reward -= self.collision_penalty
        return (
            self._observation(),
            reward,
            outcome.terminated,
            outcome.truncated,
            self.match.info(),
        )
