"""Behaviour fingerprints of the hot loops, to show that a speed change changed nothing.

Run ``python benchmarks/identical.py --out FILE.json`` on two commits (before and after a
change) and ``python benchmarks/identical.py --compare A.json B.json``; the second says where
the first difference is. Fingerprinted:

- ``run``: the sha256 of ``episodes.jsonl`` of ``advtest run adjacent_exit --victim victim
  --adversary zero-sum --episodes 50 --workers 1`` (the runner's lockstep loop, records
  included), and of the same in ``both_sides_exit`` with the safe adversary (two adversaries);
- ``train/<scenario>/<reward>``: the batched training env (``BatchedAdversarialVecEnv``, 32
  matches, the shipped victim) stepped with a fixed sequence of uniform random actions for
  ``--steps`` steps: a sha256 per step over observations, rewards, dones and the infos
  (terminal observations included), in ``adjacent_exit`` with both rewards and in
  ``both_sides_exit`` with a co-policy for the second adversary.

Needs the shipped victim and adversaries (``policies/``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _info_bytes(info: dict[str, Any]) -> bytes:
    plain = {}
    for key, value in sorted(info.items()):
        if isinstance(value, np.ndarray):
            plain[key] = value.astype(np.float32).tobytes().hex()
        elif isinstance(value, float) and math.isnan(value):
            plain[key] = "nan"
        elif isinstance(value, dict):
            plain[key] = {k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
                          for k, v in value.items()}
        else:
            plain[key] = value
    return json.dumps(plain, sort_keys=True, default=repr).encode()


def train_fingerprint(scenario: str, reward: str, steps: int, n_envs: int = 32,
                      seed: int = 0) -> list[str]:
    """Per-step sha256 of the batched env's outputs under fixed random actions."""
    import torch

    from advtest.agents.policies import load_policy
    from advtest.envs.batched import BatchedAdversarialVecEnv
    from advtest.paths import resolve_scenario
    from advtest.spaces import action_space, adversary_observation_space, victim_observation_space

    torch.set_num_threads(1)
    victim = load_policy("victim", victim_observation_space(), action_space()).predictor
    env = BatchedAdversarialVecEnv(n_envs, victim, str(resolve_scenario(scenario)), reward,
                                   seed=seed)
    env.set_co_policy(load_policy("zero-sum", adversary_observation_space(),
                                  action_space()).predictor)
    rng = np.random.default_rng(1234)
    digests = []
    obs = env.reset()
    h = hashlib.sha256(obs.tobytes())
    digests.append(h.hexdigest())
    for _ in range(steps):
        actions = rng.uniform(-1.0, 1.0, size=(n_envs, 4)).astype(np.float32)
        env.step_async(actions)
        obs, rewards, dones, infos = env.step_wait()
        h = hashlib.sha256()
        for part in (obs, rewards, dones):
            h.update(np.ascontiguousarray(part).tobytes())
        for info in infos:
            h.update(_info_bytes(info))
        digests.append(h.hexdigest())
    return digests


def run_fingerprint(scenario: str, adversary: str, episodes: int) -> str:
    """sha256 of ``episodes.jsonl`` of one single-worker run."""
    from advtest.harness.runner import RunSpec, execute

    with tempfile.TemporaryDirectory() as tmp:
        execute(RunSpec(scenario, "victim", adversary, episodes, 0), Path(tmp), workers=1,
                progress=False)
        return hashlib.sha256((Path(tmp) / "episodes.jsonl").read_bytes()).hexdigest()


def fingerprints(steps: int, episodes: int) -> dict[str, Any]:
    """Every fingerprint of the module docstring."""
    return {
        "run/adjacent_exit/zero-sum": run_fingerprint("adjacent_exit", "zero-sum", episodes),
        "run/both_sides_exit/safe": run_fingerprint("both_sides_exit", "safe", episodes),
        "train/adjacent_exit/zero_sum": train_fingerprint("adjacent_exit", "zero_sum", steps),
        "train/adjacent_exit/safe": train_fingerprint("adjacent_exit", "safe", steps),
        "train/both_sides_exit/safe": train_fingerprint("both_sides_exit", "safe", steps),
    }


def compare(a: dict[str, Any], b: dict[str, Any]) -> list[str]:
    """Differences between two fingerprint files, one line each (empty: identical)."""
    problems = []
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b:
            problems.append(f"{key}: only in one file")
        elif isinstance(a[key], list):
            first = next((i for i, (x, y) in enumerate(zip(a[key], b[key], strict=False))
                          if x != y), None)
            if first is not None or len(a[key]) != len(b[key]):
                problems.append(f"{key}: differs from step {first} "
                                f"({len(a[key])} vs {len(b[key])} steps)")
        elif a[key] != b[key]:
            problems.append(f"{key}: {a[key][:12]} != {b[key][:12]}")
    return problems


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the fingerprints here")
    parser.add_argument("--compare", type=Path, nargs=2, metavar=("A", "B"),
                        help="compare two fingerprint files")
    parser.add_argument("--steps", type=int, default=1500, help="training env steps")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per run")
    args = parser.parse_args(argv)
    if args.compare:
        a, b = (json.loads(p.read_text(encoding="utf-8")) for p in args.compare)
        problems = compare(a, b)
        print("\n".join(problems) if problems else f"identical: {', '.join(sorted(a))}")
        return 1 if problems else 0
    if args.out is None:
        parser.error("--out or --compare")
    result = fingerprints(args.steps, args.episodes)
    args.out.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    sys.exit(main(sys.argv[1:]))
