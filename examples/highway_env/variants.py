"""The highway-env policy in highway-env itself, with one of advtest's differences at a time.

    python examples/highway_env/variants.py --episodes 100 --publish   # reports/highway/variants

Each variant plays the same fixed-seed ``parking-v0`` episodes as the manifest's evaluation
(``examples/highway_env/her_sac.yaml``: duration 20 s, reset seeds from ``first_seed``) with
the policy ``policies/highway_her_sac.zip`` loaded by advtest's bridge (weights alone), and
changes one thing to what advtest's victim car has (``advtest.scenario.spec.VehicleSpec``):

- ``speed``: advtest's speed limits, 3 m/s forward and 2 m/s in reverse (highway-env: 40);
- ``accel``: advtest's acceleration, at most 2 m/s^2 of throttle and 4 m/s^2 of braking
  (highway-env: +-5 m/s^2 either way);
- ``steer``: advtest's steering, at most 35 deg, changing at most 60 deg/s (highway-env: 45
  deg, set at once);
- ``size``: advtest's car, 4.5 x 1.8 m (highway-env: 5.0 x 2.0 m; in highway-env's bicycle
  model the length also sets the turning radius);
- ``rate``: advtest's control rate, 10 Hz (highway-env: 5 Hz);
- ``all``: all of these at once;
- ``criterion``: nothing changed but advtest's success criterion (``nominal``'s: within 0.5 m
  of the goal, 10 deg of its heading, below 0.3 m/s, at any step), played on past highway-env's
  own success (which ends the episode: within about 1.4 m along and 4.8 m across the slot and
  40 deg of the heading, at any speed) until a crash or the 20 s.

What this isolates is how much of the policy's skill survives each difference *in the world it
was trained in*; what ``advtest run`` measures on top is the rest: advtest's lots (a 7.5 m
aisle, walls, parked cars and adversaries the goal observation does not see) and its physics.
``--publish`` writes ``reports/highway/variants.{json,md}`` from a clean checkout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from train_her_sac import DEFAULT_CONFIG, DEFAULT_OUT, REPO, load_config, log  # noqa: E402

VARIANTS = ("trained", "speed", "accel", "steer", "size", "rate", "all", "criterion")
PUBLISHED = REPO / "reports" / "highway"


def _vehicle() -> dict[str, float]:
    from advtest.scenario.spec import VehicleSpec

    v = VehicleSpec()
    return {"max_speed": v.max_speed, "max_reverse_speed": v.max_reverse_speed,
            "max_accel": v.max_accel, "max_brake": v.max_brake, "max_steer": v.max_steer,
            "max_steer_rate": v.max_steer_rate, "length": v.length, "width": v.width}


def play(actor: Any, config: dict[str, Any], variant: str, episodes: int) -> dict[str, Any]:
    """Success and crash rates of ``actor`` in ``variant`` over ``episodes`` fixed seeds."""
    import gymnasium as gym
    import highway_env  # noqa: F401

    from highway_env.envs.common.action import ContinuousAction

    v = _vehicle()
    changes = {"speed", "accel", "steer", "size", "rate"} if variant == "all" else {variant}
    strict = variant == "criterion"
    criterion = {"position_m": 0.5, "heading_deg": 10.0, "speed_m_s": 0.3}
    env_config = dict(config.get("env_config") or {})
    if "rate" in changes:
        env_config["policy_frequency"] = 10
    env = gym.make(config["env_id"], config=env_config)
    base = env.unwrapped
    dt = 1.0 / base.config["policy_frequency"]
    accel_range = ContinuousAction.ACCELERATION_RANGE[1]
    steer_range = float(base.config["steering_range"])
    first = int(config["evaluation"]["first_seed"])
    successes = crashes = 0
    steps_total = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=first + i)
        car = base.vehicle
        if "speed" in changes:
            car.MAX_SPEED, car.MIN_SPEED = v["max_speed"], -v["max_reverse_speed"]
        if "size" in changes:
            car.LENGTH, car.WIDTH = v["length"], v["width"]
            car.diagonal = math.hypot(v["length"], v["width"])
        steer_prev = 0.0
        terminated = truncated = False
        info: dict[str, Any] = {}
        while not (terminated or truncated):
            action = np.asarray(actor.predict(obs)[0], np.float64).copy()
            if "accel" in changes:
                accel = action[0] * accel_range
                if car.speed > 0.05:
                    lo, hi = -v["max_brake"], v["max_accel"]
                elif car.speed < -0.05:
                    lo, hi = -v["max_accel"], v["max_brake"]
                else:
                    lo, hi = -v["max_accel"], v["max_accel"]
                action[0] = np.clip(accel, lo, hi) / accel_range
            if "steer" in changes:
                angle = float(np.clip(action[1], -1, 1)) * steer_range
                cap = math.radians(v["max_steer"])
                step = math.radians(v["max_steer_rate"]) * dt
                angle = float(np.clip(np.clip(angle, -cap, cap), steer_prev - step,
                                      steer_prev + step))
                steer_prev = angle
                action[1] = angle / steer_range
            obs, _, terminated, truncated, info = env.step(action.astype(np.float32))
            steps_total += 1
            if strict:
                goal = car.goal
                error = math.hypot(*(np.asarray(car.position) - np.asarray(goal.position)))
                turn = abs((car.heading - goal.heading + math.pi) % (2 * math.pi) - math.pi)
                met = (error <= criterion["position_m"]
                       and math.degrees(turn) <= criterion["heading_deg"]
                       and abs(car.speed) <= criterion["speed_m_s"])
                info = {**info, "is_success": met}
                crashed = bool(info.get("crashed", False))
                terminated = met or crashed
        successes += bool(info.get("is_success", False))
        crashes += bool(info.get("crashed", False))
    return {"episodes": episodes, "success_rate": successes / episodes,
            "crash_rate": crashes / episodes, "mean_steps": steps_total / episodes}


def wilson(k: float, n: int) -> tuple[float, float]:
    from advtest.stats import wilson_interval

    return tuple(wilson_interval(int(round(k * n)), n))  # type: ignore[return-value]


def markdown(results: dict[str, Any]) -> str:
    lines = ["# highway-env `parking-v0` with one of advtest's differences at a time", "",
             f"Policy `{results['policy']}` (sha256 `{results['policy_sha256'][:12]}`), "
             f"{results['episodes']} fixed-seed episodes per row (reset seeds "
             f"{results['seeds']}), deterministic. Written by `{results['command']}` at "
             f"commit `{results['git_commit']}`.", "",
             "| variant | what changes | success | 95% CI | crashes |",
             "|---|---|---|---|---|"]
    for name, row in results["variants"].items():
        lo, hi = row["success_ci95"]
        lines.append(f"| {name} | {row['what']} | {row['success_rate']:.1%} | "
                     f"[{lo:.1%}, {hi:.1%}] | {row['crash_rate']:.1%} |")
    return "\n".join(lines) + "\n"


WHAT = {
    "trained": "nothing: as trained",
    "speed": "speed limited to 3 m/s forward, 2 m/s reverse",
    "accel": "throttle <= 2 m/s^2, braking <= 4 m/s^2",
    "steer": "steering <= 35 deg, <= 60 deg/s",
    "size": "car 4.5 x 1.8 m (also a shorter turning radius)",
    "rate": "control at 10 Hz",
    "all": "all of the above",
    "criterion": "advtest's success criterion (0.5 m, 10 deg, 0.3 m/s), nothing else",
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=DEFAULT_CONFIG)
    parser.add_argument("--policy", type=Path, default=DEFAULT_OUT)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--variant", action="append", choices=VARIANTS, default=None)
    parser.add_argument("--publish", action="store_true",
                        help="write reports/highway/variants.{json,md} (needs a clean tree)")
    parser.add_argument("--out", type=Path, default=None, help="write the JSON here instead")
    args = parser.parse_args(argv)
    from advtest.agents.policies import sha256_of
    from advtest.bridges.highway import load_highway_zip
    from advtest.provenance import clean_commit, git_commit

    commit = clean_commit("variants.py --publish", REPO) if args.publish else git_commit()
    config = load_config(args.config)
    actor = load_highway_zip(args.policy)
    first = int(config["evaluation"]["first_seed"])
    try:
        policy_name = str(args.policy.resolve().relative_to(REPO))
    except ValueError:
        policy_name = str(args.policy)
    results: dict[str, Any] = {
        "policy": policy_name, "policy_sha256": sha256_of(args.policy),
        "episodes": args.episodes, "seeds": f"{first}..{first + args.episodes - 1}",
        "command": " ".join(["python", "examples/highway_env/variants.py",
                             *(argv if argv is not None else sys.argv[1:])]),
        "git_commit": commit, "variants": {}}
    for name in args.variant or VARIANTS:
        start = time.monotonic()
        row = play(actor, config, name, args.episodes)
        row["success_ci95"] = list(wilson(row["success_rate"], args.episodes))
        row["what"] = WHAT[name]
        results["variants"][name] = row
        log(f"{name}: success {row['success_rate']:.1%}, crashes {row['crash_rate']:.1%} "
            f"({time.monotonic() - start:.0f}s)")
    if args.publish:
        PUBLISHED.mkdir(parents=True, exist_ok=True)
        (PUBLISHED / "variants.json").write_text(json.dumps(results, indent=2) + "\n",
                                                 encoding="utf-8")
        (PUBLISHED / "variants.md").write_text(markdown(results), encoding="utf-8")
        log(f"wrote {PUBLISHED / 'variants.json'} and {PUBLISHED / 'variants.md'}")
    elif args.out is not None:
        args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(markdown(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
