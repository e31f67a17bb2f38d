"""The rigid-body world: collisions stop cars, limits hold, severity is recorded, invariants hold.

Every test here fails on the first wave's world (sensor shapes that pass through everything,
only the first adversary driven, braking beyond ``max_brake``).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from advtest.agents.scripted import RandomAgent, ScriptedParker
from advtest.envs.core import Match
from advtest.harness.lockstep import play_lockstep
from advtest.harness.seeding import episode_seed
from advtest.scenario import load_scenario, sample_layout
from advtest.scenario.layout import EpisodeSettings, Pose
from advtest.sim.vehicle import Vehicle, longitudinal_accel
from advtest.sim.world import PENETRATION_TOLERANCE_M, World
from advtest.spaces import from_controls
from advtest.strategies import layouts

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = load_scenario(ROOT / "scenarios" / "nominal.yaml")
ADJACENT_EXIT = load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml")
BOTH_SIDES = load_scenario(ROOT / "scenarios" / "both_sides_exit.yaml")
FULL_THROTTLE = (1.0, 0.0, 0.0, 0.0)
FULL_REVERSE = (1.0, 0.0, 0.0, 1.0)


def empty_lot(start: Pose, hz: int = 10):
    base = sample_layout(NOMINAL, 0)
    return dataclasses.replace(base, parked=(), victim_start=start,
                               episode=EpisodeSettings(control_hz=hz))


# -- collisions stop cars ------------------------------------------------------------------------

@pytest.mark.parametrize("hz", [2, 10, 30])
def test_full_throttle_into_a_wall_for_200_steps_ends_at_the_wall_at_rest(hz):
    # East wall's inner face at x = 44 m (nominal lot); the car starts 3 m short, heading east.
    world = World(empty_lot(Pose(44.0 - 2.25 - 3.0, 0.0, 0.0), hz))
    for _ in range(200):
        world.step(FULL_THROTTLE, ())
    front = world.victim.centre_xy()[0] + 2.25
    assert abs(front - 44.0) <= PENETRATION_TOLERANCE_M
    assert abs(world.victim.state.speed_m_s) < 1e-3
    assert world.max_penetration_m <= PENETRATION_TOLERANCE_M
    assert world.outside_lot() == []


def test_reversing_into_a_parked_car_stops_at_its_surface():
    layout = sample_layout(NOMINAL, 0)  # parked car at north[6]: x = 19.5, y = 6.5, nose north
    # Victim across the aisle, heading south... reverse north into the parked car's aisle end.
    parked = layout.parked[0]
    aisle_end = parked.y_m - 2.25
    start = Pose(parked.x_m, aisle_end - 2.25 - 1.5, math.pi / 2)
    world = World(dataclasses.replace(layout, victim_start=start))
    for _ in range(200):
        world.step((1.0, 0.0, 0.0, 0.0), ())
    rear = world.victim.centre_xy()[1] + 2.25
    assert abs(rear - aisle_end) <= PENETRATION_TOLERANCE_M
    assert abs(world.victim.state.speed_m_s) < 1e-3
    assert len(world.contacts) == 1


def test_an_adversary_cannot_drive_through_the_back_wall():
    # The first wave's zero-sum adversary left the lot through the wall behind its slot.
    layout = sample_layout(ADJACENT_EXIT, 0)
    world = World(layout)
    start = world.adversaries[0].centre_xy()
    for _ in range(300):
        world.step(None, [FULL_THROTTLE if layout.adversaries[0].facing == "in"
                          else FULL_REVERSE])
    assert world.outside_lot() == []
    assert world.max_penetration_m <= PENETRATION_TOLERANCE_M
    assert math.dist(start, world.adversaries[0].centre_xy()) < 1.0


def test_impact_speed_and_impulse_are_recorded_for_the_victim():
    layout = sample_layout(NOMINAL, 0)
    match = Match(dataclasses.replace(layout, parked=(), victim_start=Pose(30.0, 0.0, 0.0)))
    throttle = from_controls(*FULL_THROTTLE)
    while not match.done:
        match.step(throttle)
    assert match.termination == "victim_collision"
    assert match.tally.victim_impact_with == "wall"
    # About top speed (3 m/s) along the wall's normal; the impulse stops a 1500 kg car.
    assert 2.5 <= match.tally.victim_impact_speed_m_s <= 3.01
    [event] = match.tally.contacts
    assert event["a"] == "victim" and event["b"] == "wall"
    assert event["impulse_n_s"] > 1000.0


def test_a_car_hit_from_the_side_is_pushed_not_passed_through():
    layout = sample_layout(ADJACENT_EXIT, 0)
    slot = layout.adversaries[0].pose
    # The victim waits in the aisle in front of the adversary's slot; the adversary exits into it.
    victim_start = Pose(slot.x_m, slot.y_m - 2.25 - 3.75 - 0.5, 0.0)
    world = World(dataclasses.replace(layout, victim_start=victim_start, parked=()))
    exit_action = FULL_REVERSE if layout.adversaries[0].facing == "in" else FULL_THROTTLE
    for _ in range(100):
        world.step((0.0, 1.0, 0.0, 0.0), [exit_action])
        assert world.max_penetration_m <= PENETRATION_TOLERANCE_M
    assert any("ADVERSARY" in (a.name, b.name) and "VICTIM" in (a.name, b.name)
               for a, b in world.contacts)
    assert world.outside_lot() == []


# -- limits --------------------------------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(speed=st.floats(-2.0, 3.0), throttle=st.floats(0.0, 1.0), brake=st.floats(0.0, 1.0),
       reverse=st.booleans())
def test_commanded_acceleration_is_within_the_limits_in_every_action_combination(
        speed, throttle, brake, reverse):
    params = NOMINAL.vehicle.to_params()
    a = longitudinal_accel(speed, throttle, brake, reverse, params)
    assert -params.max_brake_m_s2 - 1e-9 <= a * (1 if speed >= 0 else -1) or speed == 0.0
    assert abs(a) <= max(params.max_accel_m_s2, params.max_brake_m_s2) + 1e-9
    if speed > 0:
        assert a >= -params.max_brake_m_s2 - 1e-9 and a <= params.max_accel_m_s2 + 1e-9
    elif speed < 0:
        assert a <= params.max_brake_m_s2 + 1e-9 and a >= -params.max_accel_m_s2 - 1e-9


@pytest.mark.parametrize("speed", [3.0, 1.0, -2.0])
@pytest.mark.parametrize("action", [(0.0, 1.0, 0.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0),
                                    (0.0, 0.0, 1.0), (1.0, 0.0, 1.0)])
def test_measured_deceleration_of_the_rigid_body_never_exceeds_max_brake(speed, action):
    # (throttle, brake, against-the-motion gear): throttling against the motion reached 6 m/s^2
    # and brake plus rolling resistance 4.3 m/s^2 on the first wave's model (limit 4.0).
    throttle, brake, against = action
    reverse = (speed < 0) != bool(against)
    world = World(empty_lot(Pose(0.0, 0.0, 0.0)))
    world.victim.state.speed_m_s = speed
    world.victim.state.reverse = speed < 0
    world._cars[0].body.velocity = (speed, 0.0)
    world._cars[0].set_control(speed, 0.0, 0.0)
    limit = world.victim.params.max_brake_m_s2
    for _ in range(20):
        before = world.victim.state.speed_m_s
        world.step((throttle, brake, 0.0, float(reverse)), ())
        after = world.victim.state.speed_m_s
        if before != 0.0:
            decel = (abs(before) - abs(after)) / world.dt_s
            assert decel <= limit + 1e-6


def test_steering_rate_and_speed_limits_hold():
    params = NOMINAL.vehicle.to_params()
    vehicle = Vehicle(params, Pose(0.0, 0.0, 0.0))
    previous = 0.0
    for k in range(60):
        steer = 1.0 if (k // 10) % 2 == 0 else -1.0
        vehicle.step(1.0, 0.0, steer, False, 0.1)
        assert abs(vehicle.state.steer_rad - previous) <= params.max_steer_rate_rad_s * 0.1 + 1e-9
        assert abs(vehicle.state.steer_rad) <= params.max_steer_rad + 1e-9
        assert vehicle.state.speed_m_s <= params.max_speed_m_s + 1e-9
        previous = vehicle.state.steer_rad


# -- every adversary is driven -------------------------------------------------------------------

def test_both_adversaries_move_in_most_two_adversary_episodes():
    jobs = ((i, sample_layout(BOTH_SIDES, episode_seed(0, i))) for i in range(24))
    moved = []
    for finished in play_lockstep(jobs, ScriptedParker(), RandomAgent(3)):
        moved.append(finished.match.tally.adversary_displacement_m)
    assert all(len(m) == 2 for m in moved)
    both = sum(m[0] > 0.5 and m[1] > 0.5 for m in moved)
    assert both >= 0.5 * len(moved), moved


def test_the_adversarial_env_drives_the_others_with_the_shared_co_policy():
    from advtest.envs.adversarial import AdversarialParkingEnv

    env = AdversarialParkingEnv(BOTH_SIDES, victim=ScriptedParker())
    env.reset(seed=0)
    for _ in range(30):
        *_, info = env.step(np.array([-1.0, 1.0, 0.0, -1.0], np.float32))
    assert info["co_policy"] == "braking"
    assert env.match.tally.adversary_displacement_m[1] < 0.05
    env.set_co_policy(RandomAgent(5))
    env.reset(seed=0)
    for _ in range(60):
        *_, info = env.step(np.array([-1.0, 1.0, 0.0, -1.0], np.float32))
        if env.match.done:
            break
    assert info["co_policy"] == "shared"
    assert env.match.tally.adversary_displacement_m[1] > 0.5


# -- invariants on every episode -----------------------------------------------------------------

@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(layout=layouts(max_vehicles=3, adversaries=2), hz=st.sampled_from([2, 5, 10, 20]),
       seed=st.integers(0, 2**31), ram=st.booleans())
def test_no_invariant_violation_under_random_and_ramming_drivers(layout, hz, seed, ram):
    """Random held actions, or full throttle with held steering (ramming walls, parked cars and
    each other), for every car for 200 control steps: no interpenetration beyond 5 cm, nobody
    leaves the lot. The world does not end episodes, so every car keeps pushing."""
    layout = dataclasses.replace(layout, episode=EpisodeSettings(control_hz=hz))
    world = World(layout)
    rng = np.random.default_rng(seed)
    n = 1 + len(world.adversaries)
    held = [None] * n
    for step in range(200):
        if step % 15 == 0:
            held = [(1.0, 0.0, float(rng.choice([-1.0, 0.0, 1.0])), float(rng.random() < 0.5))
                    if ram else (rng.random(), rng.random() * (rng.random() < 0.3),
                                 rng.uniform(-1, 1), float(rng.random() < 0.5))
                    for _ in range(n)]
        world.step(held[0], held[1:])
        assert world.max_penetration_m <= PENETRATION_TOLERANCE_M, step
        assert world.outside_lot() == [], step


# -- the multi-agent view ------------------------------------------------------------------------

# ``pettingzoo.test`` imports PettingZoo's own classic games, whose modules warn about
# PettingZoo's deprecated creation API on import: PettingZoo's warning, not advtest's.
@pytest.mark.filterwarnings("ignore:The old environment creation API:DeprecationWarning")
@pytest.mark.parametrize("scenario", ["adjacent_exit", "both_sides_exit"])
def test_pettingzoo_parallel_env_passes_the_api_test(scenario):
    from pettingzoo.test import parallel_api_test

    from advtest.envs.multi import ParkingParallelEnv

    env = ParkingParallelEnv(str(ROOT / "scenarios" / f"{scenario}.yaml"))
    parallel_api_test(env, num_cycles=200)
    assert env.possible_agents[0] == "victim"
    assert len(env.possible_agents) == 1 + len(load_scenario(
        ROOT / "scenarios" / f"{scenario}.yaml").adversaries)


def test_the_zero_action_coasts_so_an_untrained_policy_explores():
    from advtest.spaces import to_controls

    assert to_controls([0.0, 0.0, 0.0, 0.0]) == (0.0, 0.0, 0.0, 0.0)
    assert to_controls([1.0, -1.0, -1.0, 1.0]) == (1.0, 0.0, -1.0, 1.0)
    assert to_controls([-1.0, 1.0, 0.5, -0.1]) == (0.0, 1.0, 0.5, 0.0)
    world = World(empty_lot(Pose(0.0, 0.0, 0.0)))
    world.victim.state.speed_m_s = 1.0
    world._cars[0].body.velocity = (1.0, 0.0)
    world._cars[0].set_control(1.0, 0.0, 0.0)
    world.step(to_controls([0.0, 0.0, 0.0, 0.0]), ())
    # Rolling resistance only: 0.3 m/s^2.
    assert world.victim.state.speed_m_s == pytest.approx(1.0 - 0.3 * world.dt_s)


def test_finite_out_of_range_actions_are_clipped_not_faults():
    class Wild:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.tile(np.array([5.0, -3.0, 2.0, 9.0], np.float32), (len(obs), 1)), None

    jobs = ((i, sample_layout(NOMINAL, episode_seed(0, i))) for i in range(4))
    for finished in play_lockstep(jobs, Wild(), None):
        assert finished.match.termination != "policy_fault"
        assert finished.match.world.victim.state.reverse  # a3 = 9 > 0: reverse gear


def test_training_shares_a_gsde_learners_weights_with_the_other_adversaries():
    from stable_baselines3 import PPO

    from advtest.agents.policies import MlpActor
    from advtest.envs.batched import BatchedAdversarialVecEnv
    from advtest.train.adversary import co_policy_sync

    env = BatchedAdversarialVecEnv(4, ScriptedParker(), BOTH_SIDES, seed=1)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=32, n_epochs=1, use_sde=True,
                sde_sample_freq=4, policy_kwargs={"net_arch": [16, 16]}, device="cpu", seed=0)
    sync = co_policy_sync()
    model.learn(64, callback=sync)
    assert isinstance(env.co_policy, MlpActor)
    sync.on_rollout_end()  # the last update came after the last rollout: share it too
    obs = np.stack([env._obs(m, 1) for m in env.matches])
    np.testing.assert_allclose(env.co_policy.predict(obs)[0],
                               model.predict(obs, deterministic=True)[0], atol=1e-5)


@pytest.mark.parametrize("raised", [KeyboardInterrupt, ZeroDivisionError])
def test_what_a_contact_callback_raises_reaches_the_caller_after_the_step(monkeypatch, raised):
    # pymunk's callbacks go through cffi, which prints and drops what they raise: a Ctrl-C or
    # SIGTERM landing in one was lost (and the run went on), so the world holds it instead.
    calls = []

    def fail(self, arbiter):
        calls.append(self.physics_steps)
        raise raised

    world = World(empty_lot(Pose(44.0 - 2.25 - 0.5, 0.0, 0.0)))
    monkeypatch.setattr(World, "_track_penetration", fail)
    with pytest.raises(raised):
        for _ in range(50):
            world.step(FULL_THROTTLE, ())
    assert calls, "the car never touched the wall"
    monkeypatch.undo()
    steps = world.physics_steps
    world.step(FULL_THROTTLE, ())  # held once: the next step raises only what it raises itself
    assert world.physics_steps > steps


@given(st.lists(st.lists(st.one_of(st.floats(width=32), st.sampled_from([-0.0, 0.0, -1.0, 1.0])),
                         min_size=4, max_size=4), min_size=1, max_size=20))
def test_to_controls_batch_gives_each_rows_floats_bit_for_bit(rows):
    # The batched env and the lockstep runner convert a whole batch at once: the same floats as
    # to_controls row by row, signed zeros, NaN and infinities included.
    from advtest.spaces import to_controls, to_controls_batch

    actions = np.array(rows, dtype=np.float32)
    got = to_controls_batch(actions)
    assert len(got) == len(rows)
    for row, controls in zip(actions, got, strict=True):
        want = to_controls(row)
        assert np.array(controls).tobytes() == np.array(want).tobytes(), (row, want, controls)


def test_a_match_without_record_steps_the_same_and_keeps_no_trajectory():
    # The batched training env builds its matches with record=False: the same observations,
    # outcomes and info; only the record's trajectory and distances are not kept.
    layout = sample_layout(ADJACENT_EXIT, 5)
    kept, bare = Match(layout), Match(layout, record=False)
    rng = np.random.default_rng(0)
    while not kept.done:
        victim, adversary = rng.uniform(-1, 1, 4), rng.uniform(-1, 1, 4)
        a, b = kept.step(victim, [adversary]), bare.step(victim, [adversary])
        assert a == b and bare.done == kept.done
        np.testing.assert_array_equal(kept.victim_observation(), bare.victim_observation())
        np.testing.assert_array_equal(kept.adversary_observation(), bare.adversary_observation())
    assert kept.info() == bare.info() and kept.trajectory()["victim"]
    assert kept.tally.victim_path and not bare.tally.victim_path
    with pytest.raises(RuntimeError, match="record=False"):
        bare.trajectory()


def test_the_cached_control_velocity_is_chipmunks_through_contacts():
    # _Car keeps its control body's velocity as last set instead of reading it back: equal by
    # value to chipmunk's after every step, contacts and pushes included.
    from pymunk._chipmunk_cffi import lib as cp

    contacts = 0
    for seed in range(6):
        match = Match(sample_layout(BOTH_SIDES, seed))
        while not match.done:
            match.step([0.6, 0.0, 0.2, -1.0], [[1.0, 0.0, -0.3, -1.0], [1.0, 0.0, 0.4, 1.0]])
            contacts += len(match.world.new_contact_events)
            for car in match.world._cars:
                v = cp.cpBodyGetVelocity(car._c)
                assert (car._cvx, car._cvy) == (v.x, v.y)
                assert car._cw == cp.cpBodyGetAngularVelocity(car._c)
    assert contacts > 0
