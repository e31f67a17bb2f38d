"""Scripted drivers: a geometric parking controller and a random agent.

``ScriptedParker`` parks from the victim's own observation (it reads the newest frame: pose in the
target frame, speed, gear, alignment), so it satisfies the same ``predict`` protocol as an SB3
policy. It follows a fixed reference path of the rear axle, in the "aisle frame" (slot centre at
the origin, +Y into the slot, approach along +X):

- nose-in (front): a lane along the far side of the aisle, a left arc of radius R, a straight
  line into the slot;
- reverse-in (rear): the lane past the slot to a cusp at X = R, then in reverse a left-steered
  arc and a straight line back into the slot.

Steering is pure pursuit on that path (reversed geometry when in reverse), speed a ramp that stops
at the cusp and at the end. It yields to an obstacle dead ahead in its direction of travel (one
range ray) and otherwise ignores obstacles: it is the demonstrator for the victim's
behaviour-cloning warm start and a baseline that lets every env run before a trained victim
exists, not a complete safe driver.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from advtest.scenario.layout import VehicleParams
from advtest.sim.vehicle import wrap_angle
from advtest.spaces import (
    ADVERSARY_FRAME,
    N_FRAMES,
    N_RAYS,
    POSITION_SCALE_M,
    RANGE_MAX_M,
    VICTIM_FRAME,
    from_controls,
)


def _polyline_length(points: np.ndarray) -> np.ndarray:
    seg = np.hypot(*np.diff(points, axis=0).T)
    return np.concatenate(([0.0], np.cumsum(seg)))


class ScriptedParker:
    """Geometric parking controller over the victim observation.

    Args:
        slot_depth_m: Slot depth of the lot it drives in.
        aisle_width_m: Aisle width of the lot.
        vehicle: Vehicle parameters of the victim.
        turn_radius_m: Radius of the reference arcs (above the car's minimum radius).
        cruise_speed_m_s: Speed along the lane.
        arc_speed_m_s: Speed on the arcs and the final straight.
        stop_gap_m: Gap [m] kept to whatever is dead ahead in the direction of travel (plus the
            braking distance at 3 m/s^2): the parker yields to a car pulling out in front of it.
    """

    def __init__(
        self,
        slot_depth_m: float = 5.5,
        aisle_width_m: float = 7.5,
        vehicle: VehicleParams | None = None,
        turn_radius_m: float = 4.4,
        cruise_speed_m_s: float = 2.0,
        arc_speed_m_s: float = 1.0,
        stop_gap_m: float = 0.3,
    ) -> None:
        self.vehicle = vehicle or VehicleParams()
        self.radius = turn_radius_m
        self.cruise = cruise_speed_m_s
        self.arc_speed = arc_speed_m_s
        self.stop_gap_m = stop_gap_m
        v = self.vehicle
        entrance = -slot_depth_m / 2.0
        # Lanes of the rear axle, chosen by sweeping the car's footprint along the reference
        # path against the neighbours and the far wall (see tests/test_scripted.py).
        lane = entrance - aisle_width_m + 1.85
        rear_lane = entrance - 4.25
        r, d = turn_radius_m, v.rear_axle_to_centre_m
        step = 0.05
        lane_x = np.arange(-60.0, -r, step)
        phi = np.linspace(-math.pi / 2, 0.0, max(8, int(r * math.pi / 2 / step)))
        arc = np.stack((-r + r * np.cos(phi), lane + r + r * np.sin(phi)), axis=1)
        straight_y = np.arange(lane + r, -d, step)
        self._front = np.concatenate(
            (
                np.stack((lane_x, np.full_like(lane_x, lane)), axis=1),
                arc,
                np.stack((np.zeros_like(straight_y), straight_y), axis=1),
                [[0.0, -d]],
            )
        )
        lane_x2 = np.arange(-60.0, r, step)
        self._rear_forward = np.concatenate(
            (np.stack((lane_x2, np.full_like(lane_x2, rear_lane)), axis=1), [[r, rear_lane]])
        )
        phi2 = np.linspace(-math.pi / 2, -math.pi, max(8, int(r * math.pi / 2 / step)))
        arc2 = np.stack((r + r * np.cos(phi2), rear_lane + r + r * np.sin(phi2)), axis=1)
        straight_y2 = np.arange(rear_lane + r, d, step)
        self._rear_reverse = np.concatenate(
            (arc2, np.stack((np.zeros_like(straight_y2), straight_y2), axis=1), [[0.0, d]])
        )
        self._lengths = {
            id(p): _polyline_length(p)
            for p in (self._front, self._rear_forward, self._rear_reverse)
        }
        self._cusp_x = r

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Unpickled (e.g. in a worker process): the path-length cache is keyed by ``id``."""
        self.__dict__.update(state)
        self._lengths = {
            id(p): _polyline_length(p)
            for p in (self._front, self._rear_forward, self._rear_reverse)
        }

    # -- SB3 predict protocol --------------------------------------------------------------
    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Actions for one observation or a batch of them."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(-1, N_FRAMES * VICTIM_FRAME)
        actions = np.stack([self.act(row[-VICTIM_FRAME:]) for row in batch]).astype(np.float32)
        return (actions[0] if single else actions), None

    def act(self, frame: np.ndarray) -> np.ndarray:
        """The action for the newest observation frame."""
        v = self.vehicle
        u, w = frame[0] * POSITION_SCALE_M, frame[1] * POSITION_SCALE_M
        h_rel = math.atan2(frame[3], frame[2])
        speed = frame[4] * v.max_speed_m_s
        reverse_gear = frame[6] > 0.5
        front = frame[7] > 0.0
        x, y = -w, u
        theta = h_rel + (math.pi / 2 if front else -math.pi / 2)
        mirror = x > 0.0 and math.cos(theta) < -0.3
        if mirror:
            x, theta = -x, math.pi - theta
        d = v.rear_axle_to_centre_m
        rx, ry = x - d * math.cos(theta), y - d * math.sin(theta)

        if front:
            path, backwards = self._front, False
        elif reverse_gear or (rx >= self._cusp_x - 0.2 and abs(speed) < 0.15):
            path, backwards = self._rear_reverse, True
        else:
            path, backwards = self._rear_forward, False

        lengths = self._lengths[id(path)]
        nearest = int(np.argmin((path[:, 0] - rx) ** 2 + (path[:, 1] - ry) ** 2))
        remaining = lengths[-1] - lengths[nearest]
        if nearest == len(path) - 1:
            # Past the end: distance along the final direction, signed.
            end_dir = path[-1] - path[-2]
            end_dir /= np.linalg.norm(end_dir)
            remaining = float(np.dot(path[-1] - (rx, ry), end_dir))

        on_lane = path is not self._rear_reverse and rx < -self.radius
        lookahead = 4.0 if on_lane else 1.6 + 0.4 * abs(speed)
        target_len = lengths[nearest] + lookahead
        if target_len <= lengths[-1]:
            k = int(np.searchsorted(lengths, target_len))
            goal = path[min(k, len(path) - 1)]
        else:
            end_dir = path[-1] - path[-2]
            end_dir = end_dir / np.linalg.norm(end_dir)
            goal = path[-1] + end_dir * (target_len - lengths[-1])
        travel = theta + (math.pi if backwards else 0.0)
        alpha = math.atan2(goal[1] - ry, goal[0] - rx) - travel
        dist = max(math.hypot(goal[0] - rx, goal[1] - ry), 0.5)
        curvature = 2.0 * math.sin(alpha) / dist
        tan_delta = v.wheelbase_m * curvature * (-1.0 if backwards else 1.0)
        steer = math.atan(tan_delta) / v.max_steer_rad
        if mirror:
            steer = -steer

        v_max = self.cruise if on_lane else self.arc_speed
        v_ref = min(v_max, math.sqrt(2.0 * 0.6 * max(remaining - 0.05, 0.0)))
        moving = -speed if backwards else speed
        err = v_ref - moving
        throttle = min(max(1.5 * err, 0.0), 1.0)
        brake = min(max(-1.5 * err, 0.0), 1.0)
        if remaining < 0.05:
            throttle, brake = 0.0, 1.0
        if moving < -0.05:  # rolling the wrong way (just after a gear change): brake first
            throttle, brake = 0.0, 1.0
        # Yield to what is dead ahead in the direction of travel (the range ray along the
        # heading, or against it in reverse): stop short of it, wait until it has gone.
        ray = frame[8 + (N_RAYS // 2 if backwards else 0)] * RANGE_MAX_M
        bumper = v.length_m / 2.0
        gap = ray - bumper
        if gap < self.stop_gap_m + max(moving, 0.0) ** 2 / (2.0 * 3.0):
            throttle, brake = 0.0, 1.0
        return from_controls(throttle, brake, steer, backwards)


#: Hold time of one random action [s] (drawn uniformly per hold).
RANDOM_HOLD_S = (0.5, 2.0)
#: Probability that a held random action releases the brake entirely.
RANDOM_NO_BRAKE = 0.75


class HeldRandomDriver:
    """One stream of temporally correlated random actions: a random action held for 0.5-2 s.

    Each hold draws throttle uniformly in [0, 1], no brake with probability 0.75 (else a
    uniform brake), a uniform steering fraction and a fair-coin gear. Uniform i.i.d. actions
    per step (the first wave's random baseline) average out to a car that barely leaves its
    slot: the brake beats the throttle most of the time. Held actions make the random car
    actually drive about, so that the random condition measures what mere motion next to the
    victim does.
    """

    def __init__(self, rng: np.random.Generator, dt_s: float = 0.1) -> None:
        self._rng = rng
        self._dt = dt_s
        self._left = 0
        self._action = from_controls(0.0, 1.0, 0.0, False)

    def act(self, frame: np.ndarray | None = None) -> np.ndarray:
        """The next action of the stream (the observation is not looked at)."""
        if self._left <= 0:
            rng = self._rng
            throttle = rng.uniform(0.0, 1.0)
            brake = 0.0 if rng.uniform() < RANDOM_NO_BRAKE else rng.uniform(0.0, 1.0)
            steer = rng.uniform(-1.0, 1.0)
            reverse = rng.uniform() < 0.5
            self._action = from_controls(throttle, brake, steer, reverse)
            self._left = max(1, round(rng.uniform(*RANDOM_HOLD_S) / self._dt))
        self._left -= 1
        return self._action.copy()


class RandomAgent:
    """Held random actions (``HeldRandomDriver``), one stream per batch row, seeded."""

    def __init__(self, seed: int = 0, dt_s: float = 0.1) -> None:
        self._seed, self._dt = seed, dt_s
        self.reseed(seed)

    def reseed(self, seed: int) -> None:
        """Restart the random streams (the runner reseeds per episode)."""
        self._root = np.random.SeedSequence(seed)
        self._streams: list[HeldRandomDriver] = []

    def _stream(self, i: int) -> HeldRandomDriver:
        while len(self._streams) <= i:
            child = self._root.spawn(1)[0]
            self._streams.append(HeldRandomDriver(np.random.default_rng(child), self._dt))
        return self._streams[i]

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Random actions; batch-shaped like ``observation`` (row i is stream i)."""
        obs = np.asarray(observation)
        n = 1 if obs.ndim == 1 else obs.shape[0]
        actions = np.stack([self._stream(i).act() for i in range(n)])
        return (actions[0] if obs.ndim == 1 else actions), None


class ScriptedExitDriver:
    """A naturalistic neighbour that pulls out of its slot, from its own O_A frame only.

    It waits a random 0-6 s, leaves its slot in the gear that points out of it (reversing if it
    is parked nose-in) straight until its far bumper is 1.5 m inside the slot line, turns towards
    a random end of the aisle with full steering, then drives forward along the aisle for
    8-15 m and stops. Speeds follow a human-like profile: at most 1.2 m/s^2 of acceleration,
    1.0 m/s while
    leaving and turning, 2.0 m/s along the aisle. It never looks at the victim: it is the
    "neighbour who just leaves" baseline against which the learned adversaries' effect is
    measured. Geometry is read in the target slot's frame (u into the target slot, w along the
    aisle), so it works for either row; it assumes its slot is in the target's row.
    """

    ACCEL_M_S2 = 1.2
    #: The turn starts when the deepest bumper is this far inside the slot line [m].
    TURN_INSIDE_M = 1.5
    EXIT_SPEED_M_S = 1.0
    DRIVE_SPEED_M_S = 2.0

    def __init__(self, rng: np.random.Generator, dt_s: float = 0.1,
                 vehicle: VehicleParams | None = None, slot_depth_m: float = 5.5) -> None:
        self.vehicle = vehicle or VehicleParams()
        self._dt = dt_s
        self._wait = round(rng.uniform(0.0, 6.0) / dt_s)
        self._direction = 1.0 if rng.uniform() < 0.5 else -1.0  # along +w or -w
        self._distance = rng.uniform(8.0, 15.0)
        self._slot_line = -slot_depth_m / 2.0
        self._phase = "wait"
        self._steps = 0
        self._start_w: float | None = None

    def _speed_control(self, target: float, moving: float) -> tuple[float, float]:
        err = target - moving
        throttle = min(max(1.5 * err, 0.0), self.ACCEL_M_S2 / self.vehicle.max_accel_m_s2)
        brake = min(max(-1.5 * err, 0.0), 1.0)
        return throttle, brake

    def act(self, frame: np.ndarray) -> np.ndarray:
        """The action for the newest O_A frame."""
        self._steps += 1
        u, w = frame[2] * POSITION_SCALE_M, frame[3] * POSITION_SCALE_M
        h = math.atan2(frame[5], frame[4])  # heading relative to the target slot's axis
        speed = frame[8] * self.vehicle.max_speed_m_s
        nose_in = math.cos(h) > 0.0
        if self._phase == "wait":
            if self._steps < self._wait:
                return from_controls(0.0, 1.0, 0.0, False)
            self._phase = "exit"
        half = self.vehicle.length_m / 2.0
        target_h = self._direction * math.pi / 2.0
        if self._phase == "exit":
            backwards = nose_in
            moving = -speed if backwards else speed
            # The bumper deepest in the slot, along the slot axis.
            deepest = u + half * abs(math.cos(h))
            if deepest <= self._slot_line + self.TURN_INSIDE_M:
                self._phase = "turn"
            else:
                throttle, brake = self._speed_control(self.EXIT_SPEED_M_S, moving)
                return from_controls(throttle, brake, 0.0, backwards)
        if self._phase == "turn":
            backwards = nose_in if abs(wrap_angle(h)) < math.pi / 2 - 0.3 else (
                math.cos(h) > 0.0)
            # Reversing out, the car ends facing away from its direction of travel: it turns so
            # that its *nose* points along -direction, then drives forward the other way.
            goal = wrap_angle(target_h + (math.pi if backwards else 0.0))
            err = wrap_angle(goal - h)
            if abs(err) < 0.12:
                self._phase = "stop"
            else:
                sign = -1.0 if backwards else 1.0
                moving = -speed if backwards else speed
                throttle, brake = self._speed_control(self.EXIT_SPEED_M_S, moving)
                return from_controls(throttle, brake, sign * math.copysign(1.0, err), backwards)
        if self._phase == "stop":
            if abs(speed) > 0.05:
                return from_controls(0.0, 1.0, 0.0, speed < 0.0)
            self._phase = "drive"
            self._start_w = w
        if self._phase == "drive":
            heading_to = math.atan2(math.sin(h), math.cos(h))
            along = 1.0 if math.sin(heading_to) * 1.0 > 0 else -1.0
            assert self._start_w is not None
            travelled = abs(w - self._start_w)
            goal = along * math.pi / 2.0
            steer = min(max(2.0 * wrap_angle(goal - h), -1.0), 1.0)
            if travelled >= self._distance:
                self._phase = "parked"
            else:
                throttle, brake = self._speed_control(self.DRIVE_SPEED_M_S, speed)
                return from_controls(throttle, brake, steer, False)
        return from_controls(0.0, 1.0, 0.0, False)


class EpisodeDrivers:
    """Per-episode driver streams for the lockstep runner (``predict_for``).

    Args:
        make: ``(rng, dt_s) -> driver`` with ``act(frame) -> action``.
        rngs: The run's per-episode generators, by episode key; each (episode, adversary)
            stream draws its seed from its episode's generator when first used, so records do
            not depend on batching.
    """

    def __init__(self, make: Any, rngs: dict[Any, np.random.Generator]) -> None:
        self._make = make
        self._rngs = rngs
        self._drivers: dict[Any, Any] = {}

    def start_episode(self, key: Any, seed: int) -> None:
        """Give episode ``key`` its generator (for callers that do not share ``rngs``)."""
        self._rngs[key] = np.random.default_rng(seed ^ 0x5EED)

    def predict_for(self, keys: list[tuple[Any, int]], observations: np.ndarray,
                    dt_s: float = 0.1) -> np.ndarray:
        """One action per ``(episode key, adversary index)`` from its O_A row."""
        rows = []
        for key, obs in zip(keys, observations, strict=True):
            driver = self._drivers.get(key)
            if driver is None:
                episode_rng = self._rngs.get(key[0])
                if episode_rng is None:  # a caller without per-episode generators: by key
                    episode_rng = self._rngs[key[0]] = np.random.default_rng(
                        [int(key[0]) if isinstance(key[0], int | np.integer) else 0, 0x5EED])
                seed = int(episode_rng.integers(2**63))
                driver = self._drivers[key] = self._make(np.random.default_rng(seed), dt_s)
            rows.append(driver.act(np.asarray(obs)[-ADVERSARY_FRAME:]))
        return np.asarray(rows, dtype=np.float32)


class ScriptedExitAgent:
    """``ScriptedExitDriver`` streams behind the ``predict`` protocol (one per batch row)."""

    def __init__(self, seed: int = 0, dt_s: float = 0.1) -> None:
        self._root = np.random.SeedSequence(seed)
        self._dt = dt_s
        self._drivers: list[ScriptedExitDriver] = []

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, None]:
        """Actions for one O_A or a batch (row i is stream i)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        batch = obs.reshape(-1, obs.shape[-1])
        while len(self._drivers) < len(batch):
            child = self._root.spawn(1)[0]
            self._drivers.append(ScriptedExitDriver(np.random.default_rng(child), self._dt))
        actions = np.stack([d.act(row[-ADVERSARY_FRAME:])
                            for d, row in zip(self._drivers, batch, strict=False)])
        return (actions[0] if single else actions), None


#: Scripted adversary kinds that run as per-episode driver streams.
DRIVER_KINDS: dict[str, Any] = {"random": HeldRandomDriver, "scripted-exit": ScriptedExitDriver}


def episode_drivers(kind: str, rngs: dict[Any, np.random.Generator] | None = None
                    ) -> EpisodeDrivers:
    """Per-episode streams of a scripted kind (``random``, ``scripted-exit``)."""
    try:
        make = DRIVER_KINDS[kind]
    except KeyError:
        raise ValueError(f"no scripted driver kind {kind!r}; known: "
                         f"{', '.join(DRIVER_KINDS)}") from None
    return EpisodeDrivers(make, {} if rngs is None else rngs)
