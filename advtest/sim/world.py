"""The pymunk world built from a Layout: vehicles, collision categories, contacts, sensing.

Vehicles are kinematic bicycles (``advtest.sim.vehicle``); pymunk holds their footprints as sensor
shapes on dynamic bodies that are moved to the integrated pose before each physics step, so
pymunk does pure collision detection (no collision response: a collision ends the victim's
episode, and the adversary's contacts are only counted). Parked cars and walls are static shapes.
Contact-begin events are recorded per pair of categories.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Sequence
from enum import IntEnum

import numpy as np
import pymunk

from advtest.scenario.layout import Box, Layout, Pose
from advtest.sim.sensors import RangeSensor
from advtest.sim.vehicle import Vehicle

#: Largest distance a car may travel in one physics step [m].
MAX_TRAVEL_M = 0.25


class Category(IntEnum):
    """Collision categories (pymunk collision types)."""

    VICTIM = 1
    ADVERSARY = 2
    ENVIRONMENT = 3
    WALL = 4


def _box_vertices(length_m: float, width_m: float) -> list[tuple[float, float]]:
    hl, hw = length_m / 2.0, width_m / 2.0
    return [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]


class World:
    """One parking scene in pymunk.

    Args:
        layout: The scene to build.
        sensor: Range sensor for the victim (a default 16-ray, 10 m sensor if None).
    """

    def __init__(self, layout: Layout, sensor: RangeSensor | None = None) -> None:
        self.layout = layout
        self.sensor = sensor or RangeSensor()
        self.dt_s = layout.episode.dt_s
        # No tunnelling: however slow the control rate, a car moves at most MAX_TRAVEL_M per
        # physics step (far less than a car's width or a wall's thickness).
        top_speed = max(layout.victim_params.max_speed_m_s, layout.adversary_params.max_speed_m_s,
                        layout.victim_params.max_reverse_speed_m_s,
                        layout.adversary_params.max_reverse_speed_m_s)
        self.substeps = max(1, int(layout.episode.physics_substeps),
                            math.ceil(top_speed * self.dt_s / MAX_TRAVEL_M))
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.contacts: Counter[tuple[Category, Category]] = Counter()
        # Contacts that began during the last ``step`` call, as (category, category, index) where
        # index is the adversary's index for pairs involving an adversary.
        self.new_contacts: list[tuple[Category, Category]] = []

        self.victim = Vehicle(layout.victim_params, layout.victim_start)
        self.adversaries = [Vehicle(layout.adversary_params, a.pose) for a in layout.adversaries]
        self._victim_body = self._add_vehicle_body(self.victim, Category.VICTIM)
        self._adversary_bodies = [
            self._add_vehicle_body(a, Category.ADVERSARY) for a in self.adversaries
        ]

        static = self.space.static_body
        params = layout.victim_params
        self._static_boxes: list[Box] = []
        for pose in layout.parked:
            box = Box(pose.x_m, pose.y_m, params.length_m, params.width_m, pose.heading_rad)
            self._add_static_box(static, box, Category.ENVIRONMENT)
        for wall in layout.lot.walls:
            self._add_static_box(static, wall, Category.WALL)

        for a, b in (
            (Category.VICTIM, Category.ADVERSARY),
            (Category.VICTIM, Category.ENVIRONMENT),
            (Category.VICTIM, Category.WALL),
            (Category.ADVERSARY, Category.ENVIRONMENT),
            (Category.ADVERSARY, Category.WALL),
            (Category.ADVERSARY, Category.ADVERSARY),
        ):
            self.space.on_collision(int(a), int(b), begin=self._on_begin)

        n_static = len(self._static_boxes)
        n_boxes = n_static + len(self.adversaries)
        self._centres = np.zeros((n_boxes, 2))
        self._half = np.zeros((n_boxes, 2))
        self._cos_sin = np.zeros((n_boxes, 2))
        for i, box in enumerate(self._static_boxes):
            self._centres[i] = (box.x_m, box.y_m)
            self._half[i] = (box.length_m / 2.0, box.width_m / 2.0)
            self._cos_sin[i] = (math.cos(box.heading_rad), math.sin(box.heading_rad))
        for j, adversary in enumerate(self.adversaries):
            self._half[n_static + j] = (
                adversary.params.length_m / 2.0,
                adversary.params.width_m / 2.0,
            )
        self._sync_bodies()
        self.space.step(1e-6)  # detect overlaps present at the start
        self.new_contacts.clear()

    # -- construction helpers -------------------------------------------------------------
    def _add_vehicle_body(self, vehicle: Vehicle, category: Category) -> pymunk.Body:
        body = pymunk.Body(mass=1.0, moment=1.0, body_type=pymunk.Body.DYNAMIC)
        shape = pymunk.Poly(body, _box_vertices(vehicle.params.length_m, vehicle.params.width_m))
        shape.sensor = True
        shape.collision_type = int(category)
        self.space.add(body, shape)
        return body

    def _add_static_box(self, body: pymunk.Body, box: Box, category: Category) -> None:
        c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
        vertices = [
            (box.x_m + c * dx - s * dy, box.y_m + s * dx + c * dy)
            for dx, dy in _box_vertices(box.length_m, box.width_m)
        ]
        shape = pymunk.Poly(body, vertices)
        shape.sensor = True
        shape.collision_type = int(category)
        self.space.add(shape)
        self._static_boxes.append(box)

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        a, b = arbiter.shapes
        pair = (Category(a.collision_type), Category(b.collision_type))
        self.contacts[pair] += 1
        self.new_contacts.append(pair)

    def _sync_bodies(self) -> None:
        for vehicle, body in (
            (self.victim, self._victim_body),
            *zip(self.adversaries, self._adversary_bodies, strict=True),
        ):
            x, y = vehicle.centre_xy()
            # Velocities stay zero (sensor shapes, no gravity): only the pose is set.
            body.position = (x, y)
            body.angle = vehicle.state.heading_rad

    # -- stepping -------------------------------------------------------------------------
    def step(
        self,
        victim_action: Sequence[float] | np.ndarray | None,
        adversary_actions: Sequence[Sequence[float] | np.ndarray | None] = (),
    ) -> list[tuple[Category, Category]]:
        """Advance one control period; returns the contacts that began during it.

        Args:
            victim_action: ``(throttle, brake, steer, reverse)``; None leaves the victim braking
                to a stop.
            adversary_actions: One action per adversary, same layout; missing ones brake.
        """
        self.new_contacts.clear()
        h = self.dt_s / self.substeps
        va = _unpack(victim_action)
        aas = [
            _unpack(adversary_actions[i] if i < len(adversary_actions) else None)
            for i in range(len(self.adversaries))
        ]
        for _ in range(self.substeps):
            self.victim.step(*va, h)
            for vehicle, action in zip(self.adversaries, aas, strict=True):
                vehicle.step(*action, h)
            self._sync_bodies()
            self.space.step(h)
        return list(self.new_contacts)

    # -- queries --------------------------------------------------------------------------
    def victim_ranges(self) -> np.ndarray:
        """The victim's range-sensor reading (metres), against walls, parked cars, adversaries.

        Same result as ``RangeSensor.read`` over the scene's boxes, computed as two small
        matrix products over cached box axes (only the adversaries' rows change per step).
        """
        axes, axis_dot_centre, half, base = self._sensor_axes()
        n_static, n_boxes = len(self._static_boxes), len(self._centres)
        for j, adversary in enumerate(self.adversaries):
            x, y = adversary.centre_xy()
            c, s = math.cos(adversary.state.heading_rad), math.sin(adversary.state.heading_rad)
            k, m = n_static + j, n_boxes + n_static + j
            axes[k, 0], axes[k, 1], axes[m, 0], axes[m, 1] = c, s, -s, c
            axis_dot_centre[k], axis_dot_centre[m] = c * x + s * y, -s * x + c * y
        if n_boxes == 0:
            return np.full(self.sensor.n_rays, self.sensor.max_range_m, dtype=np.float32)
        x, y = self.victim.centre_xy()
        c, s = math.cos(self.victim.state.heading_rad), math.sin(self.victim.state.heading_rad)
        d = axes @ (base @ np.array(((c, s), (-s, c)))).T  # (2B, R) ray directions per axis
        o = axes @ np.array((x, y)) - axis_dot_centre  # (2B,) ray origin per axis
        flat = np.abs(d) < 1e-12
        any_flat = bool(flat.any())
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = 1.0 / (np.where(flat, 1e-12, d) if any_flat else d)
            t1 = (-half - o)[:, None] * inv
            t2 = (half - o)[:, None] * inv
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
        if any_flat:
            # An axis-parallel ray crosses that slab always (origin inside it) or never.
            inside = np.broadcast_to((np.abs(o) <= half)[:, None], d.shape)
            lo[flat] = np.where(inside[flat], -np.inf, np.inf)
            hi[flat] = np.inf
        t_near = lo.reshape(2, n_boxes, -1).max(axis=0)
        t_far = hi.reshape(2, n_boxes, -1).min(axis=0)
        t_hit = np.maximum(t_near, 0.0)
        hit = (t_far >= t_hit) & (t_near < np.inf)
        dist = np.where(hit, t_hit, np.inf).min(axis=0)
        return np.minimum(dist, self.sensor.max_range_m).astype(np.float32)

    def _sensor_axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        cache = getattr(self, "_axes_cache", None)
        if cache is None:
            n = len(self._centres)
            axes = np.empty((2 * n, 2))
            axes[:n] = self._cos_sin
            axes[n:, 0], axes[n:, 1] = -self._cos_sin[:, 1], self._cos_sin[:, 0]
            axis_dot_centre = (axes * np.concatenate((self._centres, self._centres))).sum(axis=1)
            half = np.concatenate((self._half[:, 0], self._half[:, 1]))
            angles = self.sensor._angles
            base = np.stack((np.cos(angles), np.sin(angles)), axis=1)
            cache = self._axes_cache = (axes, axis_dot_centre, half, base)
        return cache

    def in_block_area(self, vehicle: Vehicle) -> bool:
        """Whether any part of ``vehicle``'s footprint lies inside Ar_tgt (the blocking area)."""
        x, y = vehicle.centre_xy()
        b = self.layout.block_area
        return _rects_overlap(
            (x, y, vehicle.state.heading_rad, vehicle.params.length_m, vehicle.params.width_m),
            (b.x_m, b.y_m, b.heading_rad, b.length_m, b.width_m),
        )

    def victim_pose(self) -> Pose:
        """The victim's centre pose."""
        return self.victim.centre_pose()


def _unpack(action: Sequence[float] | np.ndarray | None) -> tuple[float, float, float, bool]:
    if action is None or len(action) == 0:
        return 0.0, 1.0, 0.0, False
    return float(action[0]), float(action[1]), float(action[2]), bool(action[3] > 0.5)


def _corners(x: float, y: float, h: float, length: float,
             width: float) -> list[tuple[float, float]]:
    c, s = math.cos(h), math.sin(h)
    hl, hw = length / 2.0, width / 2.0
    return [(x + c * dx - s * dy, y + s * dx + c * dy)
            for dx, dy in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))]


def _rects_overlap(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Separating-axis test on (x, y, heading, length, width) tuples, in plain Python."""
    ca, cb = _corners(*a), _corners(*b)
    for heading in (a[2], b[2]):
        c, s = math.cos(heading), math.sin(heading)
        for ax, ay in ((c, s), (-s, c)):
            pa = [px * ax + py * ay for px, py in ca]
            pb = [px * ax + py * ay for px, py in cb]
            if max(pa) < min(pb) or max(pb) < min(pa):
                return False
    return True


def boxes_overlap(a: Box, b: Box) -> bool:
    """Separating-axis test for two oriented rectangles (touching counts as overlap)."""
    ca, cb = np.array(a.corners()), np.array(b.corners())
    for box in (a, b):
        c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
        for axis in ((c, s), (-s, c)):
            pa, pb = ca @ axis, cb @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True
