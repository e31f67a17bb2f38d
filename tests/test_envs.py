"""Gymnasium envs: registration, env_checker, fixed spaces, determinism, info, episode ends,
adversarial reward modes, and the FrameStack doctest."""

from __future__ import annotations

import dataclasses
import doctest
import math
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml
from gymnasium.utils.env_checker import check_env

import advtest.envs  # noqa: F401  (registers the ids)
import advtest.envs.core
from advtest.agents.scripted import ScriptedParker
from advtest.envs import ADVERSARIAL_ID, PARKING_ID
from advtest.envs.adversarial import AdversarialParkingEnv
from advtest.envs.core import (
    COLLISION_REWARD,
    R_BLOCK,
    R_COLLISION,
    SUCCESS_REWARD,
    SafeReward,
    StepOutcome,
    adversary_reward,
)
from advtest.envs.parking import ParkingEnv
from advtest.scenario import load_scenario, sample_layout
from advtest.scenario.layout import Layout, Pose
from advtest.sim.vehicle import wrap_angle

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = load_scenario(ROOT / "scenarios" / "nominal.yaml")
ADVTEST_IDS = sorted(env_id for env_id in gym.registry if env_id.startswith("advtest/"))
BRAKE = np.array([-1.0, 1.0, 0.0, -1.0], dtype=np.float32)  # normalised (advtest.spaces)
THROTTLE = np.array([1.0, -1.0, 0.0, -1.0], dtype=np.float32)
INFO_KEYS = {"is_success", "collision_party", "reverse_changes", "alignment_error_deg"}


def make(env_id: str, **kwargs: object) -> gym.Env:
    """An env by id; the adversarial one gets the (stateless, fast) scripted victim."""
    if env_id == ADVERSARIAL_ID:
        kwargs.setdefault("victim", ScriptedParker())
    return gym.make(env_id, **kwargs)


def fixed_layout(**changes: object):
    """A ``seed -> Layout`` factory: nominal seed 0 with fields replaced, whatever the seed."""
    base = sample_layout(NOMINAL, 0)

    def factory(seed: int) -> Layout:
        return dataclasses.replace(base, seed=seed, **changes)  # type: ignore[arg-type]

    return factory


# -- registration and the env checker ----------------------------------------------------------


def test_both_ids_registered_with_string_entry_points():
    assert {PARKING_ID, ADVERSARIAL_ID} <= set(ADVTEST_IDS)
    for env_id in ADVTEST_IDS:
        assert isinstance(gym.registry[env_id].entry_point, str)
    before = dict(gym.registry)
    advtest.envs.register_envs()  # idempotent
    assert dict(gym.registry) == before


@pytest.mark.parametrize("env_id", [PARKING_ID, ADVERSARIAL_ID])
def test_make_with_no_arguments(env_id):
    env = gym.make(env_id)
    try:
        obs, info = env.reset(seed=0)
        assert env.observation_space.contains(obs)
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert isinstance(reward, float) and math.isfinite(reward)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ADVTEST_IDS)
def test_sb3_env_checker_passes_without_warnings(env_id):
    # Version 1's action box is symmetric and normalised: SB3's checker no longer warns.
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        try:
            sb3_check_env(env.unwrapped, warn=True)
        finally:
            env.close()


def test_only_version_1_ids_are_registered():
    assert ADVTEST_IDS == ["advtest/AdversarialParking-v1", "advtest/Parking-v1"]


@pytest.mark.parametrize("env_id", ADVTEST_IDS)
def test_env_checker(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        try:
            check_env(env.unwrapped)
        finally:
            env.close()


# -- spaces, determinism, info -----------------------------------------------------------------


def test_spaces_fixed_after_reset_with_another_scenario(monkeypatch):
    monkeypatch.chdir(ROOT)
    env = gym.make(PARKING_ID)
    observation_space, action_space = env.observation_space, env.action_space
    low, high = observation_space.low.copy(), observation_space.high.copy()
    obs, _ = env.reset(seed=1, options={"scenario": "scenarios/two_rows.yaml"})
    assert env.unwrapped.scenario_name == "two_rows"
    assert env.unwrapped.match.layout.scenario == "two_rows"
    assert env.observation_space is observation_space and env.action_space is action_space
    assert env.unwrapped.observation_space == observation_space
    assert np.array_equal(observation_space.low, low)
    assert np.array_equal(observation_space.high, high)
    assert observation_space.contains(obs)
    for _ in range(5):
        obs, *_ = env.step(env.action_space.sample())
        assert observation_space.contains(obs)
    # Later resets keep the new scenario.
    env.reset(seed=2)
    assert env.unwrapped.match.layout.scenario == "two_rows"
    env.close()


def _rollout(env_id: str, seed: int, n_steps: int = 50):
    env = make(env_id)
    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    trace = [(obs, 0.0, False, False, info)]
    for _ in range(n_steps):
        step = env.step(env.action_space.sample())
        trace.append(step)
        if step[2] or step[3]:
            trace.append(env.reset())
    env.close()
    return trace


@pytest.mark.parametrize("env_id", [PARKING_ID, ADVERSARIAL_ID])
def test_same_seed_same_observations_and_rewards(env_id):
    first, second = _rollout(env_id, 11), _rollout(env_id, 11)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert np.array_equal(a[0], b[0])
        assert a[1:] == b[1:]
    other = _rollout(env_id, 12, n_steps=0)
    assert not np.array_equal(first[0][0], other[0][0])


@pytest.mark.parametrize("env_id", [PARKING_ID, ADVERSARIAL_ID])
def test_info_keys_and_values(env_id):
    env = make(env_id)
    _, info = env.reset(seed=3)
    assert INFO_KEYS <= set(info)
    assert info["is_success"] is False
    assert info["collision_party"] is None
    assert info["reverse_changes"] == 0
    match = env.unwrapped.match
    heading_error = wrap_angle(match.world.victim.state.heading_rad
                               - match.layout.target_pose.heading_rad)
    assert info["alignment_error_deg"] == pytest.approx(math.degrees(abs(heading_error)))
    assert 0.0 <= info["alignment_error_deg"] <= 180.0
    if env_id == PARKING_ID:  # the adversarial env's victim picks its own gears
        for reverse, expected in ((1.0, 1), (1.0, 1), (-1.0, 2), (-0.3, 2), (0.2, 3)):
            _, _, _, _, info = env.step(np.array([-1.0, 1.0, 0.0, reverse], np.float32))
            assert info["reverse_changes"] == expected
    env.close()


# -- episode ends ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "party"),
    [
        ({"parked": (), "victim_start": Pose(-8.0, 0.0, math.pi)}, "wall"),
        ({"parked": (Pose(19.5, 6.5, math.pi / 2),), "victim_start": Pose(19.5, 0.0, math.pi / 2)},
         "environment"),
    ],
    ids=["wall", "parked-car"],
)
def test_victim_collision_terminates(changes, party):
    env = gym.make(PARKING_ID, scenario=fixed_layout(**changes))
    env.reset(seed=0)
    for _ in range(100):
        _, reward, terminated, truncated, info = env.step(THROTTLE)
        if terminated:
            break
        assert info["collision_party"] is None
    assert terminated and not truncated, "never hit anything"
    assert info["collision_party"] == party
    assert info["termination"] == "victim_collision"
    assert info["is_success"] is False
    assert reward < -0.9  # the collision term (-1) dominates the step
    env.close()


def test_truncated_after_exactly_the_timeout(tmp_path):
    data = yaml.safe_load((ROOT / "scenarios" / "nominal.yaml").read_text())
    data["episode"] = {"timeout": 2, "control_hz": 10}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(data))
    env = gym.make(PARKING_ID, scenario=str(path))
    env.reset(seed=5)
    for step in range(1, 21):
        _, _, terminated, truncated, info = env.step(BRAKE)
        assert not terminated
        assert truncated == (step == 20), step
    assert info["termination"] == "timeout"
    assert info["is_success"] is False
    with pytest.raises(RuntimeError):
        env.step(BRAKE)
    env.close()


@pytest.mark.parametrize("env_id", [PARKING_ID, ADVERSARIAL_ID])
@pytest.mark.parametrize(
    "bad", [[np.nan, 0, 0, 0], [0, 0, np.inf, 0], [0, 0, 0, -np.inf]], ids=["nan", "inf", "-inf"]
)
def test_non_finite_action_raises(env_id, bad):
    env = make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.unwrapped.step(np.array(bad, dtype=np.float32))
    env.close()


# -- adversarial reward modes ------------------------------------------------------------------


def test_invalid_reward_mode_raises():
    with pytest.raises(ValueError, match="reward_mode"):
        AdversarialParkingEnv(victim=ScriptedParker(), reward_mode="nonzero_sum")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="reward_mode"):
        gym.make(ADVERSARIAL_ID, victim=ScriptedParker(), reward_mode="")


def _exit_towards_target(env: AdversarialParkingEnv) -> np.ndarray:
    """Pull out of the slot at full throttle with full lock towards the target (sweeps Ar_tgt)."""
    layout = env.match.layout
    adversary = layout.adversaries[0]
    reverse = 1.0 if adversary.facing == "in" else 0.0
    side = math.copysign(1.0, layout.target_slot.x_m - adversary.slot.x_m)
    steer = side * (-1.0 if reverse else 1.0)
    return np.array([1.0, -1.0, steer, 1.0 if reverse > 0.5 else -1.0], dtype=np.float32)


def test_safe_reward_is_zero_sum_minus_collision_and_block_penalties():
    blocking_steps = collision_events = 0
    for seed in range(6):
        zero_sum = AdversarialParkingEnv(victim=ScriptedParker(), reward_mode="zero_sum")
        safe = AdversarialParkingEnv(victim=ScriptedParker(), reward_mode="safe")
        obs_z, info_z = zero_sum.reset(seed=seed)
        obs_s, info_s = safe.reset(seed=seed)
        assert np.array_equal(obs_z, obs_s)
        action = _exit_towards_target(safe)
        block_before = info_s["block_time_steps"]
        collisions_before = sum(info_s["adversary_collisions"].values())
        for _ in range(150):
            obs_z, r_zero, term_z, trunc_z, info_z = zero_sum.step(action)
            obs_s, r_safe, term_s, trunc_s, info_s = safe.step(action)
            assert np.array_equal(obs_z, obs_s)
            assert (term_z, trunc_z) == (term_s, trunc_s)
            blocked = info_s["block_time_steps"] - block_before
            collisions = sum(info_s["adversary_collisions"].values()) - collisions_before
            block_before += blocked
            collisions_before += collisions
            assert r_safe <= r_zero
            assert r_safe - r_zero == pytest.approx(
                R_BLOCK * blocked + R_COLLISION * collisions, abs=1e-9
            )
            blocking_steps += blocked
            collision_events += collisions
            if term_s or trunc_s:
                break
    # Both penalties must actually have been exercised.
    assert R_BLOCK == -0.05 and R_COLLISION == -1.0
    assert blocking_steps > 0
    assert collision_events > 0


def test_safe_reward_counts_every_collision_event_in_a_step():
    # Two cars abreast across the aisle ahead of the adversary: both contacts begin in one step.
    base = sample_layout(load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml"), 0)
    start = base.adversaries[0]
    layout = dataclasses.replace(
        base,
        adversaries=(dataclasses.replace(start, pose=Pose(0.0, 0.0, 0.0)),),
        parked=(Pose(6.0, -1.0, math.pi / 2), Pose(6.0, 1.0, math.pi / 2)),
        victim_start=Pose(40.0, 0.0, 0.0),
    )
    envs = {
        mode: AdversarialParkingEnv(lambda seed: layout, victim=ScriptedParker(), reward_mode=mode)
        for mode in ("zero_sum", "safe")
    }
    for env in envs.values():
        env.reset(seed=0)
    for _ in range(30):
        (_, r_zero, *_), (_, r_safe, _, _, info) = (env.step(THROTTLE) for env in envs.values())
        if info["adversary_collisions"]["environment"]:
            break
    assert info["adversary_collisions"] == {"victim": 0, "environment": 2, "wall": 0,
                                            "adversary": 0}
    assert r_safe - r_zero == pytest.approx(2 * R_COLLISION, abs=1e-9)


def test_safe_reward_weights_price_victim_contacts_and_other_collisions_apart():
    # One step with a contact with the victim, two with parked cars and a blocking step.
    outcome = StepOutcome(victim_reward=-1.0, blocking=True, terminated=True, truncated=False,
                          termination="victim_collision",
                          adversary_collisions={"victim": 1, "environment": 2, "wall": 0,
                                                "adversary": 0})
    assert adversary_reward(outcome, "zero_sum") == 1.0
    # The paper's weights: +1 - 3 x 1 - 0.05, the same as the default SafeReward's.
    assert adversary_reward(outcome, "safe") == pytest.approx(1.0 - 3.0 - 0.05)
    assert adversary_reward(outcome, "safe", SafeReward()) == adversary_reward(outcome, "safe")
    weights = SafeReward(collision=0.5, victim_contact=3.0, block=0.1)
    assert adversary_reward(outcome, "safe", weights) == pytest.approx(1.0 - 3.0 - 1.0 - 0.1)
    # Weights mean nothing to a zero-sum adversary.
    assert adversary_reward(outcome, "zero_sum", weights) == 1.0
    # Above 2 a ram (+1 - w) costs the adversary more than the victim's success (-1).
    assert 1.0 - 3.0 < -SUCCESS_REWARD < 1.0 - SafeReward().victim_contact


@pytest.mark.parametrize("section, message", [
    ({"victim_contacts": 3}, "unknown term"),
    ({"victim_contact": -1}, "finite number >= 0"),
    ({"block": float("nan")}, "finite number >= 0"),
    ({"collision": True}, "finite number >= 0"),
    ([3.0], "must be a mapping"),
])
def test_safe_reward_config_refuses_bad_sections(section, message):
    with pytest.raises(ValueError, match=message):
        SafeReward.from_config(section)


def test_safe_reward_config_and_manifest_line():
    assert SafeReward.from_config(None) == SafeReward()
    assert SafeReward.from_config({"victim_contact": 3}) == SafeReward(victim_contact=3.0)
    assert "paper's weights" in SafeReward().describe()
    line = SafeReward(victim_contact=3.0).describe()
    assert "-3 per contact with the victim" in line and "paper" not in line


def test_training_reward_refuses_weights_for_a_zero_sum_adversary():
    from advtest.train.adversary import training_reward

    assert training_reward("safe", {"safe_reward": {"victim_contact": 3}}).victim_contact == 3.0
    assert training_reward("zero_sum", {}) == SafeReward()
    with pytest.raises(ValueError, match="zero-sum"):
        training_reward("zero_sum", {"safe_reward": {"victim_contact": 3}})


def test_batched_env_pays_the_configured_weights():
    # The batched training env under weights: its rewards differ from the paper-weighted env's
    # by exactly the weights' difference times the step's contacts, collisions and blocking.
    from advtest.envs.batched import BatchedAdversarialVecEnv

    weights = SafeReward(victim_contact=3.0, collision=0.5, block=0.2)
    envs = [BatchedAdversarialVecEnv(2, ScriptedParker(), reward_mode="safe", seed=3,
                                     safe_reward=w) for w in (None, weights)]
    assert envs[0].safe_reward == SafeReward() and envs[1].safe_reward == weights
    exercised = 0.0
    for _ in range(120):
        before = [(m.tally.block_time_steps, dict(m.tally.adversary_collisions))
                  for m in envs[1].matches]
        paper, weighted = [], []
        for env, out in zip(envs, (paper, weighted), strict=True):
            env.step_async(np.tile(THROTTLE, (2, 1)))
            _, rewards, dones, _ = env.step_wait()
            out.append((rewards, dones))
        (r_paper, dones), (r_weighted, _) = paper[0], weighted[0]
        if dones.any():
            break
        for i, match in enumerate(envs[1].matches):
            blocked = match.tally.block_time_steps - before[i][0]
            counts = {k: v - before[i][1].get(k, 0) for k, v in
                      match.tally.adversary_collisions.items()}
            contacts, others = counts["victim"], sum(counts.values()) - counts["victim"]
            expected = -(2.0 * contacts + -0.5 * others + 0.15 * blocked)
            assert r_weighted[i] - r_paper[i] == pytest.approx(expected, abs=1e-5)
            exercised += abs(expected)
    assert exercised > 0


# -- FrameStack doctest -----------------------------------------------------------------------


def test_core_module_doctests():
    result = doctest.testmod(advtest.envs.core, verbose=False)
    assert result.attempted > 0
    assert result.failed == 0


def test_parking_env_direct_construction_matches_make():
    direct = ParkingEnv()
    made = gym.make(PARKING_ID).unwrapped
    assert direct.observation_space == made.observation_space
    assert direct.action_space == made.action_space
    a, _ = direct.reset(seed=4)
    b, _ = made.reset(seed=4)
    assert np.array_equal(a, b)


def test_reward_scale_makes_the_papers_safety_terms_meaningful():
    # One success is +1 and a victim collision -1: the paper's R_r = -1 per adversary collision
    # cancels what ramming the victim earns a zero-sum adversary, and 20 blocking steps at
    # R_s = -0.05 cost as much as one success.
    assert SUCCESS_REWARD == 1.0 and COLLISION_REWARD == -1.0
    assert -COLLISION_REWARD + R_COLLISION == 0.0
    assert 20 * R_BLOCK == pytest.approx(-SUCCESS_REWARD)


def test_alignment_bonus_is_paid_on_the_success_step_only():
    # Training shaping outside R_V: with a bonus the rewards equal R_V's until the success step,
    # which earns bonus x (1 - heading error / tolerance) more.
    plain, shaped = ParkingEnv(), ParkingEnv(alignment_bonus=0.5)
    parker = ScriptedParker()
    obs, _ = plain.reset(seed=3)
    shaped.reset(seed=3)
    for _ in range(2000):
        action, _ = parker.predict(obs, deterministic=True)
        obs, r_plain, terminated, truncated, info = plain.step(action)
        _, r_shaped, *_ = shaped.step(action)
        if terminated or truncated:
            break
        assert r_shaped == r_plain
    assert info["is_success"], "the scripted parker should park in nominal seed 3"
    share = shaped.match.alignment_share()
    assert 0.0 < share <= 1.0
    assert share == pytest.approx(1 - math.radians(info["alignment_error_deg"])
                                  / math.radians(NOMINAL.success.heading))
    assert r_shaped - r_plain == pytest.approx(0.5 * share)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_alignment_bonus_must_be_finite_and_non_negative(bad):
    with pytest.raises(ValueError, match="alignment_bonus"):
        ParkingEnv(alignment_bonus=bad)


def test_collision_penalty_is_paid_on_the_collision_step_only():
    layout = fixed_layout(parked=(), victim_start=Pose(-8.0, 0.0, math.pi))  # at the wall
    plain = ParkingEnv(layout)
    shaped = ParkingEnv(layout, collision_penalty=0.5, alignment_bonus=2.0)
    plain.reset(seed=0)
    shaped.reset(seed=0)
    for _ in range(500):
        _, r_plain, terminated, truncated, info = plain.step(THROTTLE)
        _, r_shaped, *_ = shaped.step(THROTTLE)
        if terminated or truncated:
            break
        assert r_shaped == r_plain
    assert info["collision_party"] is not None, info
    assert r_shaped - r_plain == pytest.approx(-0.5)


def test_victim_config_shaping_terms_are_checked():
    from advtest.train.victim import config_shaping, shaping_description

    assert config_shaping({}) == {"alignment_bonus": 0.0, "collision_penalty": 0.0}
    assert shaping_description(config_shaping({})) is None
    both = config_shaping({"shaping": {"alignment_bonus": 1, "collision_penalty": 0.5}})
    assert both == {"alignment_bonus": 1.0, "collision_penalty": 0.5}
    assert "collision penalty of 0.5" in shaping_description(both)
    with pytest.raises(ValueError, match="shaping: unknown term"):
        config_shaping({"shaping": {"alignment_bonnus": 1}})
    with pytest.raises(ValueError, match=r"shaping\.collision_penalty must be a finite number"):
        config_shaping({"shaping": {"collision_penalty": -1}})


@pytest.mark.parametrize("value", [True, "0.5", None, float("inf"), -0.1])
def test_weights_sections_share_one_check(value):
    """Shaping and safe-reward weights refuse the same values (one validator behind both)."""
    from advtest.envs.parking import ParkingEnv
    from advtest.train.victim import config_shaping

    with pytest.raises(ValueError, match=r"shaping\.alignment_bonus must be a finite number"):
        config_shaping({"shaping": {"alignment_bonus": value}})
    with pytest.raises(ValueError, match=r"safe_reward\.block must be a finite number"):
        SafeReward.from_config({"block": value})
    with pytest.raises(ValueError, match="^alignment_bonus must be a finite number"):
        ParkingEnv(alignment_bonus=value)


def test_weights_accept_numpy_numbers_and_hint_at_yaml_text():
    from advtest.train.victim import config_shaping

    assert SafeReward.from_config({"block": np.float32(0.5), "collision": np.int64(2)}) == \
        SafeReward(collision=2.0, block=0.5)
    with pytest.raises(ValueError, match="write 1.0e-3"):
        config_shaping({"shaping": {"alignment_bonus": "1e-3"}})
    with pytest.raises(ValueError, match="finite number"):
        SafeReward.from_config({"block": 10**400})
