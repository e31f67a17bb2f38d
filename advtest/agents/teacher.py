"""Teachers for imitation learning: experts that label the victim's states during DAgger.

A teacher acts on a whole ``Match`` (it may read the simulator's state, which the victim's
observation does not hold), one teacher object per episode, since it keeps per-episode memory.
That makes it a *privileged* teacher: its labels are targets for a policy that sees only the
stacked observation, never a policy to deploy itself.

``ParkerTeacher`` is the scripted parker (it reads only the newest observation frame).
``CautiousTeacher`` adds the defensive driving a human would do near a neighbour that may pull
out, with rules chosen so that what triggers them is visible in the victim's own observation:

1. approach: while farther than ``band_m`` from the target, creep at ``creep_m_s`` (the
   neighbours of the target come into the 10 m range sensor's view before the victim reaches
   the part of the aisle they pull out into);
2. yield: while an adversary within ``sight_m`` (the sensor's range) is moving and its footprint
   sticks out of its slot by more than ``intrusion_m`` (it is pulling out, not shuffling in
   place), brake to a stop and hold; optionally (``evade_m`` > 0, off by default) back away
   from an adversary closer than ``evade_m`` along the victim's own axis at up to 1 m/s;
3. resume: ``settle_s`` after the last such movement (inside the 0.5 s the stacked frames
   cover), go on parking with the scripted parker.

Measured on the rigid-body world with each teacher driving itself (no student, no noise) over
60 fixed-seed ``adjacent_exit`` episodes (``episode_seed(11, i)``): against the scripted-exit
neighbour this teacher succeeds in 38% and the scripted parker in 13%; against held random
actions 18% and 30%; against the shipped safe adversary, which on this world still rams, 7%.
Yielding is not enough on a world where a neighbour that does not look reverses into a victim
that waits behind it. Backing away (``evade_m = 9``) reached 85% against the scripted exit on
those seeds but 37% on another 60 (``episode_seed(12, i)``): not robust, so it is off by
default. A chasing adversary cannot be escaped by yielding or backing away; that needs a teacher
that plans around moving cars, which this one is not.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np

from advtest.agents.scripted import ScriptedParker
from advtest.scenario.layout import Slot
from advtest.spaces import POSITION_SCALE_M, RANGE_MAX_M, VICTIM_FRAME, from_controls


class Teacher(Protocol):
    """Labels the victim's action in a match (one object per episode)."""

    def act_match(self, match: Any, observation: np.ndarray) -> np.ndarray:
        """The expert action for ``match``'s current state (``observation`` is the victim's)."""
        ...


def intrusion_m(vehicle: Any, slot: Slot) -> float:
    """How far [m] ``vehicle``'s footprint reaches past the aisle-side end of ``slot``.

    Negative while the car is wholly inside its slot; about its length once it is out.
    """
    x, y = vehicle.centre_xy()
    c, s = math.cos(slot.heading_rad), math.sin(slot.heading_rad)
    into_slot = c * (x - slot.x_m) + s * (y - slot.y_m)
    h = vehicle.state.heading_rad - slot.heading_rad
    p = vehicle.params
    half_extent = abs(math.cos(h)) * p.length_m / 2.0 + abs(math.sin(h)) * p.width_m / 2.0
    return -(into_slot - half_extent) - slot.depth_m / 2.0


class ParkerTeacher:
    """The scripted parker as a teacher (stateless; reads the newest observation frame)."""

    def __init__(self, parker: ScriptedParker | None = None) -> None:
        self.parker = parker or ScriptedParker()

    def act_match(self, match: Any, observation: np.ndarray) -> np.ndarray:
        """The scripted parker's action."""
        return self.parker.act(observation[-VICTIM_FRAME:])


class CautiousTeacher(ParkerTeacher):
    """The scripted parker, cautious near neighbours that pull out (see the module docstring).

    Args:
        creep_m_s: Speed cap while farther than ``band_m`` from the target.
        band_m: Distance from the target (centre to centre) where the cap ends.
        sight_m: Adversaries farther than this from the victim are ignored (sensor range).
        intrusion_m: How far out of its slot a moving adversary must be to count.
        settle_s: Hold this long after the last counted movement.
        moving_m_s: Speed above which an adversary counts as moving.
    """

    def __init__(self, parker: ScriptedParker | None = None, *, creep_m_s: float = 0.5,
                 band_m: float = 10.5, sight_m: float = RANGE_MAX_M, intrusion_m: float = 0.2,
                 settle_s: float = 0.5, moving_m_s: float = 0.05, dt_s: float = 0.1,
                 evade_m: float = 0.0) -> None:
        super().__init__(parker)
        self.creep = creep_m_s
        self.band = band_m
        self.sight = sight_m
        self.intrusion = intrusion_m
        self.settle_steps = max(1, round(settle_s / dt_s))
        self.moving = moving_m_s
        self.evade = evade_m
        self._quiet_steps = self.settle_steps  # steps since the last counted movement

    def _evade(self, match: Any) -> np.ndarray | None:
        """Back away from the nearest adversary when it is closer than ``evade_m``, else None."""
        world = match.world
        victim = world.victim
        vx, vy = victim.centre_xy()
        nearest = min(((math.hypot(ax - vx, ay - vy), ax, ay)
                       for ax, ay in (a.centre_xy() for a in world.adversaries)), default=None)
        if nearest is None or nearest[0] >= self.evade:
            return None
        _, ax, ay = nearest
        h = victim.state.heading_rad
        backwards = math.cos(h) * (ax - vx) + math.sin(h) * (ay - vy) > 0.0  # it is ahead
        away = -victim.state.speed_m_s if backwards else victim.state.speed_m_s
        if away > 1.0:
            return from_controls(0.0, 0.5, 0.0, backwards)
        return from_controls(0.5, 0.0, 0.0, backwards)

    def threat(self, match: Any) -> bool:
        """Whether a visible adversary is pulling out of its slot right now."""
        world = match.world
        vx, vy = world.victim.centre_xy()
        for adversary, start in zip(world.adversaries, match.layout.adversaries, strict=True):
            ax, ay = adversary.centre_xy()
            if (abs(adversary.state.speed_m_s) > self.moving
                    and math.hypot(ax - vx, ay - vy) < self.sight
                    and intrusion_m(adversary, start.slot) > self.intrusion):
                return True
        return False

    def act_match(self, match: Any, observation: np.ndarray) -> np.ndarray:
        """Yield, creep or park (in that order of precedence)."""
        self._quiet_steps = 0 if self.threat(match) else self._quiet_steps + 1
        victim = match.world.victim
        reverse = victim.state.reverse
        if self._quiet_steps < self.settle_steps:
            evasion = self._evade(match)
            return evasion if evasion is not None else from_controls(0.0, 1.0, 0.0, reverse)
        action = super().act_match(match, observation)
        frame = observation[-VICTIM_FRAME:]
        distance = math.hypot(frame[0], frame[1]) * POSITION_SCALE_M
        if distance > self.band and abs(match.world.victim.state.speed_m_s) > self.creep:
            action[0] = 0.0  # no throttle
            action[1] = max(float(action[1]), 0.3)  # at least 30% brake
        return action
