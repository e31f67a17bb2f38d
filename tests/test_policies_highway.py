"""The highway-env bridge: KinematicsGoal observations as highway-env computes them, its
``[acceleration, steering]`` mapped onto advtest's controls, and a (tiny-budget) HER+SAC policy
trained in highway-env ``parking-v0`` loaded from its weights alone and run by ``advtest run``.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from advtest.agents.policies import PolicyError
from advtest.bridges.highway import GOAL, KinematicsGoalBridge, load_highway_zip
from advtest.envs.parking import action_space

highway_env = pytest.importorskip("highway_env")
pytest_plugins = ["pytester"]

# pytester's in-process runs restore sys.modules afterwards, and torch, onnx and onnxruntime
# cannot be imported twice in one process: import what the inner sessions need here.
import onnx  # noqa: E402, F401
import onnxruntime  # noqa: E402, F401
import stable_baselines3  # noqa: E402, F401
import torch  # noqa: E402, F401
import torch._dynamo  # noqa: E402, F401 (imported lazily by torch.manual_seed)
import tqdm.auto  # noqa: E402, F401

import advtest.agents.onnx_policy  # noqa: E402, F401
import advtest.agents.scripted  # noqa: E402, F401
import advtest.harness.lockstep  # noqa: E402, F401
import advtest.harness.study  # noqa: E402, F401

REPO = Path(__file__).resolve().parents[1]


def _frame(u: float, w: float, heading_error: float, speed_frac: float, *, rear: bool = False,
           reverse: bool = False) -> np.ndarray:
    """A victim observation whose newest frame has these values (others are zeros)."""
    obs = np.zeros(120, np.float32)
    f = obs[-24:]
    f[0], f[1] = u / 10, w / 10
    f[2], f[3] = math.cos(heading_error), math.sin(heading_error)
    f[4], f[6], f[7] = speed_frac, float(reverse), -1.0 if rear else 1.0
    return obs


class _Echo:
    def __init__(self, action: np.ndarray) -> None:
        self.action = np.asarray(action, np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.tile(self.action, (len(obs["observation"]), 1)), None


def test_observation_equals_highway_envs_own_for_the_same_relative_pose() -> None:
    """Place highway-env's goal where the bridge puts the target: the dicts must agree."""
    import gymnasium as gym

    env = gym.make("parking-v0")
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        vehicle, goal = env.unwrapped.vehicle, env.unwrapped.vehicle.goal
        vehicle.speed = 1.3 * (seed - 2)  # forwards and backwards
        obs = env.unwrapped.observation_type.observe()
        gx, gy = goal.position
        gh = goal.heading
        dx, dy = vehicle.position[0] - gx, vehicle.position[1] - gy
        c, s = math.cos(gh), math.sin(gh)
        u, w = c * dx + s * dy, -s * dx + c * dy
        error = (vehicle.heading - gh + math.pi) % (2 * math.pi) - math.pi
        frame = _frame(u, w, error, vehicle.speed / 3.0)
        bridged = KinematicsGoalBridge(None, goal=(gx, gy, gh)).goal_observation(frame)
        for key in ("observation", "achieved_goal", "desired_goal"):
            np.testing.assert_allclose(bridged[key][0], obs[key], atol=1e-5, err_msg=key)


def test_observation_places_the_target_at_a_parking_v0_goal() -> None:
    bridge = KinematicsGoalBridge(None)
    front, rear = bridge.goal_observation(np.stack([
        _frame(-3.0, 8.0, 0.2, 0.5), _frame(-3.0, 8.0, 0.2, 0.5, rear=True)]))["desired_goal"]
    gx, gy, gh = GOAL
    np.testing.assert_allclose(front, [gx / 100, gy / 100, 0, 0, math.cos(gh), math.sin(gh)],
                               atol=1e-9)
    np.testing.assert_allclose(rear[4:], [-math.cos(gh), -math.sin(gh)], atol=1e-9)
    ego = bridge.goal_observation(_frame(-3.0, 8.0, 0.2, 0.5))["observation"][0]
    assert math.hypot(ego[0] * 100 - gx, ego[1] * 100 - gy) == pytest.approx(math.hypot(3, 8))
    assert math.hypot(ego[2] * 5, ego[3] * 5) == pytest.approx(1.5)  # 0.5 of 3 m/s


@pytest.mark.parametrize("accel,speed_frac,in_reverse,want", [
    # (highway acceleration in [-1, 1], speed / max, gear engaged) -> (throttle, brake, rev)
    (0.2, 0.0, False, (0.5, 0.0, False)),     # 1 m/s^2 from standstill: forward, half throttle
    (-0.2, 0.0, False, (0.5, 0.0, True)),     # backwards from standstill: reverse gear
    (0.0, 0.0, True, (0.0, 0.0, True)),       # no acceleration: keep the gear
    (-0.4, 0.5, False, (0.0, 0.5, False)),    # -2 m/s^2 while rolling forward: half brake
    (1.0, 0.5, False, (1.0, 0.0, False)),     # 5 m/s^2: full throttle (advtest: 2 m/s^2)
    (0.4, -0.5, True, (0.0, 0.5, True)),      # +2 m/s^2 while rolling back: brake
    (-0.2, -0.5, True, (0.5, 0.0, True)),     # speeding up backwards: reverse throttle
])
def test_acceleration_becomes_throttle_brake_and_gear(accel, speed_frac, in_reverse,
                                                      want) -> None:
    bridge = KinematicsGoalBridge(None)
    obs = _frame(0, 0, 0, speed_frac, reverse=in_reverse)
    (action,) = bridge.controls(np.array([[accel, 0.0]]), obs[None])
    from advtest.spaces import to_controls

    throttle, brake, _, reverse = to_controls(action)  # the env's own decoding
    assert (throttle, brake) == pytest.approx(want[:2])
    assert bool(reverse) == want[2]


def test_steering_is_rescaled_to_advtest_max_steer_and_clipped() -> None:
    bridge = KinematicsGoalBridge(None)
    obs = np.stack([_frame(0, 0, 0, 0)] * 3)
    steer = bridge.controls(np.array([[0, 0.5], [0, -0.5], [0, 1.0]]), obs)[:, 2]
    np.testing.assert_allclose(steer, [22.5 / 35, -22.5 / 35, 1.0], atol=1e-6)
    # through predict, with a stand-in policy
    actions, _ = KinematicsGoalBridge(_Echo([0.0, 0.5])).predict(obs)
    np.testing.assert_allclose(actions[:, 2], 22.5 / 35, atol=1e-6)


@pytest.fixture(scope="module")
def her_sac_zip(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    """A HER+SAC policy trained in highway-env parking-v0 with a tiny budget (60 steps)."""
    import gymnasium as gym
    from stable_baselines3 import SAC, HerReplayBuffer

    env = gym.make("parking-v0", config={"duration": 4})
    model = SAC("MultiInputPolicy", env, replay_buffer_class=HerReplayBuffer,
                replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                buffer_size=1000, batch_size=32, learning_starts=40, gamma=0.95,
                policy_kwargs={"net_arch": [32, 32]}, device="cpu", seed=0)
    model.learn(60)
    path = tmp_path_factory.mktemp("highway") / "her_sac.zip"
    model.save(str(path))
    return path, model


def test_her_sac_zip_loads_from_weights_and_acts_like_sb3(her_sac_zip, monkeypatch) -> None:
    import stable_baselines3 as sb3

    path, model = her_sac_zip
    monkeypatch.setattr(sb3.SAC, "load", lambda *a, **k: pytest.fail("unpickling loader"))
    actor = load_highway_zip(path)
    rng = np.random.default_rng(0)
    obs = {k: rng.uniform(-1, 1, (20, 6)) for k in ("observation", "achieved_goal",
                                                   "desired_goal")}
    np.testing.assert_allclose(actor.predict(obs)[0], model.predict(obs, deterministic=True)[0],
                               atol=1e-5)


def test_the_zip_is_part_of_the_victims_identity(her_sac_zip, tmp_path: Path,
                                                 monkeypatch) -> None:
    """Two zips, or two steering maps, run by the same bridge are two victims."""
    from advtest.agents.policies import load_policy, sha256_of
    from advtest.bridges.highway import make_policy
    from advtest.envs.parking import victim_observation_space

    path, model = her_sac_zip
    other = tmp_path / "other.zip"
    model.policy.actor.mu.bias.data += 0.1
    model.save(str(other))
    model.policy.actor.mu.bias.data -= 0.1
    assert sha256_of(path) != sha256_of(other)
    shas = []
    for zip_path, steering in ((path, "angle"), (other, "angle"), (path, "angle"),
                               (path, "curvature")):
        monkeypatch.setenv("ADVTEST_HIGHWAY_POLICY", str(zip_path))
        monkeypatch.setenv("ADVTEST_HIGHWAY_STEERING", steering)
        shas.append(load_policy("advtest.bridges.highway:make_policy",
                                victim_observation_space(), action_space()).sha256)
    assert shas[0] != shas[1] and shas[0] == shas[2] and shas[3] not in shas[:3]
    monkeypatch.setenv("ADVTEST_HIGHWAY_STEERING", "sideways")
    with pytest.raises(PolicyError, match="ADVTEST_HIGHWAY_STEERING='sideways': use one of"):
        make_policy(path)


def test_a_zip_under_the_shipped_name_must_match_the_manifest(her_sac_zip, tmp_path: Path,
                                                              monkeypatch) -> None:
    import shutil

    import yaml

    from advtest import paths

    path, _ = her_sac_zip
    shipped = tmp_path / "policies"
    shipped.mkdir()
    shutil.copy(path, shipped / "highway_her_sac.zip")
    (shipped / "MANIFEST.yaml").write_text(yaml.safe_dump(
        {"policies": {"highway_her_sac.zip": {"sha256": "0" * 64}}}), encoding="utf-8")
    monkeypatch.setattr(paths, "policies_dir", lambda: shipped)
    monkeypatch.setattr("advtest.agents.policies.policies_dir", lambda: shipped)
    with pytest.raises(PolicyError, match="does not match MANIFEST.yaml"):
        load_highway_zip(shipped / "highway_her_sac.zip")


def test_non_goal_zips_are_refused(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    from advtest.envs.parking import victim_observation_space
    from advtest.train.common import dummy_env

    PPO("MlpPolicy", dummy_env(victim_observation_space(), action_space()),
        policy_kwargs={"net_arch": [8]}, device="cpu").save(str(tmp_path / "ppo.zip"))
    with pytest.raises(PolicyError, match="not a highway-env goal policy"):
        load_highway_zip(tmp_path / "ppo.zip")


def test_advtest_run_with_the_bridged_highway_policy(her_sac_zip, tmp_path: Path) -> None:
    path, _ = her_sac_zip
    out = tmp_path / "run"
    env = {**os.environ, "ADVTEST_HIGHWAY_POLICY": str(path),
           "PYTHONPATH": str(REPO)}
    env.pop("ADVTEST_TRUST_POLICIES", None)
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "adjacent_exit", "--victim",
         "advtest.bridges.highway:make_policy", "--adversary", "random", "--episodes", "3",
         "--workers", "1", "--out", str(out), "--no-progress"],
        capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 0, proc.stderr
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(records) == 3
    assert {r["victim"] for r in records} == {"advtest.bridges.highway:make_policy"}
    env.pop("ADVTEST_HIGHWAY_POLICY")
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim",
         "advtest.bridges.highway:make_policy", "--episodes", "1", "--out",
         str(tmp_path / "bad"), "--no-progress"],
        capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 1
    assert proc.stderr.strip().endswith("set ADVTEST_HIGHWAY_POLICY to the highway-env policy "
                                        "zip to bridge (e.g. ADVTEST_HIGHWAY_POLICY=her_sac.zip)")



def test_pytest_gate_with_the_bridged_highway_policy(her_sac_zip, pytester: pytest.Pytester,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    import re
    import textwrap

    path, _ = her_sac_zip
    monkeypatch.setenv("ADVTEST_HIGHWAY_POLICY", str(path))
    text = (REPO / "scenarios" / "nominal.yaml").read_text()
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    pytester.makefile(".yaml", gate=text + textwrap.dedent("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.9}
    """))
    result = pytester.runpytest_subprocess("gate.yaml", "--advtest-victim",
                                "advtest.bridges.highway:make_policy", "--advtest-episodes", "16",
                                "-p", "no:randomly")
    # 60 training steps do not make a parker: the gate runs and fails on the data.
    result.assert_outcomes(failed=1)
    result.stdout.fnmatch_lines(["*advtest gate success_rate>=0.9 violated*",
                                 "*victim advtest.bridges.highway:make_policy*"])


def test_curvature_steering_follows_highway_envs_turning_circle() -> None:
    """``curvature``: advtest's car (wheelbase 2.7 m) turns on highway-env's circle."""
    bridge = KinematicsGoalBridge(None, steering="curvature")
    obs = np.stack([_frame(0, 0, 0, 0)] * 3)
    steer = bridge.controls(np.array([[0, 1.0], [0, -0.5], [0, 0.0]]), obs)[:, 2]
    for command, got in zip((1.0, -0.5, 0.0), steer, strict=True):
        angle = command * math.radians(45)
        beta = math.atan(math.tan(angle) / 2)
        highway_curvature = math.sin(beta) / 2.5  # 5 m car, half its length
        assert math.tan(got * math.radians(35)) / 2.7 == pytest.approx(highway_curvature)
    assert abs(steer[0]) < 1  # highway-env's full lock is within advtest's 35 deg
    with pytest.raises(PolicyError, match="unknown highway-env steering map 'nope'"):
        KinematicsGoalBridge(None, steering="nope")
