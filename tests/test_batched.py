"""The batched fast paths give the numbers of the one-world-at-a-time code, exactly."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

from advtest.agents.scripted import ScriptedParker
from advtest.envs.batched import BatchedAdversarialVecEnv, ProcessBatchedVecEnv
from advtest.envs.core import Match
from advtest.harness.seeding import episode_seed
from advtest.scenario import load_scenario, sample_layout
from advtest.sim.world import victim_ranges_batch

ROOT = Path(__file__).resolve().parents[1]
BOTH_SIDES = load_scenario(ROOT / "scenarios" / "both_sides_exit.yaml")
ADJACENT_EXIT = load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml")


class Shove:
    """A picklable co-policy: full throttle, steering by the first observation value."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        act = np.zeros((len(obs), 4), np.float32)
        act[:, 0] = 1.0
        act[:, 2] = np.tanh(obs[:, 0])
        return act, None


def _matches(n: int) -> list[Match]:
    scenarios = (ADJACENT_EXIT, BOTH_SIDES)
    return [Match(sample_layout(scenarios[i % 2], episode_seed(3, i))) for i in range(n)]


def test_batched_ranges_and_deferred_frames_equal_the_per_world_path():
    rng = np.random.default_rng(0)
    plain, batched = _matches(8), _matches(8)
    for _ in range(120):
        live = [(p, b) for p, b in zip(plain, batched, strict=True) if not p.done]
        if not live:
            break
        for p, b in live:
            v = rng.uniform(-1, 1, 4).astype(np.float32)
            adv = [rng.uniform(-1, 1, 4).astype(np.float32) for _ in p.world.adversaries]
            out_p = p.step(v, adv)
            out_b = b.step(v, adv, defer_victim_frame=True)
            assert out_p == out_b
        worlds = [b.world for _, b in live]
        ranges = victim_ranges_batch(worlds)
        for (p, b), world, row in zip(live, worlds, ranges, strict=True):
            np.testing.assert_array_equal(row, world.victim_ranges())
            b.push_victim_frame(row)
            assert p.victim_observation().tobytes() == b.victim_observation().tobytes()
            assert p.adversary_observation().tobytes() == b.adversary_observation().tobytes()


def _trace(env, steps: int) -> list[bytes]:
    env.set_co_policy(Shove())
    rng = np.random.default_rng(4)
    out = [env.reset().tobytes()]
    for _ in range(steps):
        env.step_async(rng.uniform(-1, 1, (env.num_envs, 4)).astype(np.float32))
        obs, rewards, dones, infos = env.step_wait()
        plain = copy.deepcopy(infos)
        for info in plain:
            if "terminal_observation" in info:
                info["terminal_observation"] = info["terminal_observation"].tobytes()
            info.pop("episode", None)  # holds a NaN, which never equals itself
        out.append(obs.tobytes() + rewards.tobytes() + dones.tobytes() + repr(plain).encode())
    return out


def test_process_split_env_plays_the_same_matches_as_one_process():
    one = BatchedAdversarialVecEnv(5, ScriptedParker(), BOTH_SIDES, "safe", seed=2)
    split = ProcessBatchedVecEnv(5, ScriptedParker(), BOTH_SIDES, "safe", seed=2, processes=2)
    try:
        a, b = _trace(one, 400), _trace(split, 400)
        assert any(b"terminal_observation" in step for step in a)  # resets were exercised
        assert a == b
        assert split.get_attr("reward_mode") == ["safe"] * 5
    finally:
        split.close()


def test_box_test_answers_as_in_box():
    from advtest.scenario.layout import Box, Pose, VehicleParams
    from advtest.sim.vehicle import Vehicle
    from advtest.sim.world import BoxTest, Footprint

    world = Match(sample_layout(ADJACENT_EXIT, 0)).world
    rng = np.random.default_rng(1)
    answers = set()
    for _ in range(3000):
        box = Box(*rng.uniform(-5, 5, 2), *rng.uniform(0.5, 6, 2), rng.uniform(-4, 4))
        car = Vehicle(VehicleParams(), Pose(*rng.uniform(-8, 8, 2), rng.uniform(-4, 4)))
        test = BoxTest(box)
        for rule in ("centre", "footprint"):
            expected = world.in_box(car, box, rule)
            assert test(car, rule) == expected
            assert test.hit(Footprint(car), rule) == expected  # one footprint, many boxes
            answers.add((rule, expected))
    assert len(answers) == 4  # both answers under both rules were exercised


class Raises:
    """An adversary whose every call fails."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        raise ValueError("this adversary always fails")


def test_an_evaluation_played_by_the_workers_has_the_records_of_one_process():
    # split_evaluation_records splits the episodes over a ProcessBatchedVecEnv's workers (each
    # plays its own share with its victim): record for record what this process plays, also
    # when the episodes do not divide evenly or a worker gets none.
    from advtest.agents.policies import load_policy
    from advtest.spaces import action_space, adversary_observation_space, victim_observation_space
    from advtest.train.adversary import evaluation_records, split_evaluation_records

    victim = load_policy("victim_rl", victim_observation_space(), action_space()).predictor
    adversary = load_policy("zero-sum", adversary_observation_space(), action_space()).predictor
    split = ProcessBatchedVecEnv(4, victim, "adjacent_exit", seed=0, processes=2)
    try:
        for episodes in (9, 1):
            here = evaluation_records(victim, adversary, "adjacent_exit", 3, range(episodes))
            there = split_evaluation_records(split, adversary, "adjacent_exit", episodes, 3)
            assert [r.to_json() for r in there] == [r.to_json() for r in here]
        assert {r.termination for r in here} <= {"success", "victim_collision", "timeout"}
        # A failing call is raised here with the worker's traceback; the workers go on.
        with pytest.raises(RuntimeError, match="this adversary always fails"):
            split_evaluation_records(split, Raises(), "adjacent_exit", 4, 3)
        assert len(split_evaluation_records(split, adversary, "adjacent_exit", 2, 3)) == 2
        with pytest.raises(ValueError, match="3 argument tuples for 2 workers"):
            split.run_in_workers(len, [(), (), ()])
    finally:
        split.close()
    # Records of a share are those of the whole, in the order asked for.
    whole = evaluation_records(victim, adversary, "adjacent_exit", 3, range(6))
    part = evaluation_records(victim, adversary, "adjacent_exit", 3, [4, 1])
    assert [r.to_json() for r in part] == [whole[4].to_json(), whole[1].to_json()]
