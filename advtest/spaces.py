"""The policy-facing contract: observation and action spaces, and what an action means.

This module sits on the ground floor (numpy and gymnasium only) so that every layer above it,
the envs, the harness, agents and trainers, reads one definition.

Action (both roles, env version 1): four components, each in [-1, 1]:

==========  =======================================================================
component   meaning
==========  =======================================================================
0 throttle  ``max(a0, 0)`` of ``max_accel`` in the gear's direction
1 brake     ``max(a1, 0)`` of ``max_brake``
2 steer     fraction of ``max_steer``, + = left (counter-clockwise)
3 gear      reverse when ``a3 > 0``, forward otherwise
==========  =======================================================================

Out-of-range values are clipped into the box by the envs; a non-finite action raises
``ValueError`` in the envs and ends the episode as ``policy_fault`` in the harness.

Why the dead zones: the zero action is then "coast" (no throttle, no brake, wheels straight,
forward gear), as a fresh Gaussian policy's mean is, so exploration moves the car. With an
affine map (``(a + 1) / 2``) the zero action brakes harder than it throttles and an untrained
adversary stays in its slot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import gymnasium as gym
import numpy as np

#: Version of the dynamics, observations, actions and rewards (the env ids' ``-vN``).
ENV_VERSION = 1

#: Frames stacked in every observation (current and N-1 previous), as in the paper.
N_FRAMES = 5
N_RAYS = 16
#: Victim frame: pose in the target frame (2), heading error (2), motion (3), alignment (1),
#: range sensor (16).
VICTIM_FRAME = 8 + N_RAYS
#: Adversary frame (paper eq. 1): dist(V, tgt), dist(A, V), then D_A = position in the target
#: frame (2), heading (2), longitudinal and lateral acceleration, speed, yaw rate, gear.
ADVERSARY_FRAME = 11
POSITION_SCALE_M = 10.0
RANGE_MAX_M = 10.0

ACTION_LOW = np.full(4, -1.0, dtype=np.float32)
ACTION_HIGH = np.full(4, 1.0, dtype=np.float32)


def action_space() -> gym.spaces.Box:
    """The 4 normalised controls of either car (see the module docstring)."""
    return gym.spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)


def to_controls(action: Sequence[float] | np.ndarray | None) -> tuple[float, float, float, float]:
    """Physical controls ``(throttle [0,1], brake [0,1], steer [-1,1], reverse 0/1)``.

    None (or an empty action) brakes fully with the wheels straight in forward gear.
    """
    if action is None or len(action) == 0:
        return 0.0, 1.0, 0.0, 0.0
    if isinstance(action, np.ndarray) and action.dtype.kind == "f":
        values = action[:4].tolist()  # the same Python floats as float(v), at a fraction
    else:
        values = [float(v) for v in action[:4]]
    a0, a1, a2, a3 = values
    # Clipped to [-1, 1], then throttle and brake to [0, 1] (written out: a generator here
    # cost as much as the rest of the conversion).
    return (max(min(max(a0, -1.0), 1.0), 0.0), max(min(max(a1, -1.0), 1.0), 0.0),
            min(max(a2, -1.0), 1.0), 1.0 if a3 > 0.0 else 0.0)


def to_controls_batch(actions: np.ndarray) -> list[tuple[float, float, float, float]]:
    """``[to_controls(row) for row in actions]`` for a float ``(N, >= 4)`` array, the same floats.

    Each comparison is the one ``to_controls`` makes, as a ``np.where`` over the batch: Python's
    ``max(x, lo)`` is ``x`` unless ``lo > x`` (so ``-0.0`` and NaN pass through as there), and
    ``min(x, hi)`` is ``x`` unless ``hi < x``.
    """
    a = np.asarray(actions)[:, :4]
    clipped = np.where(a < -1.0, -1.0, a)
    clipped = np.where(clipped > 1.0, 1.0, clipped)
    pedals = np.where(clipped[:, :2] < 0.0, 0.0, clipped[:, :2])
    reverse = np.where(a[:, 3] > 0.0, 1.0, 0.0)
    return list(zip(pedals[:, 0].tolist(), pedals[:, 1].tolist(), clipped[:, 2].tolist(),
                    reverse.tolist(), strict=True))


def from_controls(throttle: float, brake: float, steer: float, reverse: bool | float) -> np.ndarray:
    """The normalised action for physical controls (inverse of ``to_controls``)."""
    return np.array(
        [min(max(throttle, 0.0), 1.0), min(max(brake, 0.0), 1.0),
         min(max(steer, -1.0), 1.0), 1.0 if float(reverse) > 0.5 else -1.0],
        dtype=np.float32,
    )


def checked_action(action: np.ndarray | Sequence[float]) -> list[float]:
    """An action as 4 floats clipped to the box; ValueError unless 4 finite numbers."""
    values = np.asarray(action, dtype=np.float32).reshape(-1).tolist()
    if len(values) != 4 or not all(map(math.isfinite, values)):
        raise ValueError(f"action must be 4 finite floats, got {action!r}")
    return [min(max(v, -1.0), 1.0) for v in values]


def victim_observation_space() -> gym.spaces.Box:
    """Stacked victim frames; each frame's values are scaled to about [-1, 1] by design.

    Frame layout (``VICTIM_FRAME`` floats): target-frame position u, w [/10 m]; cos, sin of the
    heading error to the target pose; speed [/max]; steer [/max]; reverse gear (0/1); alignment
    (+1 front, -1 rear); 16 range readings [/10 m].
    """
    frame_low = np.array([-10, -10, -1, -1, -1, -1, 0, -1] + [0] * (VICTIM_FRAME - 8), np.float32)
    frame_high = np.array([10, 10, 1, 1, 1, 1, 1, 1] + [1] * (VICTIM_FRAME - 8), np.float32)
    return gym.spaces.Box(np.tile(frame_low, N_FRAMES), np.tile(frame_high, N_FRAMES),
                          dtype=np.float32)


def adversary_observation_space() -> gym.spaces.Box:
    """Stacked O_A frames (paper eq. 1), each scaled to about [-1, 1].

    Frame: dist(V, tgt), dist(A, V) [/10 m]; A's target-frame position [/10 m]; cos/sin of
    its heading; longitudinal/lateral acceleration [/max brake]; speed [/max]; yaw rate
    [rad/s]; reverse gear.
    """
    low = np.array([0, 0, -10, -10, -1, -1, -5, -5, -1, -5, 0], np.float32)
    high = np.array([10, 10, 10, 10, 1, 1, 5, 5, 1, 5, 1], np.float32)
    return gym.spaces.Box(np.tile(low, N_FRAMES), np.tile(high, N_FRAMES), dtype=np.float32)
