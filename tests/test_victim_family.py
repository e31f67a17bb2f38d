"""Victim v2 and its RL twin (policies/victim_family.zip, victim_rl.zip) on the lot family.

The published per-member table (1000 episodes each, `advtest family`) is in README.md. This gate
catches a shipped family victim that parks less than its manifest says: on 30 fixed-seed
episodes per member it must park at least the 0.1% binomial quantile of 30 episodes at the
success rate its manifest entry records for that member (the training run's final
evaluation), and hit something in at most that many more episodes than recorded.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from scipy.stats import binom

from advtest.agents.policies import load_policy, read_manifest, shipped_policy_path
from advtest.spaces import action_space, victim_observation_space
from advtest.train.victim import evaluate_victim

ROOT = Path(__file__).resolve().parents[1]
FAMILY = sorted((ROOT / "scenarios" / "family").glob("*.yaml"))
EPISODES = 30

KINDS = [k for k in ("victim_family", "victim_rl") if shipped_policy_path(k).exists()]


@pytest.fixture(scope="module", params=KINDS)
def kind(request) -> str:
    return request.param


@pytest.fixture(scope="module")
def victim(kind):
    return load_policy(kind, victim_observation_space(), action_space()).predictor


@pytest.fixture(scope="module")
def recorded(kind) -> dict:
    return read_manifest()[f"{kind}.zip"]["eval_by_scenario"]


@pytest.mark.skipif(not KINDS, reason="no shipped family victim")
@pytest.mark.parametrize("path", FAMILY, ids=lambda p: p.stem)
def test_family_victim_parks_as_its_manifest_says(victim, recorded, path: Path) -> None:
    rate = recorded[path.stem]["success_rate"]
    floor = int(binom.ppf(0.001, EPISODES, rate))
    assert floor >= 1 or rate < 0.3  # the gate can fail wherever the victim parks at all
    result = evaluate_victim(victim, str(path), EPISODES, seed=31)
    parked = round(result.success_rate * result.episodes)
    assert parked >= floor, (path.stem, rate, floor, result.terminations)
    hit_rate = (recorded[path.stem]["terminations"].get("victim_collision", 0)
                / recorded[path.stem]["episodes"])
    hit_ceiling = int(binom.ppf(0.999, EPISODES, hit_rate))
    assert result.terminations.get("victim_collision", 0) <= hit_ceiling, (
        path.stem, hit_rate, result.terminations)
