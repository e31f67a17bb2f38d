"""The raw-state observation mode: privileged state for planners instead of the range sensor.

A victim that declares ``observation_mode = "state"`` (an attribute of the policy object, e.g.
one loaded with ``--victim mypkg.mod:make_planner``) receives, instead of the 120-float sensor
observation, one frame of ``STATE_SIZE`` floats, all in the victim's own frame (x forward, y to
the left, metres; headings relative to the victim's, radians; speeds m/s, signed):

=========  ==========================================================================
index      content
=========  ==========================================================================
0-2        ego: speed, steering angle [rad], reverse gear (0/1)
3-5        target pose: x, y, heading
6 + 5 k    other car k (adversaries first, then parked cars, nearest first within each
           group; up to ``MAX_OTHERS``): present (1/0), x, y, heading, speed
=========  ==========================================================================

Absent cars are all zeros. Walls are not listed; the lot's inner bounds are (four floats after
the cars: distances to the west, east, south and north bounds from the ego centre, in the lot
frame).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from advtest.sim.vehicle import wrap_angle

#: Other cars described (adversaries first, then parked cars).
MAX_OTHERS = 10
STATE_SIZE = 6 + 5 * MAX_OTHERS + 4


def state_observation_space() -> gym.spaces.Box:
    """The raw-state observation's box (metres, radians, m/s; unbounded positions)."""
    return gym.spaces.Box(-1e4, 1e4, (STATE_SIZE,), np.float32)


def observation_mode(policy: Any) -> str:
    """``state`` or ``sensor`` (the default), looking through wrappers with ``inner``."""
    inner = getattr(policy, "inner", policy)
    return str(getattr(inner, "observation_mode", "sensor"))


def state_observation(match: Any) -> np.ndarray:
    """One raw-state frame of a match (see the module docstring)."""
    world, layout = match.world, match.layout
    ego = world.victim
    ex, ey = ego.centre_xy()
    eh = ego.state.heading_rad
    c, s = math.cos(eh), math.sin(eh)

    def local(x: float, y: float) -> tuple[float, float]:
        dx, dy = x - ex, y - ey
        return c * dx + s * dy, -s * dx + c * dy

    out = np.zeros(STATE_SIZE, dtype=np.float32)
    out[0] = ego.state.speed_m_s
    out[1] = ego.state.steer_rad
    out[2] = 1.0 if ego.state.reverse else 0.0
    t = layout.target_pose
    out[3], out[4] = local(t.x_m, t.y_m)
    out[5] = wrap_angle(t.heading_rad - eh)
    adversaries = sorted(((a.centre_xy(), a.state.heading_rad, a.state.speed_m_s)
                          for a in world.adversaries),
                         key=lambda item: math.hypot(item[0][0] - ex, item[0][1] - ey))
    parked = sorted(((p.x_m, p.y_m), p.heading_rad, 0.0) for p in layout.parked)
    parked.sort(key=lambda item: math.hypot(item[0][0] - ex, item[0][1] - ey))
    for k, ((x, y), h, v) in enumerate((adversaries + parked)[:MAX_OTHERS]):
        base = 6 + 5 * k
        lx, ly = local(x, y)
        out[base:base + 5] = (1.0, lx, ly, wrap_angle(h - eh), v)
    xmin, ymin, xmax, ymax = layout.lot.bounds_m
    out[-4:] = (ex - xmin, xmax - ex, ey - ymin, ymax - ey)
    return out
