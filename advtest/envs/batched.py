"""A batched adversarial training env: one process steps B matches, exposed as an SB3 ``VecEnv``.

The per-env Python glue of ``SubprocVecEnv`` (a pipe round trip per step, one victim forward
pass per env) dominated adversary training. Here the frozen victim's forward pass runs once per
step over all B matches (``predict`` on a ``(B, 120)`` batch), as do observation clipping and
reward assembly; each match still steps its own pymunk world. Episodes reset automatically, with
SB3's conventions (``terminal_observation`` and ``TimeLimit.truncated`` in the info).

Semantics per match are those of ``AdversarialParkingEnv`` (same rewards, same co-policy for
adversaries 1..n), and a match's layout seed comes from the vec env's seed and a per-slot
counter, so a run is reproducible.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from advtest.envs.core import Match, adversary_reward
from advtest.envs.scenarios import ScenarioLike, layout_factory
from advtest.sim.world import victim_ranges_batch
from advtest.spaces import (
    ACTION_HIGH,
    ACTION_LOW,
    action_space,
    adversary_observation_space,
    victim_observation_space,
)


class BatchedAdversarialVecEnv(VecEnv):
    """B adversarial matches in lockstep, one batched victim call per step.

    Args:
        num_envs: B, the number of matches.
        victim: The frozen victim (``predict`` on a batch).
        scenario: Scenario (path, shipped stem, spec or ``seed -> Layout`` factory).
        reward_mode: ``zero_sum`` or ``safe``.
        seed: Base seed of the layout draws.
    """

    def __init__(self, num_envs: int, victim: Any, scenario: ScenarioLike = "adjacent_exit",
                 reward_mode: str = "zero_sum", seed: int = 0) -> None:
        if reward_mode not in ("zero_sum", "safe"):
            raise ValueError(f"reward_mode must be 'zero_sum' or 'safe', got {reward_mode!r}")
        self.render_mode = None
        super().__init__(num_envs, adversary_observation_space(), action_space())
        self.victim = victim
        self.reward_mode = reward_mode
        self.co_policy: Any = None
        self._factory, self.scenario_label = layout_factory(scenario)
        self._v_space = victim_observation_space()
        self._a_space = adversary_observation_space()
        self._seed = int(seed)
        self._draws = np.zeros(num_envs, dtype=np.int64)
        self._actions: np.ndarray | None = None
        self.matches: list[Match] = [self._new_match(i) for i in range(num_envs)]

    # -- helpers ---------------------------------------------------------------------------
    def _new_match(self, i: int) -> Match:
        seq = np.random.SeedSequence([self._seed, i, int(self._draws[i])])
        self._draws[i] += 1
        layout = self._factory(int(seq.generate_state(1)[0] >> 1))
        if not layout.adversaries:
            raise ValueError(f"scenario {layout.scenario!r} has no adversary to train")
        return Match(layout)

    def _obs(self, match: Match, index: int = 0) -> np.ndarray:
        obs = match.adversary_observation(index)
        return np.clip(obs, self._a_space.low, self._a_space.high, out=obs)

    def set_co_policy(self, policy: Any) -> None:
        """The policy for adversaries 1..n of every match (parameter sharing)."""
        self.co_policy = policy

    # -- VecEnv API --------------------------------------------------------------------------
    def reset(self) -> np.ndarray:
        """Observations of the current matches (fresh ones after ``seed``)."""
        return np.stack([self._obs(m) for m in self.matches])

    def step_async(self, actions: np.ndarray) -> None:
        """Store the learners' actions."""
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.num_envs, -1)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """One step of every match; finished ones restart."""
        assert self._actions is not None, "step_async first"
        actions = np.clip(np.nan_to_num(self._actions), ACTION_LOW, ACTION_HIGH)
        v_obs = np.stack([m.victim_observation() for m in self.matches])
        np.clip(v_obs, self._v_space.low, self._v_space.high, out=v_obs)
        v_act, _ = self.victim.predict(v_obs, deterministic=True)
        v_act = np.clip(np.nan_to_num(np.asarray(v_act, np.float32)).reshape(self.num_envs, -1),
                        ACTION_LOW, ACTION_HIGH)
        others = self._co_actions()
        obs = np.empty((self.num_envs, *self._a_space.shape), dtype=np.float32)
        rewards = np.empty(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = []
        outcomes = [match.step(v_act[i], [actions[i], *others.get(i, [])],
                               defer_victim_frame=True)
                    for i, match in enumerate(self.matches)]
        # The victims' range sensors of all matches at once (the same numbers as one by one).
        for match, ranges in zip(self.matches, victim_ranges_batch(
                [m.world for m in self.matches]), strict=True):
            match.push_victim_frame(ranges)
        for i, (match, outcome) in enumerate(zip(self.matches, outcomes, strict=True)):
            rewards[i] = adversary_reward(outcome, self.reward_mode)
            if match.done:
                dones[i] = True
                info = match.info()
                info["terminal_observation"] = self._obs(match)
                info["TimeLimit.truncated"] = bool(outcome.truncated and not outcome.terminated)
                info["episode"] = {"r": float("nan"), "l": match.steps}
                self.matches[i] = match = self._new_match(i)
            else:
                info = {}
            infos.append(info)
            obs[i] = self._obs(match)
        return obs, rewards, dones, infos

    def _co_actions(self) -> dict[int, list[np.ndarray]]:
        rows = [(i, j) for i, m in enumerate(self.matches)
                for j in range(1, len(m.world.adversaries))]
        if not rows:
            return {}
        if self.co_policy is None:
            return {i: [None] * (len(m.world.adversaries) - 1)  # type: ignore[list-item]
                    for i, m in enumerate(self.matches) if len(m.world.adversaries) > 1}
        a_obs = np.stack([self._obs(self.matches[i], j) for i, j in rows])
        acts, _ = self.co_policy.predict(a_obs, deterministic=True)
        acts = np.clip(np.asarray(acts, np.float32).reshape(len(rows), -1), ACTION_LOW,
                       ACTION_HIGH)
        out: dict[int, list[np.ndarray]] = {}
        for (i, _), a in zip(rows, acts, strict=True):
            out.setdefault(i, []).append(a)
        return out

    def close(self) -> None:
        """Nothing to release."""

    def seed(self, seed: int | None = None) -> list[None]:
        """Restart every match from layouts drawn with ``seed``."""
        if seed is not None:
            self._seed = int(seed)
            self._draws[:] = 0
            self.matches = [self._new_match(i) for i in range(self.num_envs)]
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of this vec env, once per index (the matches share it)."""
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of this vec env."""
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        """Call a method of this vec env (once), e.g. ``set_co_policy``."""
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: Any, indices: Any = None) -> list[bool]:
        """No match is wrapped."""
        return [False] * len(self._indices(indices))

    def _indices(self, indices: Any) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return list(indices)
