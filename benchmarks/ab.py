"""Side-by-side speed of this checkout's hot loops against another commit's, in one process.

Run ``python benchmarks/ab.py --ref COMMIT [--rounds 6] [--chunk 1.0]``. The package as of
``COMMIT`` is exported (``git archive``) into a temporary folder as ``advtest_ref`` (its
imports renamed, the checkout's policies, scenarios and configs linked), and the suite's
interleaved rounds (``suite.interleave``) time each loop of both versions under the same load:

- ``train_env``: the batched training env (32 matches, the shipped victim, ``adjacent_exit``,
  zero-sum reward) stepped with uniform random actions;
- ``lockstep``: ``play_lockstep`` at batch 16 with the shipped victim and zero-sum adversary on
  pre-sampled ``adjacent_exit`` layouts (what the runner's workers play);
- ``attack_train``: PPO learning with the shipped zero-sum config on that env, one rollout
  (4096 steps) and its update per round.

Prints, per loop, both CPU-time rates and the median per-round ratio (this checkout / ref).
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def export_ref(ref: str, folder: Path) -> None:
    """``advtest`` at ``ref`` as the package ``advtest_ref`` under ``folder``."""
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", ref, "advtest"],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "x", "-C", str(folder)], input=archive, check=True)
    (folder / "advtest").rename(folder / "advtest_ref")
    for kind in ("policies", "scenarios", "configs"):
        (folder / kind).symlink_to(ROOT / kind)
    pattern = re.compile(r"\badvtest(?=[. ])(?!_)")
    for path in (folder / "advtest_ref").rglob("*.py"):
        text = path.read_text(encoding="utf-8")
        lines = [pattern.sub("advtest_ref", line) if re.search(r"^\s*(from|import)\s|"
                                                               r"getattr\(advtest\.", line)
                 else line for line in text.splitlines(keepends=True)]
        path.write_text("".join(lines), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", required=True, help="the commit to compare against")
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--chunk", type=float, default=1.0, help="seconds per chunk")
    args = parser.parse_args(argv)

    import suite
    import torch
    import yaml
    from stable_baselines3 import PPO

    torch.set_num_threads(1)
    tmp = tempfile.TemporaryDirectory()
    export_ref(args.ref, Path(tmp.name))
    sys.path.insert(0, tmp.name)
    runners: dict[str, Any] = {}
    cfg = yaml.safe_load((ROOT / "configs" / "adversary_zero_sum.yaml").read_text())
    p = cfg["ppo"]
    for tag, pkg in (("new", "advtest"), ("ref", "advtest_ref")):
        policies = importlib.import_module(f"{pkg}.agents.policies")
        spaces = importlib.import_module(f"{pkg}.spaces")
        batched = importlib.import_module(f"{pkg}.envs.batched")
        scenarios = importlib.import_module(f"{pkg}.envs.scenarios")
        lockstep = importlib.import_module(f"{pkg}.harness.lockstep")
        common = importlib.import_module(f"{pkg}.train.common")
        victim = policies.load_policy("victim", spaces.victim_observation_space(),
                                      spaces.action_space()).predictor
        adversary = policies.load_policy("zero-sum", spaces.adversary_observation_space(),
                                         spaces.action_space()).predictor
        runners[f"train_env/{tag}"] = suite.VecEnvRunner(batched.BatchedAdversarialVecEnv(
            32, victim, "adjacent_exit", seed=0))
        factory, _ = scenarios.layout_factory("adjacent_exit")

        def play(jobs: Any, v: Any, a: Any, batch: int, _m: Any = lockstep) -> Any:
            return _m.play_lockstep(jobs, v, a, batch=batch, block_variants=True)  # as run does

        runners[f"lockstep/{tag}"] = suite.LockstepRunner(
            [factory(s) for s in range(32)], victim, adversary, 16, play=play)
        arch = list(cfg["net_arch"])
        model = PPO("MlpPolicy", batched.BatchedAdversarialVecEnv(32, victim, "adjacent_exit",
                                                                  seed=0),
                    seed=0, device="cpu", verbose=0,
                    policy_kwargs={"net_arch": dict(pi=arch, vf=arch),
                                   "log_std_init": p["log_std_init"]},
                    **common.ppo_hyperparameters(p))
        runners[f"attack_train/{tag}"] = suite.LearnRunner(model, p["n_steps"] * cfg["n_envs"])
    print(f"{'loop':<14} {'this (CPU)':>11} {'ref (CPU)':>11} {'ratio':>7} {'(wall)':>7}")
    for loop in ("train_env", "lockstep", "attack_train"):
        pair = {k: v for k, v in runners.items() if k.startswith(loop + "/")}
        timed = suite.interleave(pair, args.rounds, args.chunk)
        new, ref = timed[f"{loop}/new"], timed[f"{loop}/ref"]
        ratio = suite._median_ratio(new.rates("cpu"), ref.rates("cpu"))
        ratio_wall = suite._median_ratio(new.rates(), ref.rates())
        print(f"{loop:<14} {new.rate('cpu'):>11.0f} {ref.rate('cpu'):>11.0f} {ratio:>6.2f}x "
              f"{ratio_wall:>6.2f}x")
    load = os.getloadavg()[0]
    print(f"ref {args.ref}; {args.rounds} interleaved rounds of {args.chunk} s (attack_train: one "
          f"rollout each); load {load:.2f}; steps/s of this process's CPU time")
    tmp.cleanup()
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    sys.exit(main(sys.argv[1:]))
