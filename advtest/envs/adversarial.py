"""``advtest/AdversarialParking-v0``: the adversary learns while a frozen victim parks.

The adversary (the scenario's first adversary; any others brake in their slots) observes O_A
(paper eq. 1, stacked N = 5) and is rewarded

- ``zero_sum``: R_A = -R_V;
- ``safe``: R_A = -R_V + R_r + R_s, with R_r = -1 per adversary collision event (with V, E or a
  wall) and R_s = -0.05 per step that the adversary is inside Ar_tgt.

The victim's collision or success ends the episode; the adversary's own collisions with parked
cars or walls are counted (``info["adversary_collisions"]``) and do not.
"""

from __future__ import annotations

from typing import Any, Literal

import gymnasium as gym
import numpy as np

from advtest.envs.core import ADVERSARY_FRAME, N_FRAMES, R_BLOCK, R_COLLISION, Match
from advtest.envs.parking import (
    ACTION_HIGH,
    ACTION_LOW,
    action_space,
    checked_action,
    victim_observation_space,
)
from advtest.envs.scenarios import ScenarioEnvMixin, ScenarioLike

RewardMode = Literal["zero_sum", "safe"]


def adversary_observation_space() -> gym.spaces.Box:
    """Stacked O_A frames (paper eq. 1), each scaled to about [-1, 1].

    Frame: dist(V, tgt), dist(A, V) [/10 m]; A's target-frame position [/10 m]; cos/sin of
    its heading; longitudinal/lateral acceleration [/max brake]; speed [/max]; yaw rate
    [rad/s]; reverse gear.
    """
    low = np.array([0, 0, -10, -10, -1, -1, -5, -5, -1, -5, 0], np.float32)
    high = np.array([10, 10, 10, 10, 1, 1, 5, 5, 1, 5, 1], np.float32)
    assert len(low) == ADVERSARY_FRAME
    return gym.spaces.Box(np.tile(low, N_FRAMES), np.tile(high, N_FRAMES), dtype=np.float32)


def default_victim() -> Any:
    """The shipped victim if present and verified, else the scripted parker."""
    from advtest.agents.policies import load_policy, shipped_policy_path
    from advtest.agents.scripted import ScriptedParker

    if shipped_policy_path("victim").exists():
        return load_policy("victim", victim_observation_space(), action_space()).predictor
    return ScriptedParker()


class AdversarialParkingEnv(ScenarioEnvMixin, gym.Env[np.ndarray, np.ndarray]):
    """The adversary's training env with a frozen victim inside.

    Args:
        scenario: Scenario with at least one adversary; default the shipped ``adjacent_exit``.
        victim: Any object with ``predict(obs, deterministic=...)``, or a policy kind/path for
            ``load_policy``; default the shipped victim (``policies/victim.zip``) when present,
            else the scripted parker.
        reward_mode: ``zero_sum`` or ``safe``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        scenario: ScenarioLike = "adjacent_exit",
        victim: Any = None,
        reward_mode: RewardMode = "zero_sum",
    ) -> None:
        if reward_mode not in ("zero_sum", "safe"):
            raise ValueError(f"reward_mode must be 'zero_sum' or 'safe', got {reward_mode!r}")
        self.set_scenario(scenario)
        if victim is None:
            victim = default_victim()
        elif isinstance(victim, str):
            from advtest.agents.policies import load_policy

            victim = load_policy(victim, victim_observation_space(), action_space()).predictor
        self.victim = victim
        self.reward_mode = reward_mode
        self.observation_space: gym.spaces.Box = adversary_observation_space()
        self.action_space: gym.spaces.Box = action_space()
        self._victim_space = victim_observation_space()
        self.match: Match | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; the layout must have at least one adversary."""
        super().reset(seed=seed)
        layout = self._draw_layout(options)
        if not layout.adversaries:
            raise ValueError(f"scenario {layout.scenario!r} has no adversary to train")
        self.match = Match(layout)
        return self._observation(), self.match.info()

    def _observation(self) -> np.ndarray:
        assert self.match is not None
        obs = self.match.adversary_observation(0)  # a fresh copy: clip in place
        return np.clip(obs, self.observation_space.low, self.observation_space.high, out=obs)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One step of both cars: the victim acts on its own observation first."""
        if self.match is None:
            raise RuntimeError("call reset() before step()")
        adversary_action = checked_action(action)
        victim_obs = np.clip(self.match.victim_observation(), self._victim_space.low,
                             self._victim_space.high)
        victim_action, _ = self.victim.predict(victim_obs, deterministic=True)
        victim_action = np.clip(np.nan_to_num(np.asarray(victim_action, np.float32)),
                                ACTION_LOW, ACTION_HIGH)
        others: list[None] = [None] * (len(self.match.world.adversaries) - 1)
        outcome = self.match.step(victim_action, [adversary_action, *others])
        reward = -outcome.victim_reward
        if self.reward_mode == "safe":
            reward += R_COLLISION * sum(outcome.adversary_collisions.values())
            reward += R_BLOCK * float(outcome.blocking)
        return self._observation(), float(reward), outcome.terminated, outcome.truncated, \
            self.match.info()
