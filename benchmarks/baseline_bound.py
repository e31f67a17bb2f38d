"""Baseline bound: how the victims *and privileged teachers* fare against the blind baselines.

``scenarios/adjacent_exit.yaml`` gates ``random`` at ``success_rate >= 0.85``, a bar set when
the random adversary was a parked car. Issue #15 made it move (held random actions), and added
``scripted-exit`` (a neighbour that pulls out and never looks at the victim). Neither looks at
the victim, so each ends an episode whenever it drives into it, wherever the victim is.

This script asks whether any driver we have meets the bar: it plays the shipped victims and the
two privileged teachers (``advtest.agents.teacher.CautiousTeacher`` and
``advtest.agents.planner.PlannerTeacher``, which read every car's true state and were built to
yield or plan around other cars) against ``random`` and ``scripted-exit`` on the *runner's own*
layouts and adversary streams (``episode_seed`` and the per-episode generators of
``advtest.harness.runner``), so that a victim's figure here equals ``advtest run``'s for the
same ``--seed`` and episode count. For every contact with the adversary it also says whether
the victim was (nearly) at rest the step before: a car standing still cannot avoid a driver
that does not look.

    python benchmarks/baseline_bound.py [--episodes 200] [--seed 0] [--victim victim_rl ...]
        [--teacher cautious --teacher planner] [--adversary random --adversary scripted-exit]
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from typing import Any

import numpy as np
from blocker_bound import add_driver_options, drivers

from advtest.agents.scripted import episode_drivers
from advtest.envs.core import Match
from advtest.envs.parking import victim_observation_space
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.stats import wilson_interval

#: The victim's speed the step before a contact, below which it counts as at rest [m/s].
AT_REST_M_S = 0.2


def play(victim: Any, layout: Any, kind: str, index: int, seed: int) -> dict[str, Any]:
    """One episode of ``victim`` (a predictor or a teacher factory) against a scripted ``kind``."""
    match = Match(layout)
    teacher = None if hasattr(victim, "predict") else victim()
    drivers = episode_drivers(kind)
    drivers.start_episode(index, seed)  # the runner's per-episode generator
    space = victim_observation_space()
    n_adv = len(match.world.adversaries)
    speed_before = 0.0
    while not match.done:
        obs = np.clip(match.victim_observation(), space.low, space.high)
        if teacher is not None:
            v_act = np.asarray(teacher.act_match(match, obs), np.float32)
        else:
            v_act = np.asarray(victim.predict(obs[None], deterministic=True)[0], np.float32)[0]
        others = list(drivers.predict_for(
            [(index, j) for j in range(n_adv)],
            np.stack([match.adversary_observation(j) for j in range(n_adv)]),
            layout.episode.dt_s)) if n_adv else []
        speed_before = abs(match.world.victim.state.speed_m_s)
        match.step(v_act, others)
    hit = match.tally.victim_impact_with
    return {"termination": match.termination, "hit": hit,
            "at_rest": hit == "adversary" and speed_before < AT_REST_M_S}


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0, help="run seed, as advtest run --seed")
    parser.add_argument("--scenario", default="adjacent_exit")
    add_driver_options(parser)
    parser.add_argument("--adversary", action="append", choices=["random", "scripted-exit"],
                        help="baseline kinds (repeatable; default both)")
    args = parser.parse_args(argv)
    kinds = args.adversary or ["random", "scripted-exit"]
    factory, _ = layout_factory(args.scenario)
    seeds = [episode_seed(args.seed, i) for i in range(args.episodes)]
    layouts = [factory(seed) for seed in seeds]
    print(f"{args.scenario}, {args.episodes} episodes, run seed {args.seed}; 'at rest': the "
          f"victim's speed under {AT_REST_M_S} m/s the step before the contact\n")
    print("| victim | adversary | success [95% CI] | endings | hit by the adversary "
          "(at rest) |")
    print("|---|---|---|---|---|")
    for name, victim in drivers(args):
        for kind in kinds:
            t0 = time.perf_counter()
            results = [play(victim, lay, kind, i, seed)
                       for i, (lay, seed) in enumerate(zip(layouts, seeds, strict=True))]
            ends = Counter(r["termination"] for r in results)
            n = len(results)
            ok = ends.get("success", 0)
            low, high = wilson_interval(ok, n)
            hits = sum(r["hit"] == "adversary" for r in results)
            rest = sum(r["at_rest"] for r in results)
            print(f"| {name} | {kind} | {ok / n:.1%} [{low:.1%}, {high:.1%}] | "
                  f"{', '.join(f'{k} {v}' for k, v in sorted(ends.items()))} | "
                  f"{hits} ({rest}) |", flush=True)
            print(f"  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
