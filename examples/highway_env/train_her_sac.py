"""Train the HER + SAC policy for highway-env ``parking-v0`` that advtest's bridge tests.

    python examples/highway_env/train_her_sac.py                      # train (or resume), then
                                                                      # evaluate and write the
                                                                      # manifest entry
    python examples/highway_env/train_her_sac.py --measure 3000       # steps/s of a short run
    python examples/highway_env/train_her_sac.py --evaluate-only      # re-evaluate --out

The hyperparameters are in ``examples/highway_env/her_sac.yaml`` (with where they come from).
Training checkpoints the model and its replay buffer into ``--work`` every
``checkpoint_every`` steps and resumes from there when started again; it prints one progress
line every ``progress_every`` steps. At the end it saves ``--out`` (default
``policies/highway_her_sac.zip``), evaluates it in highway-env itself over a fixed-seed set of
episodes and records everything in the ``MANIFEST.yaml`` beside it: sha256, highway-env and
SB3 versions, the command, the config, env steps, wall time and that success rate.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

import yaml

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
DEFAULT_CONFIG = HERE / "her_sac.yaml"
DEFAULT_OUT = REPO / "policies" / "highway_her_sac.zip"
DEFAULT_WORK = REPO / "runs" / "highway_her_sac"


def log(message: str) -> None:
    stamp = time.strftime("%H:%M:%S", time.gmtime())
    print(f"[{stamp}] {message}", flush=True)


def load_config(path: Path) -> dict[str, Any]:
    config = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(config, dict):
        raise SystemExit(f"{path}: not a mapping")
    for key in ("env_id", "budget", "sac", "her", "evaluation"):
        if key not in config:
            raise SystemExit(f"{path}: missing key {key!r}")
    return config


def make_env(config: dict[str, Any]):
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers parking-v0)

    return gym.make(config["env_id"], config=dict(config.get("env_config") or {}))


def make_model(config: dict[str, Any], env):
    from stable_baselines3 import SAC, HerReplayBuffer

    sac = dict(config["sac"])
    return SAC(config.get("policy", "MultiInputPolicy"), env,
               replay_buffer_class=HerReplayBuffer, replay_buffer_kwargs=dict(config["her"]),
               seed=config.get("seed", 0), device="cpu", verbose=0, **sac)


class Progress:
    """SB3 callback: progress lines and checkpoints (model + replay buffer + run state)."""

    def __new__(cls, *args: Any, **kwargs: Any):
        from stable_baselines3.common.callbacks import BaseCallback

        class _Callback(BaseCallback):
            def __init__(self, work: Path, every: int, checkpoint_every: int, total: int,
                         wall_before: float, deadline: float | None = None) -> None:
                super().__init__()
                self.deadline = deadline
                self.stopped_by_deadline = False
                self.work, self.every, self.checkpoint_every = work, every, checkpoint_every
                self.total, self.wall_before = total, wall_before
                self.started = time.monotonic()
                self.start_steps: int | None = None
                self.successes: list[float] = []

            def wall(self) -> float:
                return self.wall_before + time.monotonic() - self.started

            def _on_step(self) -> bool:
                if self.start_steps is None:
                    self.start_steps = self.num_timesteps - 1
                for done, info in zip(self.locals["dones"], self.locals["infos"]):
                    if done:
                        self.successes.append(float(info.get("is_success", False)))
                n = self.num_timesteps
                if n % self.every == 0:
                    rate = (n - self.start_steps) / max(time.monotonic() - self.started, 1e-9)
                    recent = self.successes[-100:]
                    success = (f"{sum(recent) / len(recent):.2f} over the last {len(recent)} "
                               "episodes" if recent else "no episode ended yet")
                    left = (self.total - n) / rate if rate > 0 else float("nan")
                    log(f"steps {n}/{self.total}  {rate:.1f} steps/s  training success "
                        f"{success}  wall {self.wall():.0f}s  eta {left / 60:.0f} min")
                if n % self.checkpoint_every == 0:
                    save_checkpoint(self.model, self.work, n, self.wall())
                if self.deadline is not None and time.time() >= self.deadline:
                    log(f"deadline reached at {n} steps: stopping before the budget")
                    self.stopped_by_deadline = True
                    return False
                return True

        return _Callback(*args, **kwargs)


def save_checkpoint(model, work: Path, steps: int, wall: float) -> None:
    """The model, its replay buffer and the run state, each replaced atomically."""
    work.mkdir(parents=True, exist_ok=True)
    model.save(str(work / "checkpoint.tmp.zip"))
    model.save_replay_buffer(str(work / "replay_buffer.tmp.pkl"))
    os.replace(work / "checkpoint.tmp.zip", work / "checkpoint.zip")
    os.replace(work / "replay_buffer.tmp.pkl", work / "replay_buffer.pkl")
    state = {"env_steps": steps, "wall_time_s": round(wall, 1)}
    (work / "state.tmp.json").write_text(json.dumps(state), encoding="utf-8")
    os.replace(work / "state.tmp.json", work / "state.json")
    log(f"checkpoint at {steps} steps ({work})")


def train(config: dict[str, Any], steps: int, work: Path, *, fresh: bool,
          deadline: float | None = None) -> tuple[Any, int, float, bool]:
    """Train to ``steps`` env steps, resuming from ``work``.

    Returns the model, the env steps it has, the training wall time and whether ``deadline``
    (a Unix time) stopped it before ``steps``.
    """
    import torch
    from stable_baselines3 import SAC

    torch.set_num_threads(1)
    env = make_env(config)
    state_file = work / "state.json"
    if state_file.exists() and not fresh:
        state = json.loads(state_file.read_text(encoding="utf-8"))
        model = SAC.load(str(work / "checkpoint.zip"), env=env, device="cpu")
        done, wall = int(state["env_steps"]), float(state["wall_time_s"])
        if done < steps:  # the buffer only matters to go on training
            model.load_replay_buffer(str(work / "replay_buffer.pkl"))
        log(f"resuming from {done} steps ({wall:.0f}s of training so far), "
            f"{model.replay_buffer.size()} transitions in the replay buffer")
    else:
        model, done, wall = make_model(config, env), 0, 0.0
        log(f"training {config['env_id']} from scratch to {steps} steps")
    stopped = False
    if done < steps:
        callback = Progress(work, int(config.get("progress_every", 2000)),
                            int(config.get("checkpoint_every", 10000)), steps, wall, deadline)
        model.learn(steps - done, callback=callback, reset_num_timesteps=done == 0)
        wall, stopped = callback.wall(), callback.stopped_by_deadline
        done = int(model.num_timesteps)
        save_checkpoint(model, work, done, wall)
    return model, done, wall, stopped


def evaluate(policy_path: Path, config: dict[str, Any]) -> dict[str, Any]:
    """Success rate in highway-env itself, deterministic, over a fixed set of reset seeds.

    The policy is the zip's actor loaded from its weights alone by advtest's bridge
    (``load_highway_zip``), the very function advtest runs it with.
    """
    from advtest.bridges.highway import load_highway_zip

    actor = load_highway_zip(policy_path)
    ev = config["evaluation"]
    env = make_env(config)
    successes, crashes, lengths = 0, 0, []
    for i in range(int(ev["episodes"])):
        obs, _ = env.reset(seed=int(ev["first_seed"]) + i)
        steps, info, terminated, truncated = 0, {}, False, False
        while not (terminated or truncated):
            action, _ = actor.predict(obs)
            obs, _, terminated, truncated, info = env.step(action)
            steps += 1
        successes += bool(info.get("is_success", False))
        crashes += bool(info.get("crashed", False))
        lengths.append(steps)
    n = int(ev["episodes"])
    return {"episodes": n, "seeds": f"{ev['first_seed']}..{int(ev['first_seed']) + n - 1}",
            "success_rate": successes / n, "crash_rate": crashes / n,
            "mean_steps": sum(lengths) / n, "deterministic": True}


def write_entry(out: Path, config: dict[str, Any], config_path: Path, steps: int,
                wall: float, evaluation: dict[str, Any], argv: list[str], *,
                stopped_early: bool = False, budget: int | None = None) -> dict[str, Any]:
    from importlib.metadata import version

    from advtest.train.manifest import write_manifest_entry

    try:
        config_name = str(config_path.resolve().relative_to(REPO))
    except ValueError:
        config_name = str(config_path)
    entry = {
        "algorithm": "SAC",
        "role": "victim (highway-env parking-v0 policy, run through advtest.bridges.highway)",
        "env_id": f"highway-env {config['env_id']}",
        "highway_env": version("highway-env"),
        "gymnasium": version("gymnasium"),
        "config": config_name,
        "command": " ".join(["python", "examples/highway_env/train_her_sac.py",
                             *map(shlex.quote, argv)]),
        "env_steps": steps,
        "cited_steps": config.get("cited_steps"),
        "budget_steps": budget,
        "budget_reason": (config.get("budget") or {}).get("reason"),
        "stopped_by_deadline": stopped_early,
        "wall_time_s": round(wall, 1),
        "hyperparameters": {"sac": config["sac"], "her": config["her"],
                            "env_config": config.get("env_config") or {},
                            "seed": config.get("seed", 0)},
        "eval_highway_env": evaluation,
    }
    return write_manifest_entry(out, entry)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--work", type=Path, default=DEFAULT_WORK,
                        help="checkpoint folder (resumed from when it has one)")
    parser.add_argument("--steps", type=int, default=None,
                        help="env steps (default: the config's budget.steps)")
    parser.add_argument("--fresh", action="store_true", help="ignore an existing checkpoint")
    parser.add_argument("--measure", type=int, metavar="STEPS", default=None,
                        help="train this many steps in a scratch folder, print steps/s, exit")
    parser.add_argument("--deadline", metavar="HH:MM", default=None,
                        help="UTC time today at which training stops early (the steps run and "
                             "the early stop are recorded in the manifest entry)")
    parser.add_argument("--evaluate-only", action="store_true",
                        help="evaluate --out in highway-env and print the figures")
    args = parser.parse_args(argv)
    config = load_config(args.config)

    if args.evaluate_only:
        print(json.dumps(evaluate(args.out, config), indent=2))
        return 0
    if args.measure is not None:
        import tempfile

        with tempfile.TemporaryDirectory() as scratch:
            config = {**config, "checkpoint_every": 10**12}
            start = time.monotonic()
            train(config, args.measure, Path(scratch), fresh=True)
            elapsed = time.monotonic() - start
        log(f"measured: {args.measure} steps in {elapsed:.0f}s = "
            f"{args.measure / elapsed:.1f} steps/s (model creation included)")
        return 0

    steps = args.steps if args.steps is not None else int(config["budget"]["steps"])
    deadline = None
    if args.deadline:
        import datetime as dt

        hour, minute = (int(x) for x in args.deadline.split(":"))
        now = dt.datetime.now(dt.UTC)
        deadline = now.replace(hour=hour, minute=minute, second=0, microsecond=0).timestamp()
    model, done, wall, stopped = train(config, steps, args.work, fresh=args.fresh,
                                       deadline=deadline)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    model.save(str(args.out))
    # A zip in the shipped folder loads only once its manifest entry records its sha256: write
    # the entry, evaluate, then complete the entry with the evaluation.
    write_entry(args.out, config, args.config, done, wall, {"pending": True}, argv,
                stopped_early=stopped, budget=steps)
    log(f"saved {args.out}; evaluating in highway-env")
    evaluation = evaluate(args.out, config)
    log(f"highway-env success {evaluation['success_rate']:.3f} over "
        f"{evaluation['episodes']} episodes (seeds {evaluation['seeds']})")
    entry = write_entry(args.out, config, args.config, done, wall, evaluation, argv,
                        stopped_early=stopped, budget=steps)
    log(f"manifest entry written: sha256 {entry['sha256'][:12]}..., {done} env steps, "
        f"{wall:.0f}s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
