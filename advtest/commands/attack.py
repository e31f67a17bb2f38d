"""``advtest attack``: train (or reuse from the cache) adversaries against this victim here.

The engine (cache key, training, campaigns) is :mod:`advtest.attack`; this prints the result.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from advtest.attack import attack, attack_campaign


def attack_command(scenario: str, victim: str, reward: str, *, config: Path | None,
                   steps: int | None, seed: int, cache: Path | None, progress: bool,
                   seeds: int = 1, backend: str = "local", address: str | None = None,
                   workers: int = 1) -> int:
    """``advtest attack``: print the cached adversary's path and its evaluation."""
    if seeds > 1 or backend != "local":
        campaign = attack_campaign(scenario, victim, reward, seeds=seeds, config=config,
                                   steps=steps, cache=cache, backend=backend, address=address,
                                   workers=workers)
        i = campaign.attacks.index(campaign.best)
        print(f"{campaign.best.path} (strongest of {seeds}: victim success "
              f"{campaign.held_out_success[i]:.1%} on held-out episodes)")
        return 0
    result = attack(scenario, victim, reward, config=config, steps=steps, seed=seed,
                    cache=cache, progress=progress)
    evaluation = result.meta.get("eval_500", {})
    success = evaluation.get("victim_success")
    figure = f", victim success {success:.1%} in its evaluation" if success is not None else ""
    print(f"{result.path} ({'cached' if result.cached else 'trained'}{figure})")
    kept = result.meta.get("kept_checkpoint") or {}
    if kept.get("rule") and kept.get("env_steps") is not None:
        # Which checkpoint the config's rule kept: a periodic evaluation's, or the last.
        print(f"kept the checkpoint at {int(kept['env_steps']):,} steps: {kept['rule']}")
    return 0


def from_args(args: argparse.Namespace) -> int:
    """``advtest attack SCENARIO ...``."""
    return attack_command(args.scenario, args.victim, args.reward, config=args.config,
                          steps=args.steps, seed=args.seed, cache=args.cache,
                          progress=not args.no_progress, seeds=args.seeds,
                          backend=args.backend, address=args.address, workers=args.workers)
