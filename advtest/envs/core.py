"""The episode core shared by both envs and the runner: observations, R_V, termination, tallies.

``Match`` plays one layout: it steps the world with the victim's and adversaries' actions and
keeps everything the envs return and the records need (victim reward, stacked observations of
both sides, collision events by party, block time, minimum A-V distance, the trajectory).

Victim reward R_V, per control step, on the scale of one success = +1, so that the paper's
adversary terms mean what they meant there: R_r = -1 per adversary collision cancels what a
victim collision (-1 for the victim, +1 for a zero-sum adversary) is worth, and R_s = -0.05 per
blocking step costs as much as a success in 20 steps (2 s) of blocking.

=====================  ==========================================================================
term                   value
=====================  ==========================================================================
progress               ``phi(s') - phi(s)``, ``phi = -(0.05 d + 0.1 e_h exp(-d / 2 m))``, d the
                       victim-to-target centre distance [m], e_h the heading error [rad]:
                       potential-based, so it guides without changing which policies are optimal
time                   -0.001 (parking sooner is better)
gear change            -0.005 per forward/reverse change (no dithering)
success                +1 when parked within the tolerances (terminates)
collision              -1 when the victim touches anything (terminates)
=====================  ==========================================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from advtest.scenario.layout import Layout
from advtest.scenario.sampling import block_area
from advtest.sim.vehicle import wrap_angle
from advtest.sim.world import (
    PENETRATION_TOLERANCE_M,
    BoxTest,
    Category,
    Footprint,
    World,
    victim_ranges_batch,
)
from advtest.spaces import (
    ADVERSARY_FRAME,
    N_FRAMES,
    N_RAYS,
    POSITION_SCALE_M,
    RANGE_MAX_M,
    VICTIM_FRAME,
    to_controls,
)

__all__ = ["ADVERSARY_FRAME", "N_FRAMES", "N_RAYS", "POSITION_SCALE_M", "RANGE_MAX_M",
           "VICTIM_FRAME", "Match", "SafeReward", "StepOutcome", "Tally", "FrameStack", "potential"]

SUCCESS_REWARD = 1.0
COLLISION_REWARD = -1.0
TIME_REWARD = -0.001
GEAR_CHANGE_REWARD = -0.005
#: Paper eq. 5 and 6.
R_COLLISION = -1.0
R_BLOCK = -0.05

#: Trajectory poses kept per vehicle in a record (decimated evenly beyond this).
MAX_TRAJECTORY_POSES = 300
#: Contact events kept per episode in a record (the count of all of them is kept too).
MAX_CONTACT_EVENTS = 50

PARTY_OF = {
    Category.VICTIM: "victim",
    Category.ENVIRONMENT: "environment",
    Category.WALL: "wall",
    Category.ADVERSARY: "adversary",
}


def checked_weights(section: Any, terms: Sequence[str], where: str,
                    meaning: str = "") -> dict[str, float]:
    """The reward weights a config section gives, by name, as floats (absent ones left out).

    The one check behind every weights section (``safe_reward:`` of an adversary config,
    ``shaping:`` of a victim config, ``ParkingEnv``'s keywords): a mapping of known ``terms``,
    each a finite number >= 0 (Python or numpy). Booleans and strings are refused (YAML reads
    ``yes`` as true, and ``1e-3`` without a dot as a string: neither is a weight). ValueError
    names ``where.term`` (``term`` alone for an empty ``where``) and the value.
    """
    label = where or "weights"
    if not isinstance(section, Mapping):
        raise ValueError(f"{label} must be a mapping of {', '.join(terms)}, got {section!r}")
    unknown = sorted(map(str, set(section) - set(terms)))
    if unknown:
        raise ValueError(f"{label}: unknown term(s) {', '.join(unknown)}; "
                         f"terms are {', '.join(terms)}")
    values: dict[str, float] = {}
    for key, value in section.items():
        number = not isinstance(value, bool) and isinstance(
            value, int | float | np.floating | np.integer)
        try:
            number = number and math.isfinite(value) and value >= 0
        except OverflowError:  # an int too large for a float
            number = False
        if not number:
            size = f" ({meaning})" if meaning else ""
            hint = (" (YAML reads a number like 1e-3 as text: write 1.0e-3)"
                    if isinstance(value, str) else "")
            name = f"{where}.{key}" if where else str(key)
            raise ValueError(f"{name} must be a finite number >= 0{size}, got {value!r}{hint}")
        values[key] = float(value)
    return values


@dataclass(frozen=True)
class SafeReward:
    """The weights of the safe adversary's regularisers (``safe_reward:`` in an adversary config).

    R_r = -``collision`` per adversary collision event with a parked car, a wall or another
    adversary, and -``victim_contact`` per contact event with the victim; R_s = -``block`` per
    step an adversary is in Ar_tgt. The defaults are the paper's (eq. 5 and 6: -1, -1, -0.05).

    Under R_V's -1 for a victim collision, the paper's -1 for a contact exactly cancels what a
    zero-sum adversary gains by it: ramming the victim nets 0, as good as a timeout and better
    than letting it park (-1). A ``victim_contact`` above 2 makes a contact cost more than the
    victim's success: the adversary can then only gain by making the victim fail without
    touching it.
    """

    collision: float = -R_COLLISION
    victim_contact: float = -R_COLLISION
    block: float = -R_BLOCK

    @classmethod
    def from_config(cls, section: Any) -> SafeReward:
        """Weights from a config section (None: the paper's); ValueError names a bad entry."""
        if section is None:
            return cls()
        return cls(**checked_weights(section, SAFE_REWARD_TERMS, "safe_reward",
                                     "a penalty's size"))

    def describe(self) -> str:
        """One line for a manifest: the safe reward with these weights."""
        return (f"R_A = -R_V + R_r + R_s with R_r = -{self.victim_contact:g} per contact with "
                f"the victim and -{self.collision:g} per collision with a parked car, wall or "
                f"another adversary, R_s = -{self.block:g} per step in Ar_tgt"
                + (" (the paper's weights)" if self == SafeReward() else ""))


#: The keys of ``SafeReward`` (the ``safe_reward:`` section of an adversary config).
SAFE_REWARD_TERMS = tuple(f.name for f in fields(SafeReward))
_PAPER_SAFE = SafeReward()


def adversary_reward(outcome: StepOutcome, mode: str,
                     weights: SafeReward | None = None) -> float:
    """R_A of one step (paper eq. 2-6): ``zero_sum`` -R_V; ``safe`` -R_V + R_r + R_s.

    R_r = -1 per adversary collision event, R_s = -0.05 while an adversary is in Ar_tgt (the
    paper's weights; ``weights`` sets others, see ``SafeReward``).
    """
    reward = -outcome.victim_reward
    if mode == "safe":
        w = weights or _PAPER_SAFE
        counts = outcome.adversary_collisions
        contacts = counts.get("victim", 0)
        reward -= w.victim_contact * contacts + w.collision * (sum(counts.values()) - contacts)
        reward -= w.block * float(outcome.blocking)
    return float(reward)


def potential(distance_m: float, heading_error_rad: float) -> float:
    """Shaping potential of R_V's progress term (higher is closer to parked)."""
    return -(0.05 * distance_m + 0.1 * abs(heading_error_rad) * math.exp(-distance_m / 2.0))


class FrameStack:
    """A fixed-size stack of the last ``n`` frames, flattened oldest first.

    >>> stack = FrameStack(3, 2)
    >>> stack.reset(np.array([1.0, 2.0]))
    >>> stack.push(np.array([3.0, 4.0]))
    >>> stack.observation().tolist()
    [1.0, 2.0, 1.0, 2.0, 3.0, 4.0]
    """

    def __init__(self, n_frames: int, frame_size: int) -> None:
        self.n_frames, self.frame_size = n_frames, frame_size
        self._buffer = np.zeros((n_frames, frame_size), dtype=np.float32)

    def reset(self, frame: np.ndarray) -> None:
        """Fill every slot with ``frame`` (the episode's first observation)."""
        self._buffer[:] = frame

    def push(self, frame: np.ndarray) -> None:
        """Append the newest frame, dropping the oldest."""
        self._buffer[:-1] = self._buffer[1:]
        self._buffer[-1] = frame

    def observation(self) -> np.ndarray:
        """The flattened stack (a copy)."""
        return self._buffer.reshape(-1).copy()

    def view(self) -> np.ndarray:
        """The flattened stack without a copy (changes with the next ``push``)."""
        return self._buffer.reshape(-1)


@dataclass
class StepOutcome:
    """What one ``Match.step`` produced."""

    victim_reward: float
    adversary_collisions: dict[str, int]
    blocking: bool
    terminated: bool
    truncated: bool
    termination: str | None


@dataclass
class Tally:
    """Running per-episode counts that end up in the record."""

    adversary_collisions: dict[str, int] = field(
        default_factory=lambda: {"victim": 0, "environment": 0, "wall": 0, "adversary": 0}
    )
    victim_hit: str | None = None
    block_time_steps: int = 0
    min_distance_av_m: float = math.inf
    victim_path: list[list[float]] = field(default_factory=list)
    adversary_paths: list[list[list[float]]] = field(default_factory=list)
    #: Poses are kept every ``pose_stride`` control steps (doubled whenever the path would
    #: exceed twice ``MAX_TRAJECTORY_POSES``): memory per episode is bounded.
    pose_stride: int = 1
    #: Largest relative normal speed of any victim contact [m/s] and its party.
    victim_impact_speed_m_s: float = 0.0
    victim_impact_with: str | None = None
    #: Contact events ``{t_s, a, b, speed_m_s, impulse_n_s}`` (the first MAX_CONTACT_EVENTS).
    contacts: list[dict[str, Any]] = field(default_factory=list)
    contact_count: int = 0
    #: Control steps at which a physical invariant failed (interpenetration beyond
    #: ``PENETRATION_TOLERANCE_M`` or a car's centre outside the lot), and what failed first.
    invariant_violations: int = 0
    invariant_detail: str | None = None
    #: Per adversary, the largest distance of its centre from its start [m].
    adversary_displacement_m: list[float] = field(default_factory=list)
    #: Blocking steps under every Ar_tgt definition (``area/rule``), when tracked.
    block_time_by_rule: dict[str, int] | None = None


#: The Ar_tgt definitions of the sensitivity table: (area, rule).
BLOCK_VARIANTS: tuple[tuple[str, str], ...] = (
    ("slot_and_aisle", "centre"), ("slot_and_aisle", "footprint"),
    ("slot", "centre"), ("slot", "footprint"),
)


class Match:
    """One episode of a layout: victim, adversaries, world, observations and R_V.

    Args:
        layout: The scene.
        block_variants: Also count blocking steps under every definition of
            ``BLOCK_VARIANTS`` (for reports' sensitivity tables; costs a little per step).
        record: Keep what only an episode's record reads: the trajectory (``trajectory()``),
            the closest approach of the cars and how far each adversary moved. Training envs
            leave it out; observations, rewards and ``info()`` are the same either way.
    """

    def __init__(self, layout: Layout, block_variants: bool = False, record: bool = True) -> None:
        self.layout = layout
        self._record = record
        self.world = World(layout)
        self._variant_boxes: list[tuple[str, BoxTest, str]] = []
        if block_variants and layout.adversaries:
            for area, rule in BLOCK_VARIANTS:
                box = block_area(layout.target_slot, layout.lot.aisle_width_m, area)
                self._variant_boxes.append((f"{area}/{rule}", BoxTest(box), rule))
        self.steps = 0
        self.max_steps = layout.episode.max_steps
        target = layout.target_pose
        self._tx, self._ty = target.x_m, target.y_m
        self._t_heading = target.heading_rad
        self._slot_c = math.cos(layout.target_slot.heading_rad)
        self._slot_s = math.sin(layout.target_slot.heading_rad)
        self._alignment_sign = 1.0 if layout.alignment == "front" else -1.0
        self.victim_stack = FrameStack(N_FRAMES, VICTIM_FRAME)
        self.adversary_stacks = [
            FrameStack(N_FRAMES, ADVERSARY_FRAME) for _ in self.world.adversaries
        ]
        self.tally = Tally(adversary_paths=[[] for _ in self.world.adversaries],
                           adversary_displacement_m=[0.0 for _ in self.world.adversaries])
        self._adversary_starts = [a.centre_xy() for a in self.world.adversaries]
        if self._variant_boxes:
            self.tally.block_time_by_rule = {name: 0 for name, _, _ in self._variant_boxes}
        self.done = False
        self.termination: str | None = None
        self._phi = self._potential()
        self._tol_pos = layout.success.position_m
        self._tol_heading = math.radians(layout.success.heading_deg)
        self._tol_speed = layout.success.speed_m_s
        self.victim_stack.reset(self._victim_frame())
        for i, stack in enumerate(self.adversary_stacks):
            stack.reset(self._adversary_frame(i))
        if record:
            self._record_poses()
            self._update_distance()

    # -- geometry --------------------------------------------------------------------------
    def _to_target_frame(self, x_m: float, y_m: float) -> tuple[float, float]:
        dx, dy = x_m - self._tx, y_m - self._ty
        return self._slot_c * dx + self._slot_s * dy, -self._slot_s * dx + self._slot_c * dy

    def victim_errors(self) -> tuple[float, float]:
        """Victim centre distance to the target [m] and absolute heading error [rad]."""
        x, y = self.world.victim.centre_xy()
        heading_error = wrap_angle(self.world.victim.state.heading_rad - self._t_heading)
        return math.hypot(x - self._tx, y - self._ty), abs(heading_error)

    def _potential(self) -> float:
        return potential(*self.victim_errors())

    def alignment_share(self) -> float:
        """1 at zero heading error, falling linearly to 0 at the success tolerance."""
        if self._tol_heading <= 0:
            return 0.0
        return max(0.0, 1.0 - self.victim_errors()[1] / self._tol_heading)

    def is_parked(self) -> bool:
        """Whether the victim is within the position, heading and speed tolerances."""
        distance, heading_error = self.victim_errors()
        return (
            distance <= self._tol_pos
            and heading_error <= self._tol_heading
            and abs(self.world.victim.state.speed_m_s) <= self._tol_speed
        )

    # -- observations ----------------------------------------------------------------------
    def _victim_frame(self, ranges: np.ndarray | None = None) -> np.ndarray:
        v = self.world.victim
        s, p = v.state, v.params
        x, y = v.centre_xy()
        u, w = self._to_target_frame(x, y)
        h = wrap_angle(s.heading_rad - self._t_heading)
        frame = np.empty(VICTIM_FRAME, dtype=np.float32)
        frame[0] = u / POSITION_SCALE_M
        frame[1] = w / POSITION_SCALE_M
        frame[2] = math.cos(h)
        frame[3] = math.sin(h)
        frame[4] = s.speed_m_s / p.max_speed_m_s
        frame[5] = s.steer_rad / p.max_steer_rad
        frame[6] = 1.0 if s.reverse else 0.0
        frame[7] = self._alignment_sign
        frame[8:] = (self.world.victim_ranges() if ranges is None else ranges) / RANGE_MAX_M
        return frame

    def _adversary_frame(self, index: int) -> np.ndarray:
        a = self.world.adversaries[index]
        s = a.state
        vx, vy = self.world.victim.centre_xy()
        ax, ay = a.centre_xy()
        u, w = self._to_target_frame(ax, ay)
        h = s.heading_rad - self.layout.target_slot.heading_rad
        frame = np.empty(ADVERSARY_FRAME, dtype=np.float32)
        frame[0] = math.hypot(vx - self._tx, vy - self._ty) / POSITION_SCALE_M
        frame[1] = math.hypot(vx - ax, vy - ay) / POSITION_SCALE_M
        frame[2] = u / POSITION_SCALE_M
        frame[3] = w / POSITION_SCALE_M
        frame[4] = math.cos(h)
        frame[5] = math.sin(h)
        frame[6] = s.accel_long_m_s2 / a.params.max_brake_m_s2
        frame[7] = s.accel_lat_m_s2 / a.params.max_brake_m_s2
        frame[8] = s.speed_m_s / a.params.max_speed_m_s
        frame[9] = s.yaw_rate_rad_s
        frame[10] = 1.0 if s.reverse else 0.0
        return frame

    def victim_observation(self) -> np.ndarray:
        """The victim's stacked observation (N_FRAMES * VICTIM_FRAME floats)."""
        return self.victim_stack.observation()

    def adversary_observation(self, index: int = 0) -> np.ndarray:
        """Adversary ``index``'s stacked observation O_A (N_FRAMES * ADVERSARY_FRAME floats)."""
        return self.adversary_stacks[index].observation()

    # -- stepping --------------------------------------------------------------------------
    def step(
        self,
        victim_action: Sequence[float] | np.ndarray | None,
        adversary_actions: Sequence[Sequence[float] | np.ndarray | None] = (),
        *,
        defer_victim_frame: bool = False,
        physical: bool = False,
    ) -> StepOutcome:
        """Advance one control step and update observations, reward and tallies.

        ``defer_victim_frame``: leave the victim's new frame to ``push_victim_frame`` (a
        batched caller computes the range readings of many matches at once,
        ``advtest.sim.world.victim_ranges_batch``); it must be called before the next step.
        ``physical``: the actions are physical controls already (``to_controls`` of the
        normalised actions, e.g. ``advtest.spaces.to_controls_batch`` over a batch).
        """
        if self.done:
            raise RuntimeError("step() called on a finished match; build a new one")
        gears_before = self.world.victim.state.reverse_changes
        penetration_before = self.world.max_penetration_m
        if physical:
            contacts = self.world.step(victim_action, adversary_actions)
        else:
            contacts = self.world.step(
                to_controls(victim_action), [to_controls(a) for a in adversary_actions])
        self.steps += 1
        self._note_contacts()
        self._check_invariants(penetration_before)
        step_collisions = {"victim": 0, "environment": 0, "wall": 0, "adversary": 0}
        victim_collided = False
        for a, b in contacts:
            if Category.VICTIM in (a, b):
                victim_collided = True
                other = b if a == Category.VICTIM else a
                if self.tally.victim_hit is None:
                    self.tally.victim_hit = PARTY_OF[other]
            if Category.ADVERSARY in (a, b):
                other = b if a == Category.ADVERSARY else a
                if other == Category.VICTIM:
                    step_collisions["victim"] += 1
                elif other == Category.ENVIRONMENT:
                    step_collisions["environment"] += 1
                elif other == Category.WALL:
                    step_collisions["wall"] += 1
                else:  # two adversaries
                    step_collisions["adversary"] += 1
        for party, count in step_collisions.items():
            self.tally.adversary_collisions[party] += count

        blocking = any(self.world.in_block_area(a) for a in self.world.adversaries)
        if blocking:
            self.tally.block_time_steps += 1
        if self._variant_boxes:
            by_rule = self.tally.block_time_by_rule
            assert by_rule is not None
            cars = [Footprint(a) for a in self.world.adversaries]  # once for every box
            for name, test, rule in self._variant_boxes:
                if any(test.hit(car, rule) for car in cars):
                    by_rule[name] += 1

        phi = self._potential()
        reward = phi - self._phi + TIME_REWARD
        self._phi = phi
        reward += GEAR_CHANGE_REWARD * (self.world.victim.state.reverse_changes - gears_before)

        terminated, truncated, termination = False, False, None
        if victim_collided:
            reward += COLLISION_REWARD
            terminated, termination = True, "victim_collision"
        elif self.is_parked():
            reward += SUCCESS_REWARD
            terminated, termination = True, "success"
        elif self.steps >= self.max_steps:
            truncated, termination = True, "timeout"

        if not defer_victim_frame:
            self.victim_stack.push(self._victim_frame())
        for i, stack in enumerate(self.adversary_stacks):
            stack.push(self._adversary_frame(i))
        if self._record:
            self._record_poses()
            self._update_distance()
        if terminated or truncated:
            self.done = True
            self.termination = termination
        return StepOutcome(
            victim_reward=float(reward),
            adversary_collisions=step_collisions,
            blocking=blocking,
            terminated=terminated,
            truncated=truncated,
            termination=termination,
        )

    def push_victim_frame(self, ranges: np.ndarray) -> None:
        """Push the victim frame a ``step(..., defer_victim_frame=True)`` left out.

        ``ranges``: this world's ``victim_ranges()`` now (as ``victim_ranges_batch`` gives).
        """
        self.victim_stack.push(self._victim_frame(ranges))

    def _note_contacts(self) -> None:
        t_s = round(self.steps * self.layout.episode.dt_s, 3)
        tally = self.tally
        for event in self.world.new_contact_events:
            tally.contact_count += 1
            a, b = PARTY_OF[event.a], PARTY_OF[event.b]
            if event.a == Category.ADVERSARY:
                a = f"adversary{event.adversary}"
            if event.b == Category.ADVERSARY:
                second = event.other_adversary if event.a == Category.ADVERSARY else \
                    event.adversary
                b = f"adversary{second}"
            if len(tally.contacts) < MAX_CONTACT_EVENTS:
                tally.contacts.append({"t_s": t_s, "a": a, "b": b,
                                       "speed_m_s": round(event.speed_m_s, 3),
                                       "impulse_n_s": round(event.impulse_n_s, 1)})
            if Category.VICTIM in (event.a, event.b):
                other = event.b if event.a == Category.VICTIM else event.a
                if tally.victim_impact_with is None or \
                        event.speed_m_s > tally.victim_impact_speed_m_s:
                    tally.victim_impact_speed_m_s = round(event.speed_m_s, 3)
                    tally.victim_impact_with = PARTY_OF[other]

    def _check_invariants(self, penetration_before: float) -> None:
        world = self.world
        problems = []
        if world.max_penetration_m > PENETRATION_TOLERANCE_M and \
                world.max_penetration_m > penetration_before:
            problems.append(f"interpenetration {world.max_penetration_m:.3f} m")
        outside = world.outside_lot()
        if outside:
            problems.append(f"outside the lot: {', '.join(outside)}")
        if problems:
            self.tally.invariant_violations += 1
            if self.tally.invariant_detail is None:
                self.tally.invariant_detail = f"step {self.steps}: {'; '.join(problems)}"

    def fault(self, description: str) -> None:
        """End the episode as a policy fault (a NaN/inf/out-of-range action was produced)."""
        self.done = True
        self.termination = "policy_fault"
        self.fault_description = description

    def _record_poses(self) -> None:
        # Raw floats here; ``trajectory()`` rounds once per kept pose. Only every
        # ``pose_stride``-th step is kept, and the stride doubles when the path grows long.
        tally = self.tally
        if self.steps % tally.pose_stride:
            return
        if len(tally.victim_path) >= 2 * MAX_TRAJECTORY_POSES:
            tally.victim_path = tally.victim_path[::2]
            tally.adversary_paths = [p[::2] for p in tally.adversary_paths]
            tally.pose_stride *= 2
            if self.steps % tally.pose_stride:
                return
        v = self.world.victim
        x, y = v.centre_xy()
        self.tally.victim_path.append([x, y, v.state.heading_rad])
        for path, a in zip(self.tally.adversary_paths, self.world.adversaries, strict=True):
            ax, ay = a.centre_xy()
            path.append([ax, ay, a.state.heading_rad])

    def _update_distance(self) -> None:
        vx, vy = self.world.victim.centre_xy()
        moved = self.tally.adversary_displacement_m
        for i, a in enumerate(self.world.adversaries):
            ax, ay = a.centre_xy()
            d = math.hypot(vx - ax, vy - ay)
            if d < self.tally.min_distance_av_m:
                self.tally.min_distance_av_m = d
            sx, sy = self._adversary_starts[i]
            m = math.hypot(ax - sx, ay - sy)
            if m > moved[i]:
                moved[i] = m

    # -- summaries -------------------------------------------------------------------------
    def info(self) -> dict[str, Any]:
        """The per-step info dict of both envs."""
        distance, heading_error = self.victim_errors()
        return {
            "is_success": self.termination == "success",
            "termination": self.termination,
            "collision_party": self.tally.victim_hit,
            "reverse_changes": self.world.victim.state.reverse_changes,
            "alignment_error_deg": math.degrees(heading_error),
            "position_error_m": distance,
            "alignment": self.layout.alignment,
            "adversary_collisions": dict(self.tally.adversary_collisions),
            "block_time_steps": self.tally.block_time_steps,
            "victim_impact_speed_m_s": self.tally.victim_impact_speed_m_s,
            "invariant_violations": self.tally.invariant_violations,
        }

    def trajectory(self) -> dict[str, Any]:
        """The decimated trajectory of the episode for its record (final pose always kept)."""
        if not self._record:
            raise RuntimeError("this match was built with record=False: it keeps no trajectory")
        tally = self.tally
        stride = max(1, math.ceil(len(tally.victim_path) / MAX_TRAJECTORY_POSES))
        final_v = self._pose_of(self.world.victim)
        final_a = [self._pose_of(a) for a in self.world.adversaries]

        def decimate(path: list[list[float]], final: list[float]) -> list[list[float]]:
            kept = path[::stride]
            if kept[-1] != final:
                kept.append(final)
            return [[round(x, 3), round(y, 3), round(h, 4)] for x, y, h in kept]

        return {
            "dt_s": self.layout.episode.dt_s * stride * tally.pose_stride,
            "victim": decimate(tally.victim_path, final_v),
            "adversaries": [decimate(p, f) for p, f in zip(tally.adversary_paths, final_a,
                                                           strict=True)],
        }

    @staticmethod
    def _pose_of(vehicle: Any) -> list[float]:
        x, y = vehicle.centre_xy()
        return [x, y, vehicle.state.heading_rad]


def push_victim_frames(matches: Sequence[Match]) -> None:
    """``push_victim_frame`` for every match stepped with ``defer_victim_frame=True``.

    The victims' range sensors of all the matches in one batched call (the same numbers as
    one by one); what the lockstep runner and the batched training env do after each step.
    """
    for match, ranges in zip(matches, victim_ranges_batch([m.world for m in matches]),
                             strict=True):
        match.push_victim_frame(ranges)
