"""Scripted drivers: the geometric parker parks the nominal scenario; the random agent replays."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest

from advtest.agents.scripted import RandomAgent, ScriptedParker
from advtest.envs.core import N_FRAMES, VICTIM_FRAME
from advtest.envs.parking import ACTION_HIGH, ACTION_LOW
from advtest.harness.lockstep import play_lockstep
from advtest.scenario import load_scenario, sample_layout

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = load_scenario(ROOT / "scenarios" / "nominal.yaml")
SEEDS = range(40)
MIN_SUCCESS_RATE = 0.9


@pytest.fixture(scope="module")
def nominal_outcomes() -> dict[str, list[str | None]]:
    """Termination of each of the 40 fixed nominal seeds, by alignment."""
    jobs = ((seed, sample_layout(NOMINAL, seed)) for seed in SEEDS)
    outcomes: dict[str, list[str | None]] = defaultdict(list)
    keys = []
    for finished in play_lockstep(jobs, ScriptedParker(), batch=16):
        keys.append(finished.key)
        outcomes[finished.match.layout.alignment].append(finished.match.termination)
    assert sorted(keys) == list(SEEDS)
    return outcomes


@pytest.mark.parametrize("alignment", ["front", "rear"])
def test_scripted_parker_parks_nominal(nominal_outcomes, alignment):
    terminations = nominal_outcomes[alignment]
    assert len(terminations) >= 10, "too few episodes of this alignment to judge"
    rate = terminations.count("success") / len(terminations)
    assert rate >= MIN_SUCCESS_RATE, f"{alignment}: {rate:.2f} success, {terminations}"


def test_scripted_parker_batch_matches_single():
    rng = np.random.default_rng(0)
    batch = rng.uniform(-1.0, 1.0, size=(6, N_FRAMES * VICTIM_FRAME)).astype(np.float32)
    parker = ScriptedParker()
    actions, state = parker.predict(batch)
    assert state is None
    assert actions.shape == (6, 4) and actions.dtype == np.float32
    for row, action in zip(batch, actions, strict=True):
        single, _ = parker.predict(row)
        assert single.shape == (4,)
        assert np.array_equal(single, action)
    assert np.all((actions >= ACTION_LOW) & (actions <= ACTION_HIGH))


def _actions(agent: RandomAgent, n_steps: int, batch: int | None = None) -> np.ndarray:
    shape = (N_FRAMES * VICTIM_FRAME,) if batch is None else (batch, N_FRAMES * VICTIM_FRAME)
    obs = np.zeros(shape, np.float32)
    return np.stack([agent.predict(obs)[0] for _ in range(n_steps)])


def test_random_agent_is_reproducible_for_a_seed():
    first = _actions(RandomAgent(seed=7), 30)
    assert np.array_equal(first, _actions(RandomAgent(seed=7), 30))
    assert not np.array_equal(first, _actions(RandomAgent(seed=8), 30))
    agent = RandomAgent(seed=1)
    _actions(agent, 5)
    agent.reseed(7)
    assert np.array_equal(_actions(agent, 30), first)


def test_random_agent_actions_in_box_and_batch_shaped():
    single = _actions(RandomAgent(seed=3), 2000)
    assert single.shape == (2000, 4) and single.dtype == np.float32
    batched = _actions(RandomAgent(seed=3), 500, batch=4)
    assert batched.shape == (500, 4, 4)
    for actions in (single, batched.reshape(-1, 4)):
        assert np.all((actions >= ACTION_LOW) & (actions <= ACTION_HIGH))
        # Every control's whole physical range, both gears included (throttle and brake in
        # [0, 1], i.e. the positive half of their components).
        assert actions[:, 0].min() < 0.05 and actions[:, 0].max() > 0.95
        assert actions[:, 1].max() > 0.95
        assert actions[:, 2].min() < -0.9 and actions[:, 2].max() > 0.9
        assert set(np.sign(actions[:, 3]).tolist()) == {-1.0, 1.0}
    # Held actions: a new one every 5-20 steps (0.5-2 s at 10 Hz), the brake released in most.
    changes = np.flatnonzero(np.any(np.diff(single, axis=0) != 0, axis=1))
    assert 2000 / 20 <= len(changes) + 1 <= 2000 / 5
    assert np.mean(single[:, 1] == 0.0) > 0.6


def test_scripted_parker_yields_to_a_car_dead_ahead():
    import dataclasses

    from advtest.envs.core import Match
    from advtest.scenario.layout import EpisodeSettings, Pose

    adjacent = load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml")
    layout = sample_layout(adjacent, 3)
    start = layout.victim_start
    # The adversary stands across the aisle 8 m ahead of the victim, and never moves.
    blocker = dataclasses.replace(layout.adversaries[0],
                                  pose=Pose(start.x_m + 8.0, start.y_m, np.pi / 2))
    layout = dataclasses.replace(layout, adversaries=(blocker,),
                                 episode=EpisodeSettings(timeout_s=20.0))
    match = Match(layout)
    parker = ScriptedParker()
    while not match.done:
        match.step(parker.predict(match.victim_observation())[0], [None])
    assert match.termination == "timeout"  # it waited instead of driving into the car
    assert match.tally.victim_hit is None
    x, _ = match.world.victim.centre_xy()
    assert start.x_m + 8.0 - x > layout.victim_params.length_m / 2.0 + 0.9
