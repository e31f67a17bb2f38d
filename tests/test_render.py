"""The envs' ``render_mode="rgb_array"``: top-down frames of the match (advtest.envs.render)."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import advtest.envs  # noqa: F401 - registers the ids
from advtest.envs import ADVERSARIAL_ID, PARKING_ID
from advtest.envs.multi import ParkingParallelEnv
from advtest.envs.parking import ParkingEnv
from advtest.envs.render import (
    ADVERSARY,
    ASPHALT,
    PARKED,
    PIXELS_PER_M,
    RENDER_FPS,
    TARGET,
    VICTIM,
    draw_match,
    frame_extent,
)


def pixel(frame: np.ndarray, layout, x: float, y: float) -> tuple[int, int, int]:
    xmin, _, _, ymax = frame_extent(layout)
    row, col = int((ymax - y) * PIXELS_PER_M), int((x - xmin) * PIXELS_PER_M)
    return tuple(int(v) for v in frame[row, col])


def test_gym_make_renders_the_lot_with_every_car_where_it_is():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "render_mode not in render_modes" warning
        env = gym.make(ADVERSARIAL_ID, render_mode="rgb_array")
    env.reset(seed=3)
    for _ in range(15):
        env.step(np.array([1.0, 0.0, 0.3, -1.0], dtype=np.float32))
    match = env.unwrapped.match
    frame = env.render()
    xmin, ymin, xmax, ymax = frame_extent(match.layout)
    assert frame.dtype == np.uint8 and frame.shape == (
        math.ceil((ymax - ymin) * PIXELS_PER_M), math.ceil((xmax - xmin) * PIXELS_PER_M), 3)
    assert pixel(frame, match.layout, *match.world.victim.centre_xy()) == VICTIM
    for adversary in match.world.adversaries:
        assert pixel(frame, match.layout, *adversary.centre_xy()) == ADVERSARY
    for pose in match.layout.parked:
        assert pixel(frame, match.layout, pose.x_m, pose.y_m) == PARKED
    slot = match.layout.target_slot
    assert pixel(frame, match.layout, slot.x_m, slot.y_m) == TARGET  # the victim is not in it
    assert env.metadata["render_fps"] == RENDER_FPS
    # the frame follows the match: a later step moves the adversary's pixels
    before = frame.copy()
    env.step(np.array([1.0, 0.0, 0.3, -1.0], dtype=np.float32))
    assert (env.render() != before).any()


def test_a_frame_shows_the_victim_where_it_drove():
    env = ParkingEnv(scenario="adjacent_exit", render_mode="rgb_array")
    env.reset(seed=0)
    start = env.match.world.victim.centre_xy()
    for _ in range(20):
        env.step(np.array([1.0, 0.0, 0.0, -1.0], dtype=np.float32))
    frame = draw_match(env.match, pixels_per_m=PIXELS_PER_M)
    assert (frame == ASPHALT).all(axis=-1).mean() > 0.5  # mostly the aisle
    assert pixel(frame, env.match.layout, *env.match.world.victim.centre_xy()) == VICTIM
    assert pixel(frame, env.match.layout, *start) != VICTIM  # it has left its start


def test_no_render_mode_renders_nothing_and_a_bad_one_is_refused():
    env = gym.make(PARKING_ID)
    env.reset(seed=0)
    assert env.unwrapped.render() is None
    with pytest.raises(ValueError, match="render_mode must be None or one of"):
        ParkingEnv(render_mode="video")
    with pytest.raises(RuntimeError, match="reset"):
        ParkingEnv(render_mode="rgb_array").render()


def test_sb3_make_vec_env_and_pettingzoo_render():
    from stable_baselines3.common.env_util import make_vec_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 asks for rgb_array by default
        vec = make_vec_env(PARKING_ID, n_envs=2, seed=0)
    vec.reset()
    frames = vec.get_images()
    assert len(frames) == 2 and all(f.ndim == 3 and f.dtype == np.uint8 for f in frames)
    vec.close()
    pz = ParkingParallelEnv(render_mode="rgb_array")
    pz.reset(seed=0)
    assert pixel(pz.render(), pz.match.layout, *pz.match.world.victim.centre_xy()) == VICTIM
