"""Where PPO adversary training spends its time: rollouts against updates, one process or split.

Run ``python benchmarks/ppo_split.py PROCESSES [key=value ...]`` from the checkout: SB3 PPO with
the settings of an adversary config (``config=NAME``, default ``adversary_zero_sum``: the
shipped zero-sum adversary's; ``config=attack_zero_sum`` is ``advtest attack``'s recipe) learns
``rollouts`` rollouts (default 12) against the shipped ``victim_rl`` in ``adjacent_exit``, on the
batched env in this process (``PROCESSES`` 0) or split over that many worker processes
(``ProcessBatchedVecEnv``), and prints env steps per wall second end to end with the rollout and
update times (SB3 callbacks) and, inside the rollouts, the time spent waiting for the env.
``key=value`` overrides ``n_envs`` (matches), ``rollouts``, ``torch_threads`` (default the
config's, else 1) or any ``ppo`` setting, e.g. ``python benchmarks/ppo_split.py 2 n_envs=128
n_steps=32``. One run per call: compare settings in one session, and repeat, since the machine
is shared.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import torch
import yaml
from suite import RolloutTimer  # benchmarks/suite.py: this folder is on sys.path (a script)

from advtest.agents.policies import load_policy
from advtest.envs.batched import BatchedAdversarialVecEnv, ProcessBatchedVecEnv
from advtest.spaces import action_space, victim_observation_space
from advtest.train.adversary import adversary_ppo

ROOT = Path(__file__).resolve().parent.parent


class _EnvWait:
    """Wraps a vec env's ``step_wait`` and adds up the seconds spent in it."""

    def __init__(self, env: Any) -> None:
        self.seconds, self._step_wait = 0.0, env.step_wait
        env.step_wait = self

    def __call__(self) -> Any:
        start = time.perf_counter()
        try:
            return self._step_wait()
        finally:
            self.seconds += time.perf_counter() - start


def main(argv: list[str]) -> None:
    processes = int(argv[0]) if argv else 0
    overrides = dict(a.split("=", 1) for a in argv[1:])
    name = overrides.pop("config", "adversary_zero_sum")
    cfg = yaml.safe_load((ROOT / "configs" / f"{name}.yaml").read_text())
    torch.set_num_threads(int(overrides.pop("torch_threads", cfg.get("torch_threads", 1))))
    ppo = dict(cfg["ppo"])
    for key, value in overrides.items():
        if key in ppo:
            ppo[key] = type(ppo[key])(value)
    n_envs = int(overrides.get("n_envs", cfg["n_envs"]))
    rollouts = int(overrides.get("rollouts", 12))
    victim = load_policy("victim_rl", victim_observation_space(), action_space()).predictor
    env = (BatchedAdversarialVecEnv(n_envs, victim, "adjacent_exit", seed=0) if processes == 0
           else ProcessBatchedVecEnv(n_envs, victim, "adjacent_exit", seed=0,
                                     processes=processes))
    model = adversary_ppo(env, cfg["net_arch"], ppo, 0)
    phases = RolloutTimer()
    waits = _EnvWait(env)
    steps = ppo["n_steps"] * n_envs * rollouts
    start = time.perf_counter()
    model.learn(steps, callback=phases)
    elapsed = time.perf_counter() - start
    env.close()
    per_step_ms = 1000 * (phases.rollout_s - waits.seconds) / (ppo["n_steps"] * rollouts)
    print(f"{name}, processes {processes}, {n_envs} matches x {ppo['n_steps']} steps, torch "
          f"threads {torch.get_num_threads()}: {steps / elapsed:.0f} env steps/s end to end; "
          f"rollouts {phases.rollout_s:.2f} s ({steps / phases.rollout_s:.0f}/s; waiting for "
          f"the env {waits.seconds:.2f} s, {steps / waits.seconds:.0f}/s; the rest "
          f"{per_step_ms:.1f} ms per step of all matches), updates "
          f"{elapsed - phases.rollout_s:.2f} s ({steps / (elapsed - phases.rollout_s):.0f}/s)")


if __name__ == "__main__":
    main(sys.argv[1:])
