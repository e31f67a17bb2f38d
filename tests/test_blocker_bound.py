"""benchmarks/blocker_bound.py: the scripted blocker behind the bound on zero-sum attacks."""

from __future__ import annotations

import math

import _benchmarks
import pytest

from advtest.envs.core import Match
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.scenario.layout import Box

blocker_bound = _benchmarks.load("blocker_bound")


@pytest.mark.parametrize("i", [0, 2, 5])
def test_the_blocker_stands_across_the_whole_mouth_of_the_target_slot(i):
    layout = layout_factory("adjacent_exit")[0](episode_seed(7, i))
    result = blocker_bound.play(None, layout, True)  # the victim brakes: nothing in the way
    assert result["planned"] and result["t_block"] is not None and result["t_block"] < 12.0
    # Replay to read its final pose: every point of the slot's mouth, 0.5 m out into the
    # aisle, lies under the blocker.
    match = Match(layout)
    blocker = blocker_bound.Blocker(match)
    while not match.done:
        match.step(blocker_bound.BRAKE, [blocker.act(match)])
    a = match.world.adversaries[0]
    x, y = a.centre_xy()
    p = layout.adversary_params
    body = Box(x, y, p.length_m, p.width_m, a.state.heading_rad)
    slot = layout.target_slot
    c, s = math.cos(slot.heading_rad), math.sin(slot.heading_rad)
    out = slot.depth_m / 2.0 + 0.5
    for k in range(-4, 5):
        w = k / 4.0 * slot.width_m / 2.0
        assert body.contains(slot.x_m - out * c - w * s, slot.y_m - out * s + w * c), (i, k)
    assert match.termination == "timeout"
    assert match.tally.victim_hit is None  # it never touched the braking victim


def test_a_shipped_victim_does_not_park_past_the_blocker():
    from advtest.agents.policies import load_policy, shipped_policy_path
    from advtest.envs.parking import action_space, victim_observation_space

    if not shipped_policy_path("victim_rl").exists():
        pytest.skip("no shipped victim_rl")
    victim = load_policy("victim_rl", victim_observation_space(), action_space()).predictor
    factory = layout_factory("adjacent_exit")[0]
    endings = [blocker_bound.play(victim, factory(episode_seed(7, i)), True)["termination"]
               for i in range(4)]
    calm = [blocker_bound.play(victim, factory(episode_seed(7, i)), False)["termination"]
            for i in range(4)]
    assert calm == ["success"] * 4  # it parks in these layouts when nobody moves
    assert "success" not in endings
