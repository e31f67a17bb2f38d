"""Blocker bound: what any victim can get against a zero-sum adversary that blocks the target.

Issue #15 asks the hardened victim for >= 70% success against a fresh zero-sum adversary in
``adjacent_exit``. A zero-sum adversary (R_A = -R_V, no safety term) is free to do what this
script's ``Blocker`` does: plan a path (the planning teacher's hybrid A*,
``advtest.agents.planner``) from its slot to a pose across the mouth of the target slot (its long
side along the slot line, 0.3 m off it, covering the slot's whole width), drive it, and brake
there until the episode ends. It never looks at the victim; where the victim is in its way, it
drives into it.

A victim can then succeed only by parking before the blocker is in place: once the mouth is
covered, entering the slot means a contact, and a contact ends the episode as a failure. So the
success against the blocker bounds what a zero-sum adversary can leave *any* victim, and the time
the blocker needs (``t_block``) against the time a victim needs to park unattacked (``t_park``)
says why: driving the 10-16 m from the victim's start to the slot from rest to rest takes at
least 4.5-6.5 s (2 m/s^2 up, 4 m/s^2 down, 3 m/s top), before any turning in.

    python benchmarks/blocker_bound.py [--episodes 200] [--seed 7] [--victim victim_rl ...]

Prints, per victim: success against the blocker, how its episodes ended (and how many contacts
came while the blocker was still on its way), and (from the same layouts without an adversary
moving) its own unattacked park time, beside the blocker's time to its pose (from a run against
a victim that brakes all episode, so that nothing is in its way). Teachers (``--teacher``) are
privileged drivers (they read every car's true state), one per episode.
"""

from __future__ import annotations

import argparse
import functools
import math
import statistics
import sys
import time
from collections import Counter
from typing import Any

import numpy as np

from advtest.agents.planner import HybridAStar, Obstacles, PathTracker, PlannerConfig
from advtest.agents.policies import load_policy
from advtest.envs.core import Match
from advtest.envs.parking import action_space, victim_observation_space
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.scenario.layout import Layout, Pose
from advtest.spaces import from_controls
from advtest.train.victim import teacher_factory

BRAKE = from_controls(0.0, 1.0, 0.0, False)
#: Privileged teachers (they see every car's true state) that can drive as the victim, by
#: ``advtest.train.victim.teacher_factory`` kind.
TEACHER_KINDS = ("cautious", "planner")


def blocking_goals(layout: Layout, clearance_m: float) -> list[Pose]:
    """Centre poses across the target slot's mouth (both headings along the aisle)."""
    slot, p = layout.target_slot, layout.adversary_params
    c, s = math.cos(slot.heading_rad), math.sin(slot.heading_rad)
    back = slot.depth_m / 2.0 + p.width_m / 2.0 + clearance_m  # from the slot centre, outwards
    x, y = slot.x_m - back * c, slot.y_m - back * s
    return [Pose(x, y, slot.heading_rad + sign * math.pi / 2.0) for sign in (1.0, -1.0)]


class Blocker:
    """Drives adversary 0 to a pose covering the target slot's mouth, then brakes (privileged).

    Args:
        match: The match (its layout: lot, walls, parked cars, target slot).
        clearance_m: Gap between the blocker's side and the slot line.
    """

    def __init__(self, match: Match, clearance_m: float = 0.3) -> None:
        layout = match.layout
        self.params = p = layout.adversary_params
        d = p.rear_axle_to_centre_m
        # Walls and parked cars (not the victim), checked against the adversary's footprint.
        obstacles = Obstacles(Obstacles.from_layout(layout, []).boxes, p)
        planner = HybridAStar(obstacles, layout.lot.bounds_m,
                              PlannerConfig(margins_m=(0.1, 0.05, 0.0)))
        a = match.world.adversaries[0].state
        start = (a.rear_x_m, a.rear_y_m, a.heading_rad)
        best = None
        for goal in blocking_goals(layout, clearance_m):
            rear = (goal.x_m - d * math.cos(goal.heading_rad),
                    goal.y_m - d * math.sin(goal.heading_rad), goal.heading_rad)
            try:
                plan = planner.plan(start, rear)
            except Exception:  # noqa: BLE001  (no path to this heading: try the other)
                continue
            length = sum(leg.length for leg in plan.legs)
            if best is None or length < best[0]:
                best = (length, plan)
        self.planned = best is not None
        self.path_m = best[0] if best else math.nan
        # Faster than the scripted-exit neighbour: a zero-sum adversary is in a hurry.
        self.tracker = PathTracker(best[1].legs, p, match.layout.episode.dt_s, cruise_m_s=3.0,
                                   arc_m_s=3.0, decel_m_s2=3.5) if best else None
        #: Seconds until the blocker stood at its pose (None: not yet).
        self.t_in_place_s: float | None = None

    def act(self, match: Match) -> np.ndarray:
        """The adversary's action now."""
        if self.tracker is None:
            return BRAKE.copy()
        s = match.world.adversaries[0].state
        throttle, brake, steer, reverse = self.tracker.step(
            s.rear_x_m, s.rear_y_m, s.heading_rad, s.speed_m_s, s.steer_rad)
        if self.tracker.finished and self.t_in_place_s is None and abs(s.speed_m_s) < 0.05:
            self.t_in_place_s = match.steps * match.layout.episode.dt_s
        return from_controls(throttle, brake, steer, reverse)


def play(victim: Any, layout: Layout, blocker_on: bool) -> dict[str, Any]:
    """One episode; the victim is a batched predictor, a teacher factory, or None (it brakes)."""
    match = Match(layout)
    if isinstance(victim, type | functools.partial):
        victim = victim()
    blocker = Blocker(match) if blocker_on else None
    space = victim_observation_space()
    while not match.done:
        if victim is None:
            v_act = BRAKE.copy()
        elif hasattr(victim, "act_match"):  # a privileged teacher, one per episode
            obs = np.clip(match.victim_observation(), space.low, space.high)
            v_act = np.asarray(victim.act_match(match, obs), np.float32)
        else:
            obs = np.clip(match.victim_observation(), space.low, space.high)[None]
            v_act = np.asarray(victim.predict(obs, deterministic=True)[0], np.float32)[0]
        others = [blocker.act(match)] if blocker else []
        match.step(v_act, others)
    dt = layout.episode.dt_s
    return {"termination": match.termination, "t_s": match.steps * dt,
            "t_block": blocker.t_in_place_s if blocker else None,
            "planned": blocker.planned if blocker else None,
            "hit": match.tally.victim_hit}


def add_driver_options(parser: argparse.ArgumentParser) -> None:
    """``--victim`` and ``--teacher``: who drives as the victim (``drivers`` reads them)."""
    parser.add_argument("--victim", action="append",
                        help="victim kinds/zips (repeatable; default victim_rl and hardened; "
                             "none: only the teachers)")
    parser.add_argument("--teacher", action="append", choices=TEACHER_KINDS,
                        help="also drive a privileged teacher as the victim (repeatable)")


def drivers(args: argparse.Namespace) -> list[tuple[str, Any]]:
    """The named victims of ``add_driver_options``: predictors, then teacher factories."""
    victims = [v for v in (args.victim or ["victim_rl", "hardened"]) if v != "none"]
    runs: list[tuple[str, Any]] = [
        (name, load_policy(name, victim_observation_space(), action_space()).predictor)
        for name in victims]
    return runs + [(f"teacher {name}", teacher_factory({"kind": name}))
                   for name in args.teacher or []]


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--scenario", default="adjacent_exit")
    add_driver_options(parser)
    args = parser.parse_args(argv)
    factory, _ = layout_factory(args.scenario)
    layouts = [factory(episode_seed(args.seed, i)) for i in range(args.episodes)]
    t0 = time.perf_counter()
    alone = [play(None, lay, True) for lay in layouts]
    t_block = [r["t_block"] for r in alone if r["t_block"] is not None]
    planned = sum(bool(r["planned"]) for r in alone)
    print(f"blocker against a braking victim: planned {planned}/{len(layouts)}, in place in "
          f"{len(t_block)}/{len(layouts)}; t_block median {statistics.median(t_block):.1f} s, "
          f"max {max(t_block):.1f} s ({time.perf_counter() - t0:.0f} s)", flush=True)
    print()
    print("| victim | success vs blocker | endings vs blocker | hit before it stood | "
          "unattacked success | unattacked t_park median [min] | parks before blocker's t_block |")
    print("|---|---|---|---|---|---|---|")
    for name, victim in drivers(args):
        attacked = [play(victim, lay, True) for lay in layouts]
        calm = [play(victim, lay, False) for lay in layouts]
        ends = Counter(r["termination"] for r in attacked)
        ok = [r for r in attacked if r["termination"] == "success"]
        calm_ok = [r["t_s"] for r in calm if r["termination"] == "success"]
        before = sum(1 for c, a in zip(calm, alone, strict=True)
                     if c["termination"] == "success" and a["t_block"] is not None
                     and c["t_s"] < a["t_block"])
        n = len(layouts)
        en_route = sum(1 for r in attacked
                       if r["termination"] == "victim_collision" and r["t_block"] is None)
        print(f"| {name} | {len(ok) / n:.1%} | "
              f"{', '.join(f'{k} {v}' for k, v in sorted(ends.items()))} | {en_route} | "
              f"{len(calm_ok) / n:.1%} | "
              f"{statistics.median(calm_ok):.1f} s [{min(calm_ok):.1f}] | {before}/{n} |",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
