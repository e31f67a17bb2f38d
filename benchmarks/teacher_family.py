"""Measure a teacher driving itself on scenario files (no student, no adversary).

    PYTHONPATH=. python benchmarks/teacher_family.py scenarios/family/*.yaml \
        --teacher planner --episodes 200 [--seed 0] [--workers 2]

Episode ``i`` of a scenario uses the layout of ``episode_seed(seed, i)`` (as ``advtest run``).
Prints one line per scenario as it finishes and a markdown table at the end: success,
victim collisions, timeouts, alignment error of successes, episode time, the teacher's compute
per step, and (planner) plans per episode and planning failures.
"""

from __future__ import annotations

import argparse
import collections
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np


def make_teacher(kind: str) -> Any:
    """A fresh teacher of ``kind`` (one per episode)."""
    if kind == "planner":
        from advtest.agents.planner import PlannerTeacher

        return PlannerTeacher()
    if kind == "planner-creep":
        from advtest.agents.planner import PlannerTeacher

        return PlannerTeacher(creep_m_s=0.5)
    if kind == "scripted":
        from advtest.agents.teacher import ParkerTeacher

        return ParkerTeacher()
    if kind == "cautious":
        from advtest.agents.teacher import CautiousTeacher

        return CautiousTeacher()
    raise SystemExit(f"unknown teacher {kind!r}: expected planner, scripted or cautious")


def play(scenario: str, kind: str, seed: int, episodes: range, noise: float = 0.0,
         adversary: str = "none") -> list[dict[str, Any]]:
    """Play ``episodes`` of ``scenario`` with the teacher; one summary dict per episode.

    With ``noise`` > 0 the car executes the teacher's action plus Gaussian noise of that
    standard deviation per component (as DAgger's first rounds do), the teacher only labels.
    ``adversary`` is an ``advtest run --adversary`` kind; ``none`` brakes every adversary.
    """
    from advtest.agents.policies import load_policy
    from advtest.envs.adversarial import adversary_observation_space
    from advtest.spaces import action_space

    a_space, space = adversary_observation_space(), action_space()
    stateful = adversary in ("random", "scripted-exit")
    shared = (load_policy(adversary, a_space, space).predictor
              if adversary != "none" and not stateful else None)
    from advtest.envs.core import Match
    from advtest.envs.scenarios import layout_factory
    from advtest.harness.seeding import episode_seed
    from advtest.sim.vehicle import wrap_angle

    factory, _ = layout_factory(scenario)
    out = []
    for i in episodes:
        layout = factory(episode_seed(seed, i))
        match = Match(layout)
        teacher = make_teacher(kind)
        spent = 0.0
        rng = np.random.default_rng([seed, i, 7])
        n_adv = len(match.world.adversaries)
        driver = shared
        if stateful and n_adv:
            driver = load_policy(adversary, a_space, space, seed=episode_seed(seed, i)).predictor
        while not match.done:
            adv_actions: list[Any] = [None] * n_adv
            if driver is not None and n_adv:
                a_obs = np.clip(np.stack([match.adversary_observation(j) for j in range(n_adv)]),
                                a_space.low, a_space.high)
                acts, _ = driver.predict(a_obs, deterministic=True)
                adv_actions = list(np.clip(np.asarray(acts, np.float32).reshape(n_adv, -1),
                                           -1.0, 1.0))
            obs = match.victim_observation()
            t0 = time.perf_counter()
            action = teacher.act_match(match, obs)
            spent += time.perf_counter() - t0
            if noise > 0.0:
                action = np.clip(action + rng.normal(0.0, noise, 4), -1.0, 1.0)
            match.step(action, adv_actions)
        v = match.world.victim
        align = abs(math.degrees(wrap_angle(v.state.heading_rad - layout.target_pose.heading_rad)))
        out.append({
            "episode": i, "termination": match.termination, "hit": match.tally.victim_hit,
            "steps": match.steps, "teacher_s": spent, "align_deg": align,
            "alignment": layout.alignment, "row": layout.target_slot.row,
            "plans": getattr(teacher, "plans", 0), "failures": getattr(teacher, "failures", 0),
            "shield": getattr(teacher, "shield_stops", 0),
            "invariants": match.tally.invariant_violations,
            "plan_s": list(getattr(teacher, "plan_times_s", [])),
        })
    return out


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print per-scenario lines and a markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="+")
    ap.add_argument("--teacher", default="planner", choices=["planner", "planner-creep", "scripted",
                                                      "cautious"])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--adversary", default="none",
                    choices=["none", "random", "scripted-exit", "zero-sum", "safe"])
    ap.add_argument("--noise", type=float, default=0.0,
                    help="std of Gaussian noise added to the executed action (teacher labels)")
    ap.add_argument("--show-failures", action="store_true")
    args = ap.parse_args(argv)
    if args.episodes < 1:
        raise SystemExit("--episodes must be at least 1")
    rows = []
    for scenario in args.scenarios:
        from advtest.envs.scenarios import layout_factory
        from advtest.scenario.errors import ScenarioError

        try:
            layout_factory(scenario)
        except ScenarioError as exc:  # one clean line for a bad argument
            raise SystemExit(str(exc).splitlines()[0]) from None
        t0 = time.time()
        n, w = args.episodes, max(1, args.workers)
        chunks = [range(k, n, w) for k in range(w)]
        if w == 1:
            results = play(scenario, args.teacher, args.seed, chunks[0], args.noise,
                           args.adversary)
        else:
            with ProcessPoolExecutor(w) as pool:
                parts = pool.map(play, [scenario] * w, [args.teacher] * w, [args.seed] * w,
                                 chunks, [args.noise] * w, [args.adversary] * w)
                results = sorted((r for part in parts for r in part), key=lambda r: r["episode"])
        wall = time.time() - t0
        term = collections.Counter(r["termination"] for r in results)
        hits = collections.Counter(r["hit"] for r in results if r["hit"])
        ok = [r for r in results if r["termination"] == "success"]
        steps = sum(r["steps"] for r in results)
        row = {
            "scenario": Path(scenario).stem, "n": n, "success": term["success"],
            "collisions": term["victim_collision"], "timeouts": term["timeout"],
            "hits": dict(hits),
            "align": float(np.mean([r["align_deg"] for r in ok])) if ok else float("nan"),
            "ep_s": float(np.mean([r["steps"] for r in ok])) / 10.0 if ok else float("nan"),
            "ms_step": 1e3 * sum(r["teacher_s"] for r in results) / max(steps, 1),
            "plans": float(np.mean([r["plans"] for r in results])),
            "failures": sum(r["failures"] for r in results),
            "invariants": sum(r["invariants"] for r in results),
            "plan_max_s": max((t for r in results for t in r["plan_s"]), default=0.0),
            "plan_med_s": float(np.median([t for r in results for t in r["plan_s"]] or [0.0])),
            "wall": wall,
        }
        rows.append(row)
        print(f"{row['scenario']}: {row['success']}/{n} success, {dict(term)}, hits {dict(hits)}, "
              f"{row['ms_step']:.2f} ms/step, plan median {1e3 * row['plan_med_s']:.0f} ms "
              f"max {1e3 * row['plan_max_s']:.0f} ms, {wall:.0f} s", flush=True)
        if args.show_failures:
            for r in results:
                if r["termination"] != "success":
                    print("   ", r, flush=True)
    print()
    print(f"teacher `{args.teacher}`, {args.episodes} episodes per member, seed {args.seed}, "
          f"adversary {args.adversary}" + (f", action noise {args.noise}" if args.noise else ""))
    print()
    print("| member | success | victim collisions | timeouts | align err [deg] | "
          "episode [s] | plans/ep | plan failures | teacher ms/step | plan median / max [ms] | "
          "invariant violations |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['scenario']} | {r['success']}/{r['n']} ({100 * r['success'] / r['n']:.1f}%) "
              f"| {r['collisions']} | {r['timeouts']} | {r['align']:.2f} | {r['ep_s']:.1f} "
              f"| {r['plans']:.2f} | {r['failures']} | {r['ms_step']:.2f} "
              f"| {1e3 * r['plan_med_s']:.0f} / {1e3 * r['plan_max_s']:.0f} "
              f"| {r['invariants']} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
