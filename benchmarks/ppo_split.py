"""Where PPO adversary training spends its time: rollouts against updates, one process or split.

Run ``python benchmarks/ppo_split.py PROCESSES [key=value ...]`` from the checkout: SB3 PPO with
the shipped zero-sum settings (``configs/adversary_zero_sum.yaml``) learns ``rollouts`` rollouts
(default 12) against the shipped ``victim_rl`` in ``adjacent_exit``, on the batched env in this
process (``PROCESSES`` 0) or split over that many worker processes (``ProcessBatchedVecEnv``),
and prints env steps per wall second end to end with the rollout and update times (SB3
callbacks). ``key=value`` overrides ``n_envs`` (matches), ``rollouts`` or any ``ppo`` setting,
e.g. ``python benchmarks/ppo_split.py 2 n_envs=128 n_steps=32``. One run per call: compare
settings in one session, and repeat, since the machine is shared.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import torch
import yaml
from stable_baselines3 import PPO
from suite import RolloutTimer  # benchmarks/suite.py: this folder is on sys.path (a script)

from advtest.agents.policies import load_policy
from advtest.envs.batched import BatchedAdversarialVecEnv, ProcessBatchedVecEnv
from advtest.spaces import action_space, victim_observation_space
from advtest.train.common import ppo_hyperparameters

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str]) -> None:
    torch.set_num_threads(1)
    processes = int(argv[0]) if argv else 0
    overrides = dict(a.split("=", 1) for a in argv[1:])
    cfg = yaml.safe_load((ROOT / "configs" / "adversary_zero_sum.yaml").read_text())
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
    arch = cfg["net_arch"]
    model = PPO("MlpPolicy", env, seed=0, device="cpu", verbose=0,
                policy_kwargs={"net_arch": dict(pi=arch, vf=arch),
                               "log_std_init": ppo["log_std_init"]},
                **ppo_hyperparameters(ppo))
    phases = RolloutTimer()
    steps = ppo["n_steps"] * n_envs * rollouts
    start = time.perf_counter()
    model.learn(steps, callback=phases)
    elapsed = time.perf_counter() - start
    env.close()
    print(f"processes {processes}, {n_envs} matches x {ppo['n_steps']} steps: "
          f"{steps / elapsed:.0f} env steps/s end to end; rollouts {phases.rollout_s:.2f} s "
          f"({steps / phases.rollout_s:.0f}/s), updates {elapsed - phases.rollout_s:.2f} s")


if __name__ == "__main__":
    main(sys.argv[1:])
