"""Physical invariants over many episodes: wall-rammers, random drivers and the shipped kinds.

    python benchmarks/invariant_soak.py --episodes 10000

Plays at least ``--episodes`` episodes split evenly over (victim, adversary, scenario) combinations:
victims ``rammer`` (full throttle, held steering and gear: drives into walls and parked cars),
``random`` (held random actions) and the shipped victim; adversaries ``rammer``, ``random``,
``scripted-exit``, ``zero-sum`` and ``safe``; scenarios ``adjacent_exit`` and
``both_sides_exit``. Prints the episodes and invariant violations (interpenetration beyond 5 cm,
a car's centre outside the lot) per combination and in total; exits 1 on any violation.
"""

from __future__ import annotations

import argparse
import itertools
import sys

import numpy as np

from advtest.agents.policies import load_policy
from advtest.agents.scripted import EpisodeDrivers, HeldRandomDriver, ScriptedExitDriver
from advtest.envs.scenarios import layout_factory
from advtest.harness.lockstep import play_lockstep
from advtest.harness.seeding import episode_seed
from advtest.spaces import (
    action_space,
    adversary_observation_space,
    from_controls,
    victim_observation_space,
)


class Rammer:
    """Full throttle with a steering and gear held per stream for 1.5 s: it hits things."""

    def __init__(self, rng: np.random.Generator, dt_s: float = 0.1) -> None:
        self._rng, self._left, self._steps = rng, 0, max(1, round(1.5 / dt_s))
        self._action = from_controls(1.0, 0.0, 0.0, False)

    def act(self, frame: np.ndarray | None = None) -> np.ndarray:
        if self._left <= 0:
            self._action = from_controls(1.0, 0.0, float(self._rng.choice([-1.0, 0.0, 1.0])),
                                         bool(self._rng.random() < 0.5))
            self._left = self._steps
        self._left -= 1
        return self._action.copy()


class Streams:
    """A batched ``predict`` over per-row driver streams (for the victim side)."""

    def __init__(self, make, seed: int) -> None:
        self._make, self._root, self._drivers = make, np.random.SeedSequence(seed), []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        while len(self._drivers) < len(obs):
            self._drivers.append(self._make(np.random.default_rng(self._root.spawn(1)[0])))
        return np.stack([d.act() for d in self._drivers[:len(obs)]]), None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10000)
    args = parser.parse_args(argv)
    shipped = load_policy("victim", victim_observation_space(), action_space()).predictor
    victims = {"rammer": lambda: Streams(Rammer, 1), "random": lambda: Streams(HeldRandomDriver, 2),
               "shipped": lambda: shipped}

    def adversary(kind: str):
        if kind in ("zero-sum", "safe"):
            return load_policy(kind, adversary_observation_space(), action_space()).predictor
        make = {"rammer": Rammer, "random": HeldRandomDriver,
                "scripted-exit": ScriptedExitDriver}[kind]
        return EpisodeDrivers(make, {})

    combos = list(itertools.product(victims, ("rammer", "random", "scripted-exit", "zero-sum",
                                              "safe"), ("adjacent_exit", "both_sides_exit")))
    per = max(1, -(-args.episodes // len(combos)))  # at least --episodes in all
    total = violations = 0
    for k, (victim, kind, scenario) in enumerate(combos):
        factory, _ = layout_factory(scenario)
        jobs = ((i, factory(episode_seed(1000 + k, i))) for i in range(per))
        bad = n = 0
        for finished in play_lockstep(jobs, victims[victim](), adversary(kind), batch=32):
            n += 1
            bad += finished.match.tally.invariant_violations > 0
        total, violations = total + n, violations + bad
        print(f"{victim:>8} vs {kind:>13} in {scenario:<16} {n:5d} episodes, "
              f"{bad} with invariant violations", flush=True)
    print(f"total: {total} episodes, {violations} with invariant violations")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
