"""The shipped victim on the lot family: a loose fixed-seed gate per member (issue #13).

The published per-member table (1000 episodes each, `advtest run`) is in README.md and
policies/MANIFEST.yaml; this gate only catches a shipped victim that stopped parking somewhere.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from advtest.agents.policies import load_policy
from advtest.spaces import action_space, victim_observation_space
from advtest.train.victim import evaluate_victim

ROOT = Path(__file__).resolve().parents[1]
FAMILY = sorted((ROOT / "scenarios" / "family").glob("*.yaml"))


@pytest.fixture(scope="module")
def victim():
    return load_policy(str(ROOT / "policies" / "victim.zip"), victim_observation_space(),
                       action_space()).predictor


@pytest.mark.parametrize("path", FAMILY, ids=lambda p: p.stem)
def test_shipped_victim_parks_in_every_family_member(victim, path: Path) -> None:
    """Loose gate: >= 26 of 30 fixed-seed episodes parked, at most one victim collision."""
    result = evaluate_victim(victim, str(path), 30, seed=31)
    parked = round(result.success_rate * result.episodes)
    assert parked >= 26, (path.stem, result.terminations)
    assert result.terminations.get("victim_collision", 0) <= 1, (path.stem, result.terminations)
