"""An example CI gate for a parking policy, with the advtest pytest plugin.

Run it (the plugin comes with advtest; nothing to configure)::

    pytest examples/pytest_gate --advtest-victim policies/victim.zip            # 200 episodes
    pytest examples/pytest_gate --advtest-victim scripted --advtest-episodes 32  # quick look

The first run writes ``baselines/test_random_neighbour-adjacent_exit.yaml`` and fails once so
that you review and commit it; later runs fail only on a significant regression.
"""

from __future__ import annotations

import pytest


def test_parks_in_the_training_lot(advtest):
    """The paper's training condition: no adversary, 0-2 parked neighbours."""
    result = advtest.run("nominal")  # a shipped scenario stem, or a path to a YAML file
    result.expect("success_rate", ">=", 0.9)
    result.expect("victim_collision_rate", "<=", 0.05)


def test_random_neighbour(advtest):
    """The neighbour pulls out at random; also compared with the stored baseline."""
    result = advtest.run("adjacent_exit", adversary="random")
    result.expect("success_rate", ">=", 0.85)
    result.expect("alignment_error_deg", "<=", 15.0)
    advtest.check_baseline(result, "adjacent_exit")


@pytest.mark.advtest(seed=1)  # defaults for this test's runs: victim=, episodes=, seed=
def test_another_seed_agrees(advtest):
    """Another seed, a stricter confidence."""
    advtest.run("nominal").expect("success_rate", ">=", 0.9, confidence=0.99)
