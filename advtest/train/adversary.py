"""Training adversaries: PPO in ``advtest/AdversarialParking-v1`` against a frozen victim.

The safe adversary follows the paper: ``--init`` the zero-sum adversary's weights and continue
with R_r + R_s added (``--reward safe``). Without ``--init`` the same command trains from
scratch (the ablation). Periodic evaluation plays the victim against the current adversary on
fixed seeds (victim success, CR_V, T_block); checkpoints every ``checkpoint_every`` steps and a
rerun of the same command resumes from the last one.

Scenarios with several adversaries train them all with one policy (parameter sharing): the
learner drives adversary 0, and after every rollout its current weights are copied into every
env as the co-policy that drives the others (``AdversarialParkingEnv.set_co_policy``).
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from advtest.agents.defaults import make_adversarial_env
from advtest.agents.policies import load_policy, mlp_actor_from_sb3
from advtest.envs.core import SafeReward
from advtest.envs.scenarios import layout_factory
from advtest.envs.spaces_only import dummy_env
from advtest.harness.lockstep import play_lockstep
from advtest.harness.runner import RunSpec, record_from_match
from advtest.harness.seeding import episode_seed
from advtest.metric_registry import episode_values
from advtest.spaces import action_space, victim_observation_space
from advtest.train.common import (
    RunState,
    learn_remaining,
    periodic_callback,
    ppo_hyperparameters,
)

# torch and stable-baselines3 are imported inside the training functions: evaluate_pair (used by
# `advtest attack` campaigns and the hardening rounds' evaluations) runs without them.

#: The columns of an adversary's evaluation (curve CSV and manifest), in order.
EVAL_KEYS = ("victim_success", "adversary_victim_contact_rate", "victim_collision_rate",
             "collisions_all", "collisions_env", "block_time_steps", "timeout_rate")


def evaluate_pair(victim: Any, adversary: Any, scenario: Any, episodes: int,
                  seed: int) -> dict[str, float]:
    """Victim success and adversary behaviour over fixed seeds.

    By the metric registry's definitions (``victim_collision_rate``: any victim collision;
    CR_V: ``adversary_victim_contact_rate``). ``split_evaluation_records`` plays the same
    episodes in a ``ProcessBatchedVecEnv``'s worker processes, with the same figures.
    """
    return evaluation_summary(evaluation_records(victim, adversary, scenario, seed,
                                                 range(episodes)))


def evaluation_records(victim: Any, adversary: Any, scenario: Any, seed: int,
                       indices: Any) -> list[Any]:
    """The records of the evaluation episodes ``indices``, in that order.

    Episode ``i`` is played on the layout of seed ``episode_seed(seed, i)``. An episode does
    not depend on which others it is played beside (each match steps its own world, and the
    policies act on each row of a batch on its own), so any split of the indices gives the
    same records.
    """
    factory, label = layout_factory(scenario)
    indices = list(indices)
    spec = RunSpec(scenario=str(label), victim="victim", adversary="training",
                   episodes=len(indices), seed=seed)
    jobs = ((i, factory(episode_seed(seed, i))) for i in indices)
    by_index = {int(f.key): record_from_match(f.match, int(f.key),
                                              episode_seed(seed, int(f.key)), spec, "")
                for f in play_lockstep(jobs, victim, adversary, batch=32)}
    return [by_index[i] for i in indices]


def evaluation_summary(records: list[Any]) -> dict[str, float]:
    """``evaluate_pair``'s figures (``EVAL_KEYS``) from evaluation records."""
    values = episode_values(records)
    mean = {key: float(np.mean(v)) if v else float("nan") for key, v in values.items()}
    return {
        "victim_success": mean["success_rate"],
        "adversary_victim_contact_rate": mean["adversary_victim_contact_rate"],
        "victim_collision_rate": mean["victim_collision_rate"],
        "collisions_all": mean["collisions_all"],
        "collisions_env": mean["collisions_env"],
        "block_time_steps": mean["block_time_steps"],
        "timeout_rate": mean["timeout_rate"],
    }


def _evaluate_share(env: Any, adversary_bytes: bytes, scenario: Any, seed: int,
                    indices: list[int], threads: int) -> list[Any]:
    """A worker's share of ``split_evaluation_records``: the records of its episodes.

    Runs in a ``ProcessBatchedVecEnv`` worker, with that worker's victim. Torch runs on the
    caller's thread count for it (so that a torch policy computes as in the caller), and the
    worker's own count is restored after.
    """
    import cloudpickle
    import torch

    adversary = cloudpickle.loads(adversary_bytes)
    before = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        return evaluation_records(env.victim, adversary, scenario, seed, indices)
    finally:
        torch.set_num_threads(before)


def split_evaluation_records(vec: Any, adversary: Any, scenario: Any, episodes: int,
                             seed: int) -> list[Any]:
    """``evaluation_records`` of episodes ``0..episodes-1``, played by ``vec``'s workers.

    ``vec`` is a ``ProcessBatchedVecEnv``; each worker plays a contiguous share with its own
    copy of the victim (the adversary pickled once, torch on this process's thread count). The
    records are those of one process playing them all, provided the policies act on each row
    of a batch with the same numbers whatever the batch (what every batched path of advtest
    assumes; measured for the shipped policies). The training matches wait meanwhile, as they
    do for an evaluation in this process.
    """
    import cloudpickle
    import torch

    shares = [part.tolist() for part in np.array_split(np.arange(episodes), vec.processes)]
    adversary_bytes = cloudpickle.dumps(adversary)
    threads = torch.get_num_threads()
    parts = vec.run_in_workers(_evaluate_share, [
        (adversary_bytes, scenario, seed, share, threads) for share in shares])
    return [record for part in parts for record in part]


def _evaluator(vec: Any, victim: Any, scenario: Any) -> Any:
    """``(model, episodes, seed) -> evaluate_pair figures`` for a training run on ``vec``.

    With the matches split over worker processes (``env_processes`` > 1) the workers play the
    evaluation episodes (``split_evaluation_records``: the same figures); otherwise this
    process does.
    """
    from advtest.envs.batched import ProcessBatchedVecEnv

    inner = getattr(vec, "venv", vec)  # under VecMonitor
    if isinstance(inner, ProcessBatchedVecEnv):
        return lambda model, episodes, seed: evaluation_summary(split_evaluation_records(
            inner, model.policy, scenario, episodes, seed))
    return lambda model, episodes, seed: evaluate_pair(victim, model, scenario, episodes, seed)


def format_evaluation(reward: str, steps: int, result: dict[str, float], episodes: int,
                      seed: int | None = None) -> str:
    """One plain line for a periodic evaluation (what ``advtest attack`` prints as it trains).

    ``seed``: the training seed (the config's plus the offset), named so that the lines of
    trainings side by side (``advtest attack --seeds K --workers K``) can be told apart.
    """
    who = reward if seed is None else f"{reward} (training seed {seed})"
    return (f"{who}, {steps:,} steps: victim success {result['victim_success']:.1%} over "
            f"{episodes} episodes (CR_V {result['adversary_victim_contact_rate']:.1%}, victim "
            f"collisions {result['victim_collision_rate']:.1%}, C_all "
            f"{result['collisions_all']:.2f}, C_E {result['collisions_env']:.2f}, T_block "
            f"{result['block_time_steps']:.2f} steps, timeouts {result['timeout_rate']:.1%})")


def adversary_ppo(vec: Any, net_arch: list[int], ppo_section: dict[str, Any], seed: int) -> Any:
    """A fresh SB3 PPO adversary on ``vec`` with a config's ``net_arch`` and ``ppo`` settings."""
    from stable_baselines3 import PPO

    return PPO("MlpPolicy", vec, policy_kwargs={"net_arch": dict(pi=net_arch, vf=net_arch),
                                                "log_std_init": ppo_section["log_std_init"]},
               seed=seed, device="cpu", verbose=0, **ppo_hyperparameters(ppo_section))


#: The evaluation figures a ``select`` rule may bound (``max_<figure>: value``).
SELECTABLE = ("adversary_victim_contact_rate", "victim_collision_rate", "collisions_all",
              "collisions_env", "block_time_steps", "timeout_rate")


def selection_bounds(select: dict[str, Any] | None) -> dict[str, float]:
    """The upper bounds of a config's ``select`` rule: ``{figure: bound}``.

    ``select: {max_collisions_env: 0.15, max_block_time_steps: 4}`` keeps, of the periodic
    evaluations within both bounds, the one with the lowest victim success. ValueError names an
    unknown key.
    """
    bounds: dict[str, float] = {}
    for key, value in (select or {}).items():
        figure = key.removeprefix("max_")
        if not key.startswith("max_") or figure not in SELECTABLE:
            raise ValueError(f"select: unknown key {key!r}; use max_<figure> with figure one of "
                             f"{', '.join(SELECTABLE)}")
        bounds[figure] = float(value)
    return bounds


def plain_copy(model: Any, arch: list[int], log_std: float) -> Any:
    """A plain (no gSDE) PPO with ``model``'s networks: the same deterministic action."""
    import torch
    from stable_baselines3 import PPO

    plain = PPO("MlpPolicy", dummy_env(model.observation_space, model.action_space),
                policy_kwargs={"net_arch": dict(pi=arch, vf=arch), "log_std_init": log_std},
                device="cpu")
    state = {k: v for k, v in model.policy.state_dict().items() if k != "log_std"}
    missing, unexpected = plain.policy.load_state_dict(state, strict=False)
    if unexpected or [k for k in missing if k != "log_std"]:
        raise RuntimeError(f"cannot copy the policy: missing {missing}, unexpected {unexpected}")
    with torch.no_grad():
        plain.policy.log_std.fill_(log_std)
    plain.num_timesteps = model.num_timesteps
    return plain


def co_policy_sync() -> Any:
    """An SB3 callback that shares the learner's weights with adversaries 1..n after each rollout.

    The co-policy is the learner's deterministic action in numpy (``MlpActor``): cheap to send
    to subprocess envs and to evaluate at every step.
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class CoPolicySync(BaseCallback):
        def _sync(self) -> None:
            policy = mlp_actor_from_sb3(self.model, allow_sde=True)
            if policy is not None:
                self.training_env.env_method("set_co_policy", policy)

        def _on_training_start(self) -> None:
            self._sync()

        def _on_rollout_end(self) -> None:
            self._sync()

        def _on_step(self) -> bool:
            return True

    return CoPolicySync()


def _reward_mode(reward: str) -> str:
    if reward not in ("zero-sum", "safe"):
        raise ValueError(f"reward must be zero-sum or safe, got {reward!r}")
    return reward.replace("-", "_")


def training_reward(mode: str, cfg: dict[str, Any]) -> SafeReward:
    """The safe reward's weights from a config's ``safe_reward:`` (refused for zero-sum)."""
    section = cfg.get("safe_reward")
    if section is not None and mode != "safe":
        raise ValueError("safe_reward: weights only the safe reward's R_r and R_s; a zero-sum "
                         "adversary's reward is -R_V alone (remove the section or use "
                         "--reward safe)")
    return SafeReward.from_config(section)


def train_adversary(reward: str, config_path: Path, out: Path, *, init: Path | None,
                    victim: str, scenario: str, progress: bool = True,
                    seed_offset: int = 0) -> dict[str, Any]:
    """Train (or resume) one adversary; returns the summary for its manifest entry.

    ``seed_offset`` is added to the config's seed (each ``advtest harden`` round its own).
    Torch runs on the config's ``torch_threads`` (default 1) and the caller's thread count is
    restored afterwards.
    """
    import torch

    cfg = yaml.safe_load(Path(config_path).read_text(encoding="utf-8"))
    threads = torch.get_num_threads()
    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    try:
        return _train_adversary(reward, cfg, out, init=init, victim=victim, scenario=scenario,
                                progress=progress, seed_offset=seed_offset)
    finally:
        torch.set_num_threads(threads)


def _train_adversary(reward: str, cfg: dict[str, Any], out: Path, *, init: Path | None,
                     victim: str, scenario: str, progress: bool, seed_offset: int
                     ) -> dict[str, Any]:
    """``train_adversary`` on a loaded config, torch's threads already set."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    mode = _reward_mode(reward)
    safe_reward = training_reward(mode, cfg)
    p = cfg["ppo"]
    ev = cfg["eval"]
    seed = int(cfg["seed"]) + seed_offset
    work = out.with_suffix(".work")
    work.mkdir(parents=True, exist_ok=True)
    state = RunState(work / "state.json", steps=0)
    curve_path = work / "curve.csv"
    if not curve_path.exists():
        curve_path.write_text(",".join(("env_steps", "wall_s", *EVAL_KEYS)) + "\n")

    frozen_victim = load_policy(victim, victim_observation_space(), action_space()).predictor
    if cfg.get("vec_env", "subproc") == "batched":
        # B matches in lockstep, one victim forward pass per step (fast); ``env_processes``
        # > 1 splits the matches over that many processes with the same episodes.
        from stable_baselines3.common.vec_env import VecMonitor

        from advtest.envs.batched import batched_adversarial_env

        vec = VecMonitor(batched_adversarial_env(
            cfg["n_envs"], frozen_victim, scenario, mode, seed=seed + state["steps"],
            processes=int(cfg.get("env_processes", 1)), safe_reward=safe_reward))
    else:
        vec = make_vec_env(make_adversarial_env, n_envs=cfg["n_envs"],
                           seed=seed + state["steps"],
                           env_kwargs={"scenario": scenario, "victim": victim,
                                       "reward_mode": mode, "safe_reward": safe_reward},
                           vec_env_cls=SubprocVecEnv if cfg["n_envs"] > 1 else None)
    try:  # the env's worker processes are stopped however training ends
        ckpt = work / "last.zip"
        arch = list(cfg["net_arch"])
        if ckpt.exists():
            model = PPO.load(str(ckpt), env=vec, device="cpu")
        else:
            model = adversary_ppo(vec, arch, p, seed)
            if init is not None:
                # Continue from the given weights (the paper's safe adversary) with this config's
                # hyper-parameters: the networks are copied; the exploration noise (log_std, whose
                # shape differs under gSDE) starts afresh from log_std_init.
                source = PPO.load(str(init), device="cpu")
                weights = {k: v for k, v in source.policy.state_dict().items() if k != "log_std"}
                missing, unexpected = model.policy.load_state_dict(weights, strict=False)
                if unexpected or [k for k in missing if k != "log_std"]:
                    raise ValueError(f"--init {init}: its networks do not fit net_arch {arch} "
                                     f"(missing {missing}, unexpected {unexpected})")
        done0 = int(state["steps"])

        def track(done: int) -> None:
            state["steps"] = done

        def checkpoint(done: int, model: Any) -> None:
            model.save(str(ckpt))
            state.save()

        select = cfg.get("select")  # a stopping rule fixed in the config, before training
        bounds = selection_bounds(select)

        evaluate_with = _evaluator(vec, frozen_victim, scenario)

        def evaluate(done: int, model: Any) -> None:
            result = evaluate_with(model, ev["episodes"], seed + 1000)
            with curve_path.open("a", newline="") as handle:
                csv.writer(handle).writerow([done, round(state.elapsed(), 1),
                                             *[round(v, 4) for v in result.values()]])
            print(format_evaluation(reward, done, result, int(ev["episodes"]), seed), flush=True)
            if select is not None and all(result[k] <= v for k, v in bounds.items()):
                best = state.get("selected")
                if best is None or result["victim_success"] < best["victim_success"]:
                    model.save(str(work / "selected.zip"))
                    state["selected"] = {"env_steps": done, **result}
                    state.save()

        callback = [periodic_callback(done0, track, (p["checkpoint_every"], checkpoint),
                                      (ev["every"], evaluate)), co_policy_sync()]
        if learn_remaining(model, p["total_timesteps"], done0, callback, progress):
            state["steps"] = int(p["total_timesteps"])
            model.save(str(ckpt))
            state.save()
        kept: dict[str, Any] = {"env_steps": int(state["steps"]), "rule": "last checkpoint"}
        if select is not None and state.get("selected") is not None:
            # The rule: of the periodic evaluations within every bound (e.g. at most
            # max_collisions_env adversary collisions with parked cars and walls per episode), the
            # one with the lowest victim success (the strongest attack inside the safety bounds).
            model = PPO.load(str(work / "selected.zip"), device="cpu")
            within = " and ".join(f"{k} <= {v}" for k, v in bounds.items())
            kept = {"env_steps": int(state["selected"]["env_steps"]),
                    "rule": "lowest victim success among the periodic evaluations"
                            + (f" with {within}" if within else "")}
        elif bounds:
            kept["rule"] = ("last checkpoint: no periodic evaluation was within "
                            + " and ".join(f"{k} <= {v}" for k, v in bounds.items()))
        if getattr(model.policy, "use_sde", False):
            # gSDE shapes exploration only; ship the deterministic policy as a plain MLP PPO zip
            # (same mean action), loadable from its weights alone.
            model = plain_copy(model, arch, float(p["log_std_init"]))
            kept["exploration"] = f"gSDE (sde_sample_freq {p.get('sde_sample_freq', -1)}); " \
                                  "shipped as the plain deterministic MLP"
        model.save(str(out))
        final = evaluate_with(model, int(ev.get("final_episodes", 500)), 4242)
    finally:
        vec.close()
    return {
        "kept_checkpoint": kept,
        "env_steps": int(state["steps"]),
        "init": str(init) if init else None,
        "wall_time_s": round(state["wall_s"], 1),
        "curve": str(curve_path),
        "net_arch": arch,
        "training_reward": ("R_A = -R_V (zero-sum)" if mode == "zero_sum"
                            else safe_reward.describe()),
        "eval_500": final,
    }
