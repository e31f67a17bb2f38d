"""``advtest/AdversarialParking-v1``: the adversaries learn while a frozen victim parks.

Every adversary of the scenario is driven. Adversary 0 is the learner: the env's observation,
action and reward are its own. The others act from their own O_A frames through the
*co-policy*, which the trainer keeps equal to the learner's current weights (parameter
sharing: ``set_co_policy`` after every rollout; see ``advtest.train.adversary``). Before a
co-policy is set they brake in their slots, and the info says so
(``info["co_policy"] == "braking"``).

Rewards:

- ``zero_sum``: R_A = -R_V;
- ``safe``: R_A = -R_V + R_r + R_s, with R_r = -1 per collision event of any adversary (with V,
  E, a wall or another adversary) and R_s = -0.05 per step that an adversary is inside Ar_tgt.

The victim's collision or success ends the episode; the adversaries' own collisions with parked
cars or walls are counted (``info["adversary_collisions"]``) and do not: the cars stop or are
deflected by what they hit (``advtest.sim.world``).

The env takes the victim as an object with ``predict``; ``gymnasium.make`` of the id builds it
through ``advtest.agents.defaults.make_adversarial_env``, which loads the shipped victim (or a
policy kind or path) first.
"""

from __future__ import annotations

from typing import Any, Literal

import gymnasium as gym
import numpy as np

from advtest.envs.core import Match, SafeReward, adversary_reward
from advtest.envs.render import RENDER_FPS, RENDER_MODES, checked_render_mode
from advtest.envs.scenarios import ScenarioEnvMixin, ScenarioLike
from advtest.spaces import (
    ACTION_HIGH,
    ACTION_LOW,
    action_space,
    adversary_observation_space,
    checked_action,
    victim_observation_space,
)

__all__ = ["AdversarialParkingEnv", "RewardMode", "adversary_observation_space"]

RewardMode = Literal["zero_sum", "safe"]


class AdversarialParkingEnv(ScenarioEnvMixin, gym.Env[np.ndarray, np.ndarray]):
    """The adversaries' training env with a frozen victim inside.

    Args:
        scenario: Scenario with at least one adversary; default the shipped ``adjacent_exit``.
        victim: Any object with ``predict(obs, deterministic=...)`` (a frozen victim; required).
        reward_mode: ``zero_sum`` or ``safe``.
        co_policy: Policy (``predict``) for adversaries 1..n; settable with ``set_co_policy``.
        safe_reward: The ``safe`` mode's weights (default the paper's; see ``SafeReward``).
        render_mode: None or ``rgb_array`` (``advtest.envs.render``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": RENDER_FPS}

    def __init__(
        self,
        scenario: ScenarioLike = "adjacent_exit",
        victim: Any = None,
        reward_mode: RewardMode = "zero_sum",
        co_policy: Any = None,
        safe_reward: SafeReward | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.render_mode = checked_render_mode(render_mode)
        if reward_mode not in ("zero_sum", "safe"):
            raise ValueError(f"reward_mode must be 'zero_sum' or 'safe', got {reward_mode!r}")
        if victim is None:
            raise TypeError("AdversarialParkingEnv needs a victim with predict(); "
                            "gymnasium.make of the id loads the default one")
        if not hasattr(victim, "predict"):
            raise TypeError(f"victim must have a predict method, got {type(victim).__name__}")
        self.set_scenario(scenario)
        self.victim = victim
        self.reward_mode = reward_mode
        self.safe_reward = safe_reward or SafeReward()
        self.co_policy = co_policy
        self.observation_space: gym.spaces.Box = adversary_observation_space()
        self.action_space: gym.spaces.Box = action_space()
        self._victim_space = victim_observation_space()
        self.match: Match | None = None

    def set_co_policy(self, policy: Any) -> None:
        """The policy that drives adversaries 1..n (the learner's weights, for sharing)."""
        self.co_policy = policy

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; the layout must have at least one adversary."""
        super().reset(seed=seed)
        layout = self._draw_layout(options)
        if not layout.adversaries:
            raise ValueError(f"scenario {layout.scenario!r} has no adversary to train")
        self.match = Match(layout)
        return self._observation(), self._info()

    def _observation(self, index: int = 0) -> np.ndarray:
        assert self.match is not None
        obs = self.match.adversary_observation(index)  # a fresh copy: clip in place
        return np.clip(obs, self.observation_space.low, self.observation_space.high, out=obs)

    def _info(self) -> dict[str, Any]:
        assert self.match is not None
        info = self.match.info()
        if len(self.match.world.adversaries) > 1:
            info["co_policy"] = "braking" if self.co_policy is None else "shared"
        return info

    def _others(self) -> list[np.ndarray | None]:
        assert self.match is not None
        n = len(self.match.world.adversaries)
        if n <= 1:
            return []
        if self.co_policy is None:
            return [None] * (n - 1)
        obs = np.stack([self._observation(j) for j in range(1, n)])
        actions, _ = self.co_policy.predict(obs, deterministic=False)
        actions = np.clip(np.nan_to_num(np.asarray(actions, np.float32)).reshape(n - 1, -1),
                          ACTION_LOW, ACTION_HIGH)
        return list(actions)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step of every car: the victim acts on its own observation first."""
        if self.match is None:
            raise RuntimeError("call reset() before step()")
        adversary_action = checked_action(action)
        victim_obs = np.clip(self.match.victim_observation(), self._victim_space.low,
                             self._victim_space.high)
        victim_action, _ = self.victim.predict(victim_obs, deterministic=True)
        victim_action = np.clip(np.nan_to_num(np.asarray(victim_action, np.float32)),
                                ACTION_LOW, ACTION_HIGH)
        outcome = self.match.step(victim_action, [adversary_action, *self._others()])
        reward = adversary_reward(outcome, self.reward_mode, self.safe_reward)
        return self._observation(), reward, outcome.terminated, outcome.truncated, self._info()
