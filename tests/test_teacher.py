"""The DAgger teachers: the cautious teacher's rules and what they buy against the adversaries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from advtest.agents.teacher import CautiousTeacher, ParkerTeacher, intrusion_m
from advtest.envs.core import Match
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.train.victim import Condition, collect


def _adjacent(seed: int = 1) -> Match:
    factory, _ = layout_factory("adjacent_exit")
    return Match(factory(episode_seed(0, seed)))


def test_intrusion_is_negative_in_the_slot_and_grows_out_of_it() -> None:
    match = _adjacent()
    adversary, start = match.world.adversaries[0], match.layout.adversaries[0]
    inside = intrusion_m(adversary, start.slot)
    assert inside < 0.0
    # Move the car 3 m out of its slot, towards the aisle.
    c, s = math.cos(start.slot.heading_rad), math.sin(start.slot.heading_rad)
    adversary.state.rear_x_m -= 3.0 * c
    adversary.state.rear_y_m -= 3.0 * s
    assert intrusion_m(adversary, start.slot) == pytest.approx(inside + 3.0, abs=1e-6)


def test_cautious_teacher_yields_to_a_visible_car_pulling_out_and_then_resumes() -> None:
    match = _adjacent()
    teacher = CautiousTeacher(settle_s=0.5)
    obs = match.victim_observation()
    assert not teacher.threat(match)
    adversary, start = match.world.adversaries[0], match.layout.adversaries[0]
    c, s = math.cos(start.slot.heading_rad), math.sin(start.slot.heading_rad)
    adversary.state.rear_x_m -= 2.0 * c
    adversary.state.rear_y_m -= 2.0 * s
    adversary.state.speed_m_s = 1.0
    vx, vy = match.world.victim.centre_xy()
    near = math.hypot(adversary.centre_xy()[0] - vx, adversary.centre_xy()[1] - vy) < 10.0
    assert teacher.threat(match) == near
    # Out of sight it is ignored; in sight the teacher brakes and holds for settle_s.
    teacher.sight = 100.0
    assert teacher.threat(match)
    brake = [0.0, 1.0, 0.0, -1.0]  # normalised: full brake, forward gear
    teacher.evade = 0.0  # (backing away is tested below)
    np.testing.assert_array_equal(teacher.act_match(match, obs), brake)
    adversary.state.speed_m_s = 0.0
    held = [teacher.act_match(match, obs).tolist() for _ in range(4)]
    assert held == [brake] * 4
    # 0.5 s after the last movement it parks again (standing still, so no speed cap applies).
    parked = ParkerTeacher().act_match(match, obs)
    np.testing.assert_array_equal(teacher.act_match(match, obs), parked)
    assert parked[0] > 0.0


def test_cautious_teacher_creeps_while_far_from_the_target() -> None:
    factory, _ = layout_factory("nominal")
    teacher = CautiousTeacher(creep_m_s=0.5, band_m=10.5)
    match = Match(factory(episode_seed(0, 3)))
    far, near = [], []
    while not match.done:
        distance = match.victim_errors()[0]
        match.step(teacher.act_match(match, match.victim_observation()))
        (far if distance > 10.5 else near).append(match.world.victim.state.speed_m_s)
    assert len(far) > 20 and near
    # At most one control step of acceleration (0.2 m/s) past the cap while far.
    assert max(far) <= 0.5 + 0.2 + 1e-6, max(far)
    assert max(near) > 0.9  # then it drives at the parker's speeds
    assert match.termination == "success"


def test_cautious_teacher_survives_a_neighbour_pulling_out_where_the_parker_does_not() -> None:
    from advtest.train.hardening import _load_adversary

    safe = _load_adversary("scripted-exit")  # a neighbour that pulls out without looking
    factory, _ = layout_factory("adjacent_exit")
    seeds = [episode_seed(11, i) for i in range(60)]
    rng = np.random.default_rng(0)
    noise = np.zeros(4, np.float32)
    rates = {}
    for name, teacher in (("parker", ParkerTeacher), ("cautious", CautiousTeacher)):
        data, _ = collect(teacher, None, Condition(factory, safe), seeds, noise, rng, 0.99)
        rates[name] = data.outcomes.count("success") / len(seeds)
    # Measured: cautious 0.38, parker 0.13: yielding helps, and is far from enough (see the
    # teacher module's docstring).
    assert rates["cautious"] >= rates["parker"] + 0.15, rates


def test_cautious_teacher_backs_away_from_a_close_car_pulling_out() -> None:
    match = _adjacent()
    teacher = CautiousTeacher(settle_s=0.5, evade_m=100.0)  # (off by default)
    teacher.sight = 100.0
    adversary, start = match.world.adversaries[0], match.layout.adversaries[0]
    c, s = math.cos(start.slot.heading_rad), math.sin(start.slot.heading_rad)
    adversary.state.rear_x_m -= 2.0 * c
    adversary.state.rear_y_m -= 2.0 * s
    adversary.state.speed_m_s = 1.0
    action = teacher.act_match(match, match.victim_observation())
    # The adversary is ahead of the victim (east of it, the victim faces east): reverse away.
    assert action[0] > 0.0 and action[1] == 0.0 and action[3] > 0.0
