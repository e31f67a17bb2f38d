"""A PettingZoo ``ParallelEnv`` view of one parking match: the victim and every adversary.

Agents are ``victim`` and ``adversary_0`` .. ``adversary_{n-1}`` (n from the scenario; every
layout of the scenario must have the same number). Observations and actions are the
single-agent envs' (``advtest.spaces``). Rewards: the victim gets R_V; each adversary gets
R_A = -R_V (``reward_mode="zero_sum"``) or -R_V + R_r + R_s (``"safe"``), the penalties counted
over all adversaries as in ``AdversarialParking-v1`` (a shared team reward). The match ends
for all agents at once (victim collision, success or
timeout), as in the single-agent envs.
"""

from __future__ import annotations

import functools
from typing import Any

import gymnasium as gym
import numpy as np
from pettingzoo import ParallelEnv

from advtest.envs.core import Match, SafeReward, adversary_reward
from advtest.envs.render import RENDER_FPS, RENDER_MODES, checked_render_mode
from advtest.envs.scenarios import ScenarioEnvMixin, ScenarioLike
from advtest.spaces import action_space, adversary_observation_space, victim_observation_space


class ParkingParallelEnv(ScenarioEnvMixin, ParallelEnv):
    """Victim and adversaries as PettingZoo agents.

    Args:
        scenario: Scenario with a fixed number of adversaries (default ``adjacent_exit``).
        reward_mode: ``zero_sum`` or ``safe`` for the adversaries.
        safe_reward: The ``safe`` mode's weights (default the paper's; see ``SafeReward``).
        render_mode: None or ``rgb_array`` (``advtest.envs.render``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS,
                "name": "advtest_parking_v1"}

    def __init__(self, scenario: ScenarioLike = "adjacent_exit",
                 reward_mode: str = "zero_sum", safe_reward: SafeReward | None = None,
                 render_mode: str | None = None) -> None:
        self.render_mode = checked_render_mode(render_mode)
        if reward_mode not in ("zero_sum", "safe"):
            raise ValueError(f"reward_mode must be 'zero_sum' or 'safe', got {reward_mode!r}")
        self.set_scenario(scenario)
        self.reward_mode = reward_mode
        self.safe_reward = safe_reward or SafeReward()

        self.np_random = gym.utils.seeding.np_random(None)[0]
        n = len(self._draw_layout(None).adversaries)
        self.possible_agents = ["victim"] + [f"adversary_{i}" for i in range(n)]
        self.agents: list[str] = []
        self.match: Match | None = None
        self._spaces = {a: (victim_observation_space() if a == "victim"
                            else adversary_observation_space()) for a in self.possible_agents}
        self._action = action_space()

    @functools.cache  # noqa: B019 - spaces must be the same objects
    def observation_space(self, agent: str) -> Any:
        """The agent's observation space."""
        return self._spaces[agent]

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> Any:
        """The agent's action space (the same normalised 4-vector for every agent)."""
        return self._action

    def _observations(self) -> dict[str, np.ndarray]:
        assert self.match is not None
        obs = {"victim": np.clip(self.match.victim_observation(), self._spaces["victim"].low,
                                 self._spaces["victim"].high)}
        for i in range(len(self.possible_agents) - 1):
            space = self._spaces[f"adversary_{i}"]
            obs[f"adversary_{i}"] = np.clip(self.match.adversary_observation(i), space.low,
                                            space.high)
        return obs

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start a match in a freshly drawn layout."""
        if seed is not None:
            self.np_random = gym.utils.seeding.np_random(seed)[0]
        layout = self._draw_layout(options)
        if len(layout.adversaries) != len(self.possible_agents) - 1:
            raise ValueError(f"scenario {layout.scenario!r} drew {len(layout.adversaries)} "
                             f"adversaries; this env was built for "
                             f"{len(self.possible_agents) - 1}")
        self.match = Match(layout)
        self.agents = list(self.possible_agents)
        info = self.match.info()
        return self._observations(), {a: dict(info) for a in self.agents}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict[str, Any], ...]:
        """Every live agent's action in, the usual five dicts out."""
        if self.match is None or not self.agents:
            raise RuntimeError("call reset() before step()")
        low, high = self._action.low, self._action.high

        def act(agent: str) -> np.ndarray:
            a = np.nan_to_num(np.asarray(actions[agent], np.float32).reshape(-1))
            return np.clip(a, low, high)

        adversaries = [act(a) for a in self.possible_agents[1:]]
        outcome = self.match.step(act("victim"), adversaries)
        rewards = {"victim": outcome.victim_reward}
        # a shared team reward
        adversary = adversary_reward(outcome, self.reward_mode, self.safe_reward)
        for agent in self.possible_agents[1:]:
            rewards[agent] = adversary
        obs = self._observations()
        done = outcome.terminated
        truncated = outcome.truncated
        info = self.match.info()
        terminations = {a: done for a in self.agents}
        truncations = {a: truncated for a in self.agents}
        infos = {a: dict(info) for a in self.agents}
        if done or truncated:
            self.agents = []
        return obs, rewards, terminations, truncations, infos

    def close(self) -> None:
        """Nothing to release."""
