"""benchmarks/baseline_bound.py: victims and teachers against the blind baselines."""

from __future__ import annotations

import _benchmarks
import numpy as np
import pytest

from advtest.agents.policies import load_policy
from advtest.envs.parking import action_space, victim_observation_space
from advtest.envs.scenarios import layout_factory
from advtest.harness.runner import RunSpec, execute
from advtest.harness.seeding import episode_seed
from advtest.spaces import from_controls

baseline_bound = _benchmarks.load("baseline_bound")

EPISODES = 24


@pytest.mark.parametrize("kind", ["random", "scripted-exit"])
def test_a_victim_ends_each_episode_as_in_advtest_run(tmp_path, kind):
    # The script's figures for a victim are the runner's: same layouts, same adversary streams.
    outcome = execute(RunSpec("adjacent_exit", "victim_rl", kind, EPISODES, seed=3), tmp_path,
                      workers=1, progress=False)
    victim = load_policy("victim_rl", victim_observation_space(), action_space()).predictor
    factory, _ = layout_factory("adjacent_exit")
    ours = []
    for i in range(EPISODES):
        seed = episode_seed(3, i)
        ours.append(baseline_bound.play(victim, factory(seed), kind, i, seed))
    assert [r["termination"] for r in ours] == [r.termination for r in outcome.records]
    assert [r["hit"] for r in ours] == [r.victim_impact_with for r in outcome.records]
    assert {r["termination"] for r in ours} >= {"success", "victim_collision"}


class Braking:
    """A victim that stands still all episode."""

    def predict(self, obs, deterministic=True):
        return np.repeat(from_controls(0.0, 1.0, 0.0, False)[None], len(obs), axis=0), None


def test_a_victim_standing_still_is_hit_at_rest():
    factory, _ = layout_factory("adjacent_exit")
    results = [baseline_bound.play(Braking(), factory(episode_seed(0, i)), "random", i,
                                   episode_seed(0, i)) for i in range(EPISODES)]
    hits = [r for r in results if r["hit"] == "adversary"]
    assert hits, "the random car never reached a victim that stood at its start"
    assert all(r["at_rest"] for r in hits)
    assert all(r["termination"] != "success" for r in results)
