"""``advtest attack``: adversaries trained against exactly this victim in exactly this scenario.

A shipped adversary attacks the victim it was trained against; against any other victim, or in
another scenario, it is a *transfer* attack, and a weak one. ``attack`` trains a fresh adversary
against the given victim in the given scenario and keeps it in a content-addressed cache:
    key = sha256(victim sha256, scenario sha256, reward, training config, advtest version,
                 env version, seed)

so that a second request with the same inputs reuses it. The cache folder is ``--cache DIR``, else
``$ADVTEST_CACHE``, else ``$XDG_CACHE_HOME/advtest`` (``~/.cache/advtest``). Each entry is a
folder ``attacks/<key>/`` holding ``adversary.zip``, ``config.yaml`` (the exact config trained)
and ``meta.json`` (inputs, budget, evaluation, the zip's sha256); training artefacts (checkpoints,
curve) stay inside it. A lock file serialises two processes asking for the same key.

The ``safe`` reward follows the paper: it continues from the zero-sum adversary of the same
victim and scenario (trained first, or taken from the cache).

Elsewhere, the adversary spelling ``trained:zero-sum`` / ``trained:safe`` (``advtest run``,
``expect:`` sections, the pytest fixture) means "an adversary trained against the victim under
test in this scenario", resolved here. ``ADVTEST_ATTACK_CONFIG`` and ``ADVTEST_ATTACK_STEPS`` set
the training config and budget where no argument can be passed (pytest gates, CI).
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import json
import os
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from advtest import __version__
from advtest.paths import config_path, configs_dir, resolve_scenario

# Imported inside the functions: agents.policies (numpy), the scenario loader (pydantic),
# advtest.spaces (gymnasium), torch, ray and the trainer, so that `advtest run --adversary
# trained:...` with a cached adversary, and the pytest plugin, train nothing and load little;
# `advtest.train.adversary.train_adversary` is also looked up at call time (tests replace it).

#: The adversary spelling that asks for a victim-specific adversary.
TRAINED_PREFIX = "trained:"
REWARDS = ("zero-sum", "safe")


def default_cache() -> Path:
    """The cache folder: ``$ADVTEST_CACHE``, else ``$XDG_CACHE_HOME/advtest``, else ~/.cache."""
    if os.environ.get("ADVTEST_CACHE"):
        return Path(os.environ["ADVTEST_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "advtest"


def default_config(reward: str) -> Path:
    """The shipped attack recipe of a reward kind.

    ``configs/attack_<reward>.yaml`` where advtest ships one (both kinds: the shipped
    adversary's config with its samples gathered for throughput), else the shipped adversary's
    own ``configs/adversary_<reward>.yaml``. Which of the two is decided by the shipped configs
    alone, not by a ``configs/`` folder where advtest happens to run.
    """
    stem = reward.replace("-", "_")
    recipe = f"attack_{stem}.yaml"
    return config_path(recipe if (configs_dir() / recipe).is_file() else f"adversary_{stem}.yaml")


def parse_trained(adversary: str) -> str | None:
    """The reward of a ``trained:<reward>`` spelling, None for any other adversary."""
    if not adversary.startswith(TRAINED_PREFIX):
        return None
    reward = adversary[len(TRAINED_PREFIX):]
    if reward not in REWARDS:
        raise ValueError(f"adversary {adversary!r}: after {TRAINED_PREFIX!r} expected one of "
                         f"{', '.join(REWARDS)}")
    return reward


@dataclass
class Attack:
    """A cached adversary and how it was made."""

    path: Path
    key: str
    cached: bool
    meta: dict[str, Any]


def _sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def victim_sha256(victim: str) -> str:
    """The sha256 that identifies a victim: its policy file's, or the scripted parker's code."""
    from advtest.agents.policies import builtin_sha256, sha256_of, shipped_policy_path

    if victim == "scripted":  # code, not weights: keyed by the advtest version
        return builtin_sha256(victim)
    path = Path(victim)
    if not victim.endswith(".zip"):
        path = shipped_policy_path(victim)
    if not path.is_file():
        raise ValueError(f"victim {victim!r}: no policy file at {path} (attack needs a policy "
                         "file to key the cache by its sha256)")
    return sha256_of(path)


def attack_config(reward: str, config: Path | None, steps: int | None) -> dict[str, Any]:
    """The training config: the shipped one for the reward (or ``config``), ``steps`` applied."""
    path = config or default_config(reward)
    cfg = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    if steps is not None:
        cfg["ppo"]["total_timesteps"] = int(steps)
        every = max(1000, int(steps) // 4)
        cfg["ppo"]["checkpoint_every"] = min(int(cfg["ppo"]["checkpoint_every"]), every)
        cfg["eval"]["every"] = min(int(cfg["eval"]["every"]), every)
        cfg["eval"]["episodes"] = min(int(cfg["eval"]["episodes"]), 64)
        cfg["eval"]["final_episodes"] = min(int(cfg["eval"].get("final_episodes", 500)), 128)
    return cfg


def attack_key(*, victim_sha256: str, scenario_sha256: str, reward: str, cfg: dict[str, Any],
               seed: int) -> str:
    """The cache key of an attack (hex sha256 of its canonical inputs)."""
    from advtest.spaces import ENV_VERSION

    payload = json.dumps({"victim": victim_sha256, "scenario": scenario_sha256,
                          "reward": reward, "config": cfg, "advtest": __version__,
                          "env_version": ENV_VERSION, "seed": seed}, sort_keys=True)
    return _sha256_bytes(payload.encode())


@contextlib.contextmanager
def _locked(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def attack(scenario: str, victim: str, reward: str, *, config: Path | None = None,
           steps: int | None = None, seed: int = 0, cache: Path | None = None,
           progress: bool = True, log: Any = print) -> Attack:
    """Train (or fetch from the cache) an adversary against ``victim`` in ``scenario``.

    Args:
        scenario: Scenario file or shipped stem.
        victim: Victim policy kind or zip path (the adversary trains against its weights).
        reward: ``zero-sum`` or ``safe`` (safe continues from the zero-sum attack).
        config: Training config (default the shipped recipe, ``default_config(reward)``).
        steps: Override the config's PPO step budget.
        seed: Added to the config's seed; part of the key.
        cache: Cache folder (default ``default_cache()``).
        progress: Progress bar while training.
        log: Where one-line status messages go.
    """
    if reward not in REWARDS:
        raise ValueError(f"reward must be one of {', '.join(REWARDS)}, got {reward!r}")
    # Budget overrides for callers that cannot pass arguments (pytest gates, CI): a config
    # file and/or a step count from the environment.
    if config is None and os.environ.get("ADVTEST_ATTACK_CONFIG"):
        config = Path(os.environ["ADVTEST_ATTACK_CONFIG"])
    if steps is None and os.environ.get("ADVTEST_ATTACK_STEPS"):
        steps = int(os.environ["ADVTEST_ATTACK_STEPS"])
    from advtest.scenario.loader import load_scenario

    scenario_path = resolve_scenario(scenario)
    spec = load_scenario(scenario_path)
    if not spec.adversaries:
        raise ValueError(f"scenario {scenario!r} has no adversary to train")
    cache = cache or default_cache()
    cfg = attack_config(reward, config, steps)
    v_sha = victim_sha256(victim)
    s_sha = spec.sha256 or _sha256_bytes(Path(scenario_path).read_bytes())
    key = attack_key(victim_sha256=v_sha, scenario_sha256=s_sha, reward=reward, cfg=cfg,
                     seed=seed)
    folder = cache / "attacks" / key
    zip_path, meta_path = folder / "adversary.zip", folder / "meta.json"
    with _locked(cache / "attacks" / f"{key}.lock"):
        if zip_path.is_file() and meta_path.is_file():
            meta = json.loads(meta_path.read_text(encoding="utf-8"))
            from advtest.agents.policies import sha256_of

            if sha256_of(zip_path) == meta.get("sha256"):
                log(f"attack: cached {reward} adversary for this victim and scenario "
                    f"({folder})")
                return Attack(zip_path, key, True, meta)
            log(f"attack: cache entry {folder} does not match its sha256; retraining")
        init = None
        if reward == "safe":
            base = attack(scenario, victim, "zero-sum", steps=steps, seed=seed, cache=cache,
                          progress=progress, log=log)
            init = base.path
        folder.mkdir(parents=True, exist_ok=True)
        config_file = folder / "config.yaml"
        cfg_to_train = dict(cfg)
        cfg_to_train["seed"] = int(cfg["seed"]) + seed
        config_file.write_text(yaml.safe_dump(cfg_to_train, sort_keys=False), encoding="utf-8")
        log(f"attack: training a {reward} adversary against {victim} in {spec.name} "
            f"({cfg['ppo']['total_timesteps']} PPO steps) into {folder}")
        from advtest.train.adversary import train_adversary

        t0 = time.monotonic()
        summary = train_adversary(reward, config_file, zip_path, init=init, victim=victim,
                                  scenario=str(scenario_path), progress=progress)
        from advtest.agents.policies import sha256_of
        from advtest.spaces import ENV_VERSION

        meta = {
            "key": key, "reward": reward, "victim": victim, "victim_sha256": v_sha,
            "scenario": spec.name, "scenario_path": str(scenario_path),
            "scenario_sha256": s_sha, "seed": seed, "init": str(init) if init else None,
            "advtest_version": __version__, "env_version": ENV_VERSION,
            "wall_time_s": round(time.monotonic() - t0, 1), "sha256": sha256_of(zip_path),
            **{k: v for k, v in summary.items() if k != "curve"},
        }
        meta_path.write_text(json.dumps(meta, indent=1, default=str), encoding="utf-8")
        return Attack(zip_path, key, False, meta)


@dataclass
class Campaign:
    """Several adversaries trained against one victim, and the strongest on held-out seeds."""

    attacks: list[Attack]
    held_out_success: list[float]
    best: Attack


def _attack_task(scenario: str, victim: str, reward: str, config: str | None, steps: int | None,
                 seed: int, cache: str) -> tuple[str, str, bool, dict[str, Any]]:
    """One attack, as a picklable task for a process pool or a Ray worker."""
    import torch

    torch.set_num_threads(1)
    result = attack(scenario, victim, reward, config=Path(config) if config else None,
                    steps=steps, seed=seed, cache=Path(cache), progress=False,
                    log=lambda *_: None)
    return str(result.path), result.key, result.cached, result.meta


def attack_campaign(scenario: str, victim: str, reward: str, *, seeds: int,
                    config: Path | None = None, steps: int | None = None, cache: Path | None = None,
                    backend: str = "local", address: str | None = None, workers: int = 1,
                    held_out_episodes: int = 200, log: Any = print) -> Campaign:
    """Train ``seeds`` adversaries (seeds 0..K-1) and keep the strongest on held-out seeds.

    ``backend="ray"`` runs each training as a Ray task (a local instance pinned to
    127.0.0.1, or the cluster at ``address``/``RAY_ADDRESS``); the cache folder must then be
    shared by the nodes (a network file system) for the results to be reused. The strongest is
    the one with the lowest victim success over ``held_out_episodes`` episodes of seeds no
    training evaluation used (run seed 9_000_017).
    """
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    cache = cache or default_cache()
    args = [(scenario, victim, reward, str(config) if config else None, steps, s, str(cache))
            for s in range(seeds)]
    if backend == "ray":
        import ray

        from advtest.harness.runner import ray_init

        ray_init(address, workers)
        task = ray.remote(num_cpus=1)(_attack_task)
        results = ray.get([task.remote(*a) for a in args])
    elif backend == "local":
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                results = list(pool.map(_attack_task, *zip(*args, strict=True)))
        else:
            results = [_attack_task(*a) for a in args]
    else:
        raise ValueError(f"backend must be local or ray, got {backend!r}")
    attacks = [Attack(Path(p), key, cached, meta) for p, key, cached, meta in results]
    from advtest.agents.policies import load_policy
    from advtest.spaces import action_space, adversary_observation_space, victim_observation_space
    from advtest.train.adversary import evaluate_pair

    frozen = load_policy(victim, victim_observation_space(), action_space()).predictor

    held_out = []
    for a in attacks:
        adversary = load_policy(str(a.path), adversary_observation_space(), action_space())
        result = evaluate_pair(frozen, adversary.predictor, str(resolve_scenario(scenario)),
                               held_out_episodes, 9_000_017)
        held_out.append(result["victim_success"])
        # The config it trained with holds the training seed (the recipe's plus the offset).
        trained = yaml.safe_load((a.path.parent / "config.yaml").read_text(encoding="utf-8"))
        training_seed = int(trained["seed"])
        log(f"attack seed {a.meta.get('seed')} (training seed {training_seed}): victim success "
            f"{result['victim_success']:.1%} on {held_out_episodes} held-out episodes ({a.path})")
    best = attacks[min(range(len(attacks)), key=held_out.__getitem__)]
    return Campaign(attacks, held_out, best)
