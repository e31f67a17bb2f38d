"""Teacher probe: how candidate DAgger teachers fare when they drive themselves.

The figures behind the choice of ``CautiousTeacher`` (advtest/agents/teacher.py, README
"Hardening"): each teacher drives (no student, no noise) over the same fixed-seed episodes of
``adjacent_exit`` against the shipped safe and zero-sum adversaries, and of ``nominal``.

    python benchmarks/teacher_probe.py [--episodes 100] [--seed 5]

Teachers: ``stand-still`` (brakes for the whole episode: is a waiting victim rammed?),
``parker`` (the scripted parker the shipped victim imitates), ``omniscient`` (stops the moment
any adversary moves, seen or not, and parks 1 s after it has stopped: privileged, its trigger is
not in the victim's observation), ``cautious`` (the shipped teacher).
"""

from __future__ import annotations

import argparse
import functools
from collections import Counter

import numpy as np

from advtest.agents.policies import load_policy
from advtest.agents.teacher import CautiousTeacher, ParkerTeacher
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.parking import action_space
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.train.victim import Condition, collect

BRAKE = np.array([0.0, 1.0, 0.0, 0.0], dtype=np.float32)


class StandStill:
    """Brakes all episode long."""

    def act_match(self, match, observation):  # noqa: D102
        return BRAKE.copy()


class Omniscient(ParkerTeacher):
    """Stops while any adversary moves or moved in the last ``settle_steps`` steps."""

    def __init__(self, settle_steps: int = 10) -> None:
        super().__init__()
        self.settle_steps = settle_steps
        self._quiet = 0

    def act_match(self, match, observation):  # noqa: D102
        moving = any(abs(a.state.speed_m_s) > 0.05 for a in match.world.adversaries)
        self._quiet = 0 if moving else self._quiet + 1
        if match.steps < 5 or self._quiet < self.settle_steps:
            return BRAKE.copy()
        return super().act_match(match, observation)


TEACHERS = {"stand-still": StandStill, "parker": ParkerTeacher, "omniscient": Omniscient,
            "cautious": functools.partial(CautiousTeacher)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args()
    a_space, space = adversary_observation_space(), action_space()
    conditions = {"nominal": ("nominal", None)}
    for kind in ("safe", "zero-sum"):
        conditions[kind] = ("adjacent_exit", load_policy(kind, a_space, space).predictor)
    seeds = [episode_seed(args.seed, i) for i in range(args.episodes)]
    print("| teacher | condition | success | victim collisions | timeouts | episodes |")
    print("|---|---|---|---|---|---|")
    for name, teacher in TEACHERS.items():
        for label, (scenario, adversary) in conditions.items():
            if name == "stand-still" and adversary is None:
                continue
            factory, _ = layout_factory(scenario)
            data, _ = collect(teacher, None, Condition(factory, adversary), seeds,
                              np.zeros(4, np.float32), np.random.default_rng(0), 0.99)
            c = Counter(data.outcomes)
            print(f"| {name} | {label} | {c['success'] / len(seeds):.0%} | "
                  f"{c['victim_collision']} | {c['timeout']} | {len(seeds)} |", flush=True)


if __name__ == "__main__":
    main()
