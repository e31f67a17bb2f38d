"""A bridge for policies trained in highway-env's ``parking-v0``.

highway-env's parking policies observe a ``KinematicsGoal`` dict, ``observation``,
``achieved_goal`` and ``desired_goal``, each the six features ``x, y, vx, vy, cos_h, sin_h``
divided by the scales ``100, 100, 5, 5, 1, 1`` (metres, m/s), and act with ``[acceleration,
steering]`` in [-1, 1], mapped onto +-5 m/s^2 and +-45 deg (``parking-v0``'s defaults).

``KinematicsGoalBridge`` presents advtest's world that way. From the newest frame of the
victim's observation (see ``advtest spec victim``) it rebuilds the victim's pose and speed
relative to the target slot and places that slot at one of ``parking-v0``'s goal spots, a
slot centre at (2, 14) m whose heading +90 deg points into the slot, so the policy sees a pose
relative to its goal as it saw them in training. Nose-in (``front``) targets have that goal
heading; reverse-in (``rear``) targets the opposite one, which ``parking-v0`` never asks for.
Its ``[acceleration, steering]`` becomes advtest's controls: acceleration along the motion is
throttle in that direction's gear, against it brake, and from standstill the gear follows its
sign; the steering angle is divided by the victim's ``max_steer`` and clipped.

What does not transfer, by construction: the goal observation sees no parked car, wall or
adversary (it is blind to the range sensor); highway-env's car is 5.0 x 2.0 m with no speed
limit at parking speeds, advtest's 4.5 x 1.8 m limited to 3 m/s forward and 2 m/s reverse,
with a steering-rate limit highway-env does not have.

Use: ``ADVTEST_HIGHWAY_POLICY=her_sac.zip advtest run adjacent_exit --victim
advtest.bridges.highway:make_policy``. The zip (SB3 SAC or TD3 ``MultiInputPolicy``, as HER
training saves it) is loaded from its weights alone, without unpickling.
"""

from __future__ import annotations

import hashlib
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from advtest.agents.policies import (
    MlpActor,
    PolicyError,
    _NeedsUnpickling,
    _policy_kwargs,
    _read_state,
    _zip_members,
    algorithm_of,
    read_policy_file,
    sha256_of,
    verify_shipped,
    zip_metadata,
)
from advtest.envs.core import N_FRAMES, POSITION_SCALE_M, VICTIM_FRAME
from advtest.envs.parking import action_space
from advtest.scenario.spec import VehicleSpec
from advtest.spec_contract import observation_space

# torch only when an SB3 actor is converted.

FEATURES = ("x", "y", "vx", "vy", "cos_h", "sin_h")
SCALES = np.array([100.0, 100.0, 5.0, 5.0, 1.0, 1.0])
#: parking-v0's ContinuousAction ranges.
ACCELERATION_RANGE_M_S2 = 5.0
STEERING_RANGE_RAD = math.radians(45.0)
#: A parking-v0 goal spot: slot centre (m) and the heading that points into the slot (rad).
GOAL = (2.0, 14.0, math.pi / 2)
STOPPED_M_S = 0.05
#: Environment variable naming the zip ``make_policy`` loads.
POLICY_ENV = "ADVTEST_HIGHWAY_POLICY"
#: Environment variable choosing the steering map (``angle``, the default, or ``curvature``).
STEERING_ENV = "ADVTEST_HIGHWAY_STEERING"
STEERING_MODES = ("angle", "curvature")
#: highway-env's car length (m), which is also its bicycle model's wheelbase.
HIGHWAY_LENGTH_M = 5.0
#: Dict keys in the order SB3's CombinedExtractor concatenates them (gymnasium sorts them).
KEYS = ("achieved_goal", "desired_goal", "observation")


def _vehicle_defaults() -> dict[str, float]:
    v = VehicleSpec()
    return {"max_speed": v.max_speed, "max_steer_rad": math.radians(v.max_steer),
            "wheelbase": v.wheelbase,
            "max_accel": v.max_accel, "max_brake": v.max_brake}


class KinematicsGoalBridge:
    """An advtest victim made of a highway-env ``parking-v0`` policy.

    Args:
        policy: Takes a dict of ``(B, 6)`` arrays (``observation``, ``achieved_goal``,
            ``desired_goal``) and returns ``(B, 2)`` actions in [-1, 1], like SB3's ``predict``.
        goal: ``(x, y, heading)`` of the highway-env goal the target slot is placed at.
        max_speed: The victim's ``vehicle.max_speed`` (m/s), to unscale observed speed.
        max_steer_rad: The victim's ``vehicle.max_steer`` (rad).
        max_accel: The victim's ``vehicle.max_accel`` (m/s^2).
        max_brake: The victim's ``vehicle.max_brake`` (m/s^2).
        action_low: Lower bounds of advtest's action box (default: the env's).
        action_high: Upper bounds of advtest's action box (default: the env's).
        steering: ``angle`` passes highway-env's steering angle on (clipped to advtest's
            ``max_steer``); ``curvature`` passes the angle at which advtest's car (wheelbase
            ``wheelbase``) follows the curvature highway-env's car would at that angle (a
            5 m car in its bicycle model turns wider than advtest's 2.7 m wheelbase).
        wheelbase: The victim's ``vehicle.wheelbase`` (m), for ``curvature``.
    """

    def __init__(self, policy: Any, *, goal: tuple[float, float, float] = GOAL,
                 max_speed: float | None = None, max_steer_rad: float | None = None,
                 max_accel: float | None = None, max_brake: float | None = None,
                 action_low: np.ndarray | None = None,
                 action_high: np.ndarray | None = None, steering: str = "angle",
                 wheelbase: float | None = None) -> None:
        if steering not in STEERING_MODES:
            raise PolicyError(f"unknown highway-env steering map {steering!r}; use one of "
                              f"{', '.join(STEERING_MODES)}")
        d = _vehicle_defaults()
        self.steering = steering
        self.wheelbase = wheelbase or d["wheelbase"]
        self.policy = policy
        #: sha256 of the weights file behind ``policy`` and the steering map (set by
        #: ``make_policy``).
        self.content_sha256: str | None = None
        self.goal = goal
        self.max_speed = max_speed or d["max_speed"]
        self.max_steer_rad = max_steer_rad or d["max_steer_rad"]
        self.max_accel = max_accel or d["max_accel"]
        self.max_brake = max_brake or d["max_brake"]
        space = action_space()
        self.low = np.asarray(space.low if action_low is None else action_low, np.float32)
        self.high = np.asarray(space.high if action_high is None else action_high, np.float32)
        self.observation_space = observation_space("victim")
        self.action_space = space

    # -- observations ----------------------------------------------------------------------
    def goal_observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """highway-env ``KinematicsGoal`` dicts for a batch of advtest victim observations."""
        obs = np.asarray(observation, np.float64).reshape(-1, N_FRAMES * VICTIM_FRAME)
        frame = obs[:, -VICTIM_FRAME:]  # the newest frame
        u, w = frame[:, 0] * POSITION_SCALE_M, frame[:, 1] * POSITION_SCALE_M
        heading_error = np.arctan2(frame[:, 3], frame[:, 2])
        speed = frame[:, 4] * self.max_speed
        rear = frame[:, 7] < 0
        gx, gy, gh = self.goal
        c, s = math.cos(gh), math.sin(gh)
        x, y = gx + c * u - s * w, gy + s * u + c * w
        target_heading = gh + np.where(rear, math.pi, 0.0)
        heading = target_heading + heading_error
        ego = np.stack([x, y, speed * np.cos(heading), speed * np.sin(heading),
                        np.cos(heading), np.sin(heading)], axis=1) / SCALES
        goal = np.stack([np.full_like(x, gx), np.full_like(x, gy), np.zeros_like(x),
                         np.zeros_like(x), np.cos(target_heading), np.sin(target_heading)],
                        axis=1) / SCALES
        return {"observation": ego, "achieved_goal": ego.copy(), "desired_goal": goal}

    # -- actions ---------------------------------------------------------------------------
    def controls(self, action: np.ndarray, observation: np.ndarray) -> np.ndarray:
        """The advtest actions (B, 4) for highway-env [acceleration, steering] actions (B, 2)."""
        a = np.clip(np.asarray(action, np.float64).reshape(-1, 2), -1.0, 1.0)
        frame = np.asarray(observation, np.float64).reshape(len(a), -1)[:, -VICTIM_FRAME:]
        speed, in_reverse = frame[:, 4] * self.max_speed, frame[:, 6] > 0.5
        accel = a[:, 0] * ACCELERATION_RANGE_M_S2
        angle = a[:, 1] * STEERING_RANGE_RAD
        if self.steering == "curvature":
            # highway-env's bicycle turns with curvature sin(beta) / (L / 2), beta = atan(tan(
            # angle) / 2), L its car's length; advtest's with tan(angle) / wheelbase.
            curvature = np.sin(np.arctan(np.tan(angle) / 2)) / (HIGHWAY_LENGTH_M / 2)
            angle = np.arctan(self.wheelbase * curvature)
        steer = np.clip(angle / self.max_steer_rad, -1.0, 1.0)
        moving_back = speed < -STOPPED_M_S
        stopped = np.abs(speed) <= STOPPED_M_S
        # The gear: the motion's direction; from standstill the sign of the acceleration
        # (no acceleration: keep the gear engaged, so that no gear change is counted).
        reverse = np.where(stopped, np.where(np.abs(accel) < 1e-6, in_reverse, accel < 0),
                           moving_back)
        along = np.where(reverse, -accel, accel)  # acceleration in the gear's direction
        throttle = np.clip(along / self.max_accel, 0.0, 1.0)
        brake = np.clip(-along / self.max_brake, 0.0, 1.0)
        out = np.empty((len(a), 4), np.float32)
        # advtest's map: throttle = max(a0, 0), brake = max(a1, 0) (advtest.spaces).
        out[:, 0] = throttle
        out[:, 1] = brake
        out[:, 2] = steer
        out[:, 3] = np.where(reverse, self.high[3], self.low[3])
        return out

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """The advtest actions for advtest victim observations (one or a batch)."""
        obs = np.asarray(observation, np.float32)
        single = obs.ndim == 1
        batch = obs.reshape(-1, obs.shape[-1])
        action, _ = self.policy.predict(self.goal_observation(batch), deterministic=True)
        out = self.controls(action, batch)
        return (out[0] if single else out), None


class DictMlpActor:
    """An SB3 SAC/TD3 ``MultiInputPolicy`` actor over KinematicsGoal dicts, in numpy."""

    def __init__(self, actor: MlpActor) -> None:
        self.actor = actor

    def predict(self, observation: dict[str, np.ndarray], state: Any = None,
                episode_start: Any = None, deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for a dict of ``(B, 6)`` arrays (or of ``(6,)`` arrays)."""
        parts = [np.asarray(observation[k], np.float32) for k in KEYS]
        single = parts[0].ndim == 1
        x = np.concatenate([p.reshape(-1, p.shape[-1]) for p in parts], axis=1)
        actions, _ = self.actor.predict(x)
        return (actions[0] if single else actions), None


def load_highway_zip(path: Path) -> DictMlpActor:
    """The actor of a highway-env HER SAC/TD3 zip, from its weights alone (no unpickling)."""
    import torch.nn as nn

    label = str(path)
    data = read_policy_file(path)
    verify_shipped(path, data)  # policies/highway_her_sac.zip must match its manifest sha256
    archive = _zip_members(data, label)
    meta = zip_metadata(archive, label)
    algorithm, _ = algorithm_of(meta)
    space = meta.get("observation_space") or {}
    if algorithm not in ("SAC", "TD3") or "Dict" not in str(space.get(":type:")):
        raise PolicyError(f"{label}: not a highway-env goal policy (SB3 SAC or TD3 with a Dict "
                          f"observation); its metadata names {algorithm or 'no algorithm'} with "
                          f"{space.get(':type:')}")
    for key in KEYS:
        if f"'{key}': Box(-inf, inf, (6,)" not in str(space.get("spaces")):
            raise PolicyError(f"{label}: its observation has no 6-feature {key!r} entry "
                              f"(KinematicsGoal {', '.join(FEATURES)})")
    try:
        kwargs = _policy_kwargs(meta, None)
    except _NeedsUnpickling as reason:
        raise PolicyError(f"{label}: cannot be loaded from its weights alone ({reason})"
                          ) from None
    activation = kwargs.get("activation_fn", nn.ReLU).__name__
    state = _read_state(archive, label)
    prefix = "actor.latent_pi." if algorithm == "SAC" else "actor.mu."
    indices = sorted({int(k[len(prefix):].split(".")[0]) for k in state if k.startswith(prefix)})
    layers = []
    for i in indices:
        weight, bias = state.get(f"{prefix}{i}.weight"), state.get(f"{prefix}{i}.bias")
        if weight is None or bias is None:
            raise PolicyError(f"{label}: unexpected actor layer {prefix}{i}")
        layers.append((weight.numpy().T.astype(np.float32), bias.numpy().astype(np.float32),
                       activation))
    if algorithm == "SAC":
        mu_w, mu_b = state.get("actor.mu.weight"), state.get("actor.mu.bias")
        if mu_w is None or mu_b is None:
            raise PolicyError(f"{label}: no actor.mu layer")
        layers.append((mu_w.numpy().T.astype(np.float32), mu_b.numpy().astype(np.float32),
                       "Tanh"))
    elif layers:
        layers[-1] = (layers[-1][0], layers[-1][1], "Tanh")
    if not layers or layers[0][0].shape[0] != 3 * len(FEATURES) or layers[-1][0].shape[1] != 2:
        raise PolicyError(f"{label}: its actor does not map 18 goal features to 2 actions")
    return DictMlpActor(MlpActor(layers, "unscale", np.array([-1.0, -1.0]),
                                 np.array([1.0, 1.0])))


def make_policy(path: str | os.PathLike[str] | None = None) -> KinematicsGoalBridge:
    """The bridge around the highway-env zip ``path`` (default: ``$ADVTEST_HIGHWAY_POLICY``)."""
    chosen = path if path is not None else os.environ.get(POLICY_ENV)
    if not chosen:
        raise PolicyError(f"set {POLICY_ENV} to the highway-env policy zip to bridge "
                          f"(e.g. {POLICY_ENV}=her_sac.zip)")
    steering = os.environ.get(STEERING_ENV, "angle") or "angle"
    if steering not in STEERING_MODES:
        raise PolicyError(f"{STEERING_ENV}={steering!r}: use one of {', '.join(STEERING_MODES)}")
    bridge = KinematicsGoalBridge(load_highway_zip(Path(chosen)), steering=steering)
    # The zip's content and the steering map are part of the victim's identity (records'
    # victim_sha256, the attack cache): see advtest.agents.imported.load_imported.
    bridge.content_sha256 = hashlib.sha256(
        f"{sha256_of(Path(chosen))}:steering={steering}".encode()).hexdigest()
    return bridge
