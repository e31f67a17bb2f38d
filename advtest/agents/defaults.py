"""Env factories that need a loaded policy: what ``gymnasium.make`` of the adversarial id calls.

The envs take policies as objects (``predict``), so that ``advtest.envs`` never imports the
policy loader; this module, one floor up, resolves the default victim (the shipped
``policies/victim.zip`` when present and verified, else the scripted parker) or a policy kind or
path, then builds the env.
"""

from __future__ import annotations

import warnings
from typing import Any

from advtest.agents.policies import PolicyError, load_policy, shipped_policy_path
from advtest.agents.scripted import ScriptedParker
from advtest.envs.adversarial import AdversarialParkingEnv, RewardMode
from advtest.envs.scenarios import ScenarioLike
from advtest.paths import DEFAULT_VICTIM
from advtest.spaces import action_space, victim_observation_space


def default_victim() -> Any:
    """The shipped victim if present and verified, else the scripted parker (with a warning)."""
    if shipped_policy_path(DEFAULT_VICTIM).exists():
        try:
            return load_policy(DEFAULT_VICTIM, victim_observation_space(), action_space()).predictor
        except PolicyError as exc:
            warnings.warn(f"{exc}; using the scripted parker as the victim", stacklevel=2)
    return ScriptedParker()


def resolve_victim(victim: Any) -> Any:
    """A victim predictor from None (the default), a policy kind or path, or an object."""
    if victim is None:
        return default_victim()
    if isinstance(victim, str):
        return load_policy(victim, victim_observation_space(), action_space()).predictor
    return victim


def make_adversarial_env(scenario: ScenarioLike = "adjacent_exit", victim: Any = None,
                         reward_mode: RewardMode = "zero_sum",
                         co_policy: Any = None,
                         safe_reward: Any = None,
                         render_mode: str | None = None) -> AdversarialParkingEnv:
    """``AdversarialParkingEnv`` with its victim resolved (the registered entry point)."""
    return AdversarialParkingEnv(scenario, resolve_victim(victim), reward_mode=reward_mode,
                                 co_policy=co_policy, safe_reward=safe_reward,
                                 render_mode=render_mode)
