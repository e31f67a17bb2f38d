"""The pymunk world built from a Layout: rigid-body cars, walls, contacts, sensing, invariants.

Physics (pymunk 7 as a rigid-body engine):

- Every car is a **dynamic body** (mass ``CAR_MASS_KG``, the box's moment of inertia) with its
  footprint as a solid polygon. It is driven by the bicycle model (``advtest.sim.vehicle``)
  through pymunk's *control-body* pattern: a kinematic control body moves at the velocity the
  bicycle model commands, and a ``PivotJoint`` (linear) and a ``GearJoint`` (yaw) with
  ``max_bias = 0`` pull the car towards that velocity with bounded force and torque
  (``TYRE_MU`` times the car's weight: what tyres can transmit). In free driving the car follows
  the bicycle path exactly; against an obstacle the contact wins. The same pivot is the tyres'
  lateral constraint: a car does not slide sideways after an impact unless pushed harder than
  its tyres hold.
- **Walls and parked cars are static bodies** (parked cars are immovable: a braked car of the
  same mass would barely move at parking speeds, and a static body keeps the scene as drawn).
- No bounce (elasticity 0), contact friction 0.5, collision slop 1 cm.
- **No tunnelling, bounded interpenetration**: the physics step is short enough that no two
  shapes can close by more than ``MAX_CLOSING_M`` in one step. Far from everything a control
  period is split into ``physics_substeps`` steps; when a car could reach another shape during
  the period (bounding-box query) it is split finely.
- **Contact events** (begin of touching, per category pair) record the relative speed along the
  contact normal at impact [m/s] and the first step's impulse [N s].
- **Invariants**, checked on every physics step and control step: interpenetration depth of any
  two shapes (from pymunk's contact points) and every car's centre inside the lot's bounds.

What it leaves out: tyre slip dynamics and load transfer, suspension, deformation (impacts are
plastic, the energy is lost), and the delay of real actuators beyond the rate limits.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
import pymunk
from pymunk._chipmunk_cffi import lib as _cp

from advtest.interrupts import deferred, hold, release
from advtest.scenario.layout import Box, Layout, Pose
from advtest.sim.sensors import RangeSensor
from advtest.sim.vehicle import Vehicle

#: Largest closing distance of two shapes in one physics step [m] (bounds interpenetration).
MAX_CLOSING_M = 0.03
#: Largest distance a car may travel in one physics step far from everything [m].
MAX_TRAVEL_M = 0.25
#: Interpenetration that counts as an invariant violation [m].
PENETRATION_TOLERANCE_M = 0.05
#: Mass of every car [kg].
CAR_MASS_KG = 1500.0
#: Tyre-road friction coefficient: bounds the drive force and torque.
TYRE_MU = 1.0
GRAVITY_M_S2 = 9.81
CONTACT_FRICTION = 0.5
COLLISION_SLOP_M = 0.01


class Category(IntEnum):
    """Collision categories (pymunk collision types)."""

    VICTIM = 1
    ADVERSARY = 2
    ENVIRONMENT = 3
    WALL = 4


@dataclass
class Contact:
    """One contact that began: who with whom, when, and how hard."""

    a: Category
    b: Category
    #: Index of the adversary for pairs with an adversary (the first one for A-A pairs).
    adversary: int | None
    #: Relative speed along the contact normal at impact [m/s].
    speed_m_s: float
    #: Magnitude of the impulse of the contact's first physics step [N s] (filled after it).
    impulse_n_s: float = 0.0
    #: Second adversary of an A-A pair.
    other_adversary: int | None = None


def _box_vertices(length_m: float, width_m: float) -> list[tuple[float, float]]:
    hl, hw = length_m / 2.0, width_m / 2.0
    return [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]


class _Car:
    """A vehicle's rigid body, its control body and the joints between them."""

    __slots__ = ("vehicle", "body", "shape", "control", "index", "category", "radius", "_b", "_c",
                 "_cvx", "_cvy", "_cw")

    def __init__(self, space: pymunk.Space, vehicle: Vehicle, category: Category,
                 index: int | None) -> None:
        p = vehicle.params
        moment = pymunk.moment_for_box(CAR_MASS_KG, (p.length_m, p.width_m))
        self.vehicle, self.category, self.index = vehicle, category, index
        #: Bounding-circle radius about the centre [m].
        self.radius = math.hypot(p.length_m, p.width_m) / 2.0
        self.body = pymunk.Body(CAR_MASS_KG, moment, body_type=pymunk.Body.DYNAMIC)
        x, y = vehicle.centre_xy()
        self.body.position = (x, y)
        self.body.angle = vehicle.state.heading_rad
        self.shape = pymunk.Poly(self.body, _box_vertices(p.length_m, p.width_m))
        _cp.cpShapeSetCollisionType(self.shape._shape, int(category))  # the setters' calls
        _cp.cpShapeSetFriction(self.shape._shape, CONTACT_FRICTION)
        _cp.cpShapeSetElasticity(self.shape._shape, 0.0)
        self.shape.car = self  # type: ignore[attr-defined]
        self.control = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.control.position = (x, y)
        self.control.angle = self.body.angle
        pivot = pymunk.PivotJoint(self.control, self.body, (0.0, 0.0), (0.0, 0.0))
        pivot.max_bias = 0.0
        pivot.max_force = TYRE_MU * CAR_MASS_KG * GRAVITY_M_S2
        gear = pymunk.GearJoint(self.control, self.body, 0.0, 1.0)
        gear.max_bias = 0.0
        gear.max_force = TYRE_MU * CAR_MASS_KG * GRAVITY_M_S2 * p.length_m / 2.0
        space.add(self.body, self.shape, self.control, pivot, gear)
        # The hot loop reads and writes the bodies through chipmunk's C functions (what pymunk's
        # properties call, without building a Vec2d or going through the attribute hooks): the
        # same numbers, several times cheaper per access.
        self._b, self._c = self.body._body, self.control._body
        # The control body's velocity as last set. A kinematic body's velocity changes only
        # when it is set (chipmunk integrates no force into it, and contact and joint impulses
        # scale by its inverse mass, 0), so this equals by value what chipmunk would return
        # (a -0.0 may read back as 0.0, the same to the tests below), read for free.
        self._cvx = self._cvy = self._cw = 0.0

    def set_control(self, vx: float, vy: float, omega: float) -> None:
        """Set the control body's velocity (and its cached copy): the only way to change it."""
        self._cvx, self._cvy, self._cw = vx, vy, omega
        _cp.cpBodySetVelocity(self._c, (vx, vy))
        _cp.cpBodySetAngularVelocity(self._c, omega)

    def drive(self, fraction: float, span_s: float) -> None:
        """Command the bicycle's motion at ``fraction`` of the period for the next ``span_s``.

        The control body gets the centre velocity of the bicycle model at the commanded speed,
        pointed along the heading the car will have half-way through ``span_s`` (the midpoint
        rule: over a whole period far from everything this is the closed-form bicycle step).
        Joint anchors sit at both bodies' centres, so only velocities are matched.
        """
        v = self.vehicle
        speed = v.v_start_m_s + (v.v_end_m_s - v.v_start_m_s) * fraction
        omega = v.yaw_rate(speed)
        heading = _cp.cpBodyGetAngle(self._b) + 0.5 * omega * span_s
        c, s = math.cos(heading), math.sin(heading)
        d = v._d
        vx, vy = speed * c - omega * d * s, speed * s + omega * d * c
        # pymunk moves a body with the velocity of the previous step's solve before it solves
        # the joints again. An undisturbed car (moving exactly as last commanded: no contact
        # acted on it) takes the new command at once, so that free driving is the bicycle
        # model's path; a disturbed one is pulled towards it by the force-bounded joints.
        if self.undisturbed():
            _cp.cpBodySetVelocity(self._b, (vx, vy))
            _cp.cpBodySetAngularVelocity(self._b, omega)
        self.set_control(vx, vy, omega)

    def undisturbed(self) -> bool:
        """Whether the body moves exactly as last commanded (no contact acted on it)."""
        bv = _cp.cpBodyGetVelocity(self._b)
        return (abs(bv.x - self._cvx) < 1e-6 and abs(bv.y - self._cvy) < 1e-6
                and abs(_cp.cpBodyGetAngularVelocity(self._b) - self._cw) < 1e-6)

    def sync(self, dt_s: float) -> None:
        """Copy the body's actual motion back into the vehicle state (after a control period)."""
        b, vehicle = self._b, self.vehicle
        state = vehicle.state
        p = _cp.cpBodyGetPosition(b)
        angle = _cp.cpBodyGetAngle(b)
        vehicle.set_centre(p.x, p.y, angle)
        c, s = math.cos(angle), math.sin(angle)
        v = _cp.cpBodyGetVelocity(b)
        speed = v.x * c + v.y * s
        omega = _cp.cpBodyGetAngularVelocity(b)
        if self.undisturbed():
            # Undisturbed: the car is where the bicycle model put it, at the period's end speed
            # (the control velocity was the mid-period one).
            speed = vehicle.v_end_m_s
            omega = vehicle.yaw_rate(speed)
        state.accel_long_m_s2 = (speed - state.speed_m_s) / dt_s
        state.accel_lat_m_s2 = speed * omega
        state.yaw_rate_rad_s = omega
        state.speed_m_s = speed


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
        self._top_speed = max(
            layout.victim_params.max_speed_m_s, layout.adversary_params.max_speed_m_s,
            layout.victim_params.max_reverse_speed_m_s,
            layout.adversary_params.max_reverse_speed_m_s)
        # Far from everything: at most MAX_TRAVEL_M per physics step.
        self.substeps = max(1, int(layout.episode.physics_substeps),
                            math.ceil(self._top_speed * self.dt_s / MAX_TRAVEL_M))
        self.space = pymunk.Space()
        self.space.gravity = (0.0, 0.0)
        self.space.collision_slop = COLLISION_SLOP_M
        self.space.iterations = 20
        self.contacts: Counter[tuple[Category, Category]] = Counter()
        #: Contacts that began during the last ``step`` call, with severity.
        self.new_contact_events: list[Contact] = []
        self._awaiting_impulse: dict[tuple[int, int], Contact] = {}
        self._callback_error: BaseException | None = None  # see _guarded
        #: Deepest interpenetration of any two shapes seen so far [m] (>= 0).
        self.max_penetration_m = 0.0
        #: Physics steps taken so far.
        self.physics_steps = 0

        self.victim = Vehicle(layout.victim_params, layout.victim_start)
        self.adversaries = [Vehicle(layout.adversary_params, a.pose) for a in layout.adversaries]
        self._cars = [_Car(self.space, self.victim, Category.VICTIM, None)] + [
            _Car(self.space, a, Category.ADVERSARY, i) for i, a in enumerate(self.adversaries)
        ]

        static = self.space.static_body
        params = layout.victim_params
        self._static_boxes: list[Box] = []
        for pose in layout.parked:
            box = Box(pose.x_m, pose.y_m, params.length_m, params.width_m, pose.heading_rad)
            self._add_static_box(static, box, Category.ENVIRONMENT)
        for wall in layout.lot.walls:
            self._add_static_box(static, wall, Category.WALL)

        begin, pre_solve, post_solve = (self._guarded(self._on_begin),
                                        self._guarded(self._on_pre_solve),
                                        self._guarded(self._on_post_solve))
        for a, b in (
            (Category.VICTIM, Category.ADVERSARY),
            (Category.VICTIM, Category.ENVIRONMENT),
            (Category.VICTIM, Category.WALL),
            (Category.ADVERSARY, Category.ENVIRONMENT),
            (Category.ADVERSARY, Category.WALL),
            (Category.ADVERSARY, Category.ADVERSARY),
        ):
            self.space.on_collision(int(a), int(b), begin=begin, pre_solve=pre_solve,
                                    post_solve=post_solve)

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
        xmin, ymin, xmax, ymax = layout.lot.bounds_m
        self._bounds = (xmin, ymin, xmax, ymax)
        self._static_circles = [
            (box.x_m, box.y_m, math.hypot(box.length_m, box.width_m) / 2.0)
            for box in self._static_boxes[:len(layout.parked)]
        ]
        for car in self._cars:
            car.vehicle.command(0.0, 1.0, 0.0, False, self.dt_s)
            car.drive(0.0, 0.0)
        with deferred():  # its callbacks run too: interrupts held as in ``step``
            self.space.step(1e-6)  # detect overlaps present at the start
        self._raise_callback_error()
        self.new_contact_events.clear()
        self._space_ptr = self.space._space

    # -- construction helpers -------------------------------------------------------------
    def _add_static_box(self, body: pymunk.Body, box: Box, category: Category) -> None:
        c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
        vertices = [
            (box.x_m + c * dx - s * dy, box.y_m + s * dx + c * dy)
            for dx, dy in _box_vertices(box.length_m, box.width_m)
        ]
        shape = pymunk.Poly(body, vertices)
        # What the collision_type, friction and elasticity setters call, without their hooks.
        _cp.cpShapeSetCollisionType(shape._shape, int(category))
        _cp.cpShapeSetFriction(shape._shape, CONTACT_FRICTION)
        _cp.cpShapeSetElasticity(shape._shape, 0.0)
        self.space.add(shape)
        self._static_boxes.append(box)

    # -- contact callbacks ----------------------------------------------------------------
    def _guarded(self, callback: Callable[[pymunk.Arbiter, pymunk.Space, object], None],
                 ) -> Callable[[pymunk.Arbiter, pymunk.Space, object], None]:
        """``callback`` with what it raises held until the physics step returns.

        pymunk calls contact callbacks through cffi, which reports an exception raised in one
        as unraisable and carries on: an error of the callback's own was lost that way, and so
        was a Ctrl-C raised in it by Python's default handler. (``advtest.cli``'s handlers
        hold an interrupt that comes during ``step`` until its end instead, so that none is
        raised in pymunk's own wrapper code either, where this guard cannot reach.)
        """
        def call(arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
            try:
                callback(arbiter, space, data)
            except BaseException as exc:  # noqa: BLE001 - re-raised after the step
                if self._callback_error is None:
                    self._callback_error = exc

        return call

    def _raise_callback_error(self) -> None:
        """Raise what a contact callback raised during the last step (once)."""
        if self._callback_error is not None:
            exc, self._callback_error = self._callback_error, None
            raise exc

    def _on_begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        sa, sb = arbiter.shapes
        pair = (Category(sa.collision_type), Category(sb.collision_type))
        ba, bb = arbiter.bodies
        points = arbiter.contact_point_set.points
        normal = arbiter.normal
        speed = 0.0
        if points:
            p = points[0].point_a
            va = ba.velocity_at_world_point(p)
            vb = bb.velocity_at_world_point(p)
            speed = abs((va.x - vb.x) * normal.x + (va.y - vb.y) * normal.y)
        car_a = getattr(sa, "car", None)
        car_b = getattr(sb, "car", None)
        adv = [c.index for c in (car_a, car_b) if c is not None and c.index is not None]
        event = Contact(pair[0], pair[1], adv[0] if adv else None, speed,
                        other_adversary=adv[1] if len(adv) > 1 else None)
        self.contacts[pair] += 1
        self.new_contact_events.append(event)
        self._awaiting_impulse[(id(sa), id(sb))] = event
        self._track_penetration(arbiter)

    def _on_pre_solve(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._track_penetration(arbiter)

    def _on_post_solve(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        if self._awaiting_impulse:
            sa, sb = arbiter.shapes
            event = self._awaiting_impulse.pop((id(sa), id(sb)), None)
            if event is not None:
                event.impulse_n_s = float(arbiter.total_impulse.length)

    def _track_penetration(self, arbiter: pymunk.Arbiter) -> None:
        for point in arbiter.contact_point_set.points:
            depth = -point.distance
            if depth > self.max_penetration_m:
                self.max_penetration_m = depth

    # -- stepping -------------------------------------------------------------------------
    def _physics_steps_for_period(self) -> int:
        """Physics steps for the coming control period (fine near another shape).

        Fine only where a moving car could reach another shape within the period (bounding
        circles against parked cars and cars, the lot's inner bounds against walls:
        conservative, cheap).
        """
        dt = self.dt_s
        # The fastest point of each car: its commanded or actual (after an impact) linear speed
        # plus what a spin adds at its corners.
        speeds, centres = [], []
        for car in self._cars:
            v = _cp.cpBodyGetVelocity(car._b)
            linear = max(abs(car.vehicle.v_start_m_s), abs(car.vehicle.v_end_m_s),
                         math.hypot(v.x, v.y))
            speeds.append(linear + abs(_cp.cpBodyGetAngularVelocity(car._b)) * car.radius)
            centres.append(car.vehicle.centre_xy())
        closing = 0.0
        xmin, ymin, xmax, ymax = self._bounds
        margin = 0.05 + COLLISION_SLOP_M
        for i, car in enumerate(self._cars):
            own = speeds[i]
            if own < 1e-6:
                continue
            reach = own * dt + margin
            x, y = centres[i]
            r = car.radius + reach
            if x - r < xmin or x + r > xmax or y - r < ymin or y + r > ymax:
                closing = max(closing, own)
            for px, py, pr in self._static_circles:
                if (x - px) ** 2 + (y - py) ** 2 < (r + pr) ** 2:
                    closing = max(closing, own)
                    break
            for j, other in enumerate(self._cars):
                if j == i:
                    continue
                ox, oy = centres[j]
                rr = r + other.radius + speeds[j] * dt
                if (x - ox) ** 2 + (y - oy) ** 2 < rr * rr:
                    closing = max(closing, own + speeds[j])
        fine = math.ceil(closing * dt / MAX_CLOSING_M) if closing > 0.0 else 0
        return max(self.substeps, fine)

    def step(
        self,
        victim_action: Sequence[float] | np.ndarray | None,
        adversary_actions: Sequence[Sequence[float] | np.ndarray | None] = (),
    ) -> list[tuple[Category, Category]]:
        """Advance one control period; returns the contacts that began during it.

        Args:
            victim_action: ``(throttle, brake, steer, reverse)`` in physical units (throttle and
                brake in [0, 1], steer in [-1, 1], reverse when > 0.5); None brakes to a stop.
            adversary_actions: One action per adversary, same layout; missing ones brake.
        """
        self.new_contact_events.clear()
        dt = self.dt_s
        self.victim.command(*_unpack(victim_action), dt)
        for i, vehicle in enumerate(self.adversaries):
            vehicle.command(*_unpack(adversary_actions[i] if i < len(adversary_actions)
                                     else None), dt)
        n = self._physics_steps_for_period()
        h = dt / n
        # Interrupts held for the step: raised inside a contact callback (Python checks for
        # signals as pymunk's callback wrapper starts), cffi would drop them.
        hold()
        try:
            self._advance(n, h)
        finally:
            release()  # raises an interrupt that came during the step
        self._raise_callback_error()
        return [(event.a, event.b) for event in self.new_contact_events]

    def _advance(self, n: int, h: float) -> None:
        """``n`` physics steps of ``h`` seconds, the cars driven, then synced to their bodies."""
        dt, cars = self.dt_s, self._cars
        # The space's step without pymunk's wrapper. The wrapper defers adds and removes made
        # from callbacks, runs post-step callbacks and checks new bodies' mass and moment (done
        # by the first step, in __init__). The world's callbacks add and remove nothing and
        # register no post-step callbacks; a future one that did would need space.step again.
        step, space = _cp.cpSpaceStep, self._space_ptr
        if n == self.substeps:
            # Far from everything: one command for the whole period (the midpoint rule).
            for car in cars:
                car.drive(0.5, dt)
            for _ in range(n):
                step(space, h)
        else:
            # Near another shape: a command per physics step, so contacts act on the path.
            # ``_Car.drive`` inlined, with each car's constants of the period taken once (the
            # same expressions in the same order, so the same numbers).
            get_angle, get_v, get_w = (_cp.cpBodyGetAngle, _cp.cpBodyGetVelocity,
                                       _cp.cpBodyGetAngularVelocity)
            set_v, set_w = _cp.cpBodySetVelocity, _cp.cpBodySetAngularVelocity
            # Per car: its bodies, its constants of the period, and its control body's velocity
            # as last set (``_Car.set_control``'s cache, kept here and written back after).
            plan = []
            for car in cars:
                v = car.vehicle
                plan.append([car._b, car._c, v.v_start_m_s, v.v_end_m_s - v.v_start_m_s,
                             math.tan(v.state.steer_rad), v.params.wheelbase_m, v._d,
                             car._cvx, car._cvy, car._cw])
            cos, sin = math.cos, math.sin
            for k in range(n):
                fraction = (k + 0.5) / n
                for row in plan:
                    b, c, v0, dv, tan_steer, wheelbase, d, cvx, cvy, cw = row
                    speed = v0 + dv * fraction
                    omega = speed * tan_steer / wheelbase
                    heading = get_angle(b) + 0.5 * omega * h
                    ch, sh = cos(heading), sin(heading)
                    od = omega * d
                    velocity = (speed * ch - od * sh, speed * sh + od * ch)
                    bv = get_v(b)
                    if (abs(bv.x - cvx) < 1e-6 and abs(bv.y - cvy) < 1e-6
                            and abs(get_w(b) - cw) < 1e-6):
                        set_v(b, velocity)
                        set_w(b, omega)
                    set_v(c, velocity)
                    set_w(c, omega)
                    row[7], row[8] = velocity
                    row[9] = omega
                step(space, h)
            for car, row in zip(cars, plan, strict=True):
                car._cvx, car._cvy, car._cw = row[7], row[8], row[9]
        self.physics_steps += n
        self._awaiting_impulse.clear()
        for car in cars:
            car.sync(dt)

    def outside_lot(self) -> list[str]:
        """Cars whose centre lies outside the lot's bounds (``victim``, ``adversary0``, ...)."""
        xmin, ymin, xmax, ymax = self._bounds
        out = []
        for car in self._cars:
            p = _cp.cpBodyGetPosition(car._b)
            x, y = p.x, p.y
            if not (xmin - 1e-6 <= x <= xmax + 1e-6 and ymin - 1e-6 <= y <= ymax + 1e-6):
                out.append("victim" if car.index is None else f"adversary{car.index}")
        return out

    # -- queries --------------------------------------------------------------------------
    def victim_ranges(self) -> np.ndarray:
        """The victim's range-sensor reading (metres), against walls, parked cars, adversaries.

        Same result as ``RangeSensor.read`` over the scene's boxes, computed as two small
        matrix products over cached box axes (only the adversaries' rows change per step).
        ``victim_ranges_batch`` computes the same for many worlds at once.
        """
        axes, axis_dot_centre, half, base, x, y, c, s = self._sensor_state()
        n_boxes = len(self._centres)
        if n_boxes == 0:
            return np.full(self.sensor.n_rays, self.sensor.max_range_m, dtype=np.float32)
        d = axes @ (base @ np.array(((c, s), (-s, c)))).T  # (2B, R) ray directions per axis
        o = axes @ np.array((x, y)) - axis_dot_centre  # (2B,) ray origin per axis
        return _slab_ranges(d, o, half, n_boxes, self.sensor.max_range_m)

    def _sensor_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float,
                                     float, float, float]:
        """The cached box axes with the adversaries' rows updated; the victim's x, y, cos, sin."""
        axes, axis_dot_centre, half, base = self._sensor_axes()
        n_static, n_boxes = len(self._static_boxes), len(self._centres)
        for j, adversary in enumerate(self.adversaries):
            x, y = adversary.centre_xy()
            c, s = math.cos(adversary.state.heading_rad), math.sin(adversary.state.heading_rad)
            k, m = n_static + j, n_boxes + n_static + j
            axes[k, 0], axes[k, 1], axes[m, 0], axes[m, 1] = c, s, -s, c
            axis_dot_centre[k], axis_dot_centre[m] = c * x + s * y, -s * x + c * y
        x, y = self.victim.centre_xy()
        c, s = math.cos(self.victim.state.heading_rad), math.sin(self.victim.state.heading_rad)
        return axes, axis_dot_centre, half, base, x, y, c, s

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

    def in_block_area(self, vehicle: Vehicle, rule: str | None = None) -> bool:
        """Whether ``vehicle`` is in Ar_tgt (the blocking area) by the layout's rule.

        ``rule`` overrides it: ``centre`` inside the area, or any part of its ``footprint``
        overlapping it.
        """
        test = getattr(self, "_block_test", None)
        if test is None:
            test = self._block_test = BoxTest(self.layout.block_area)
        return test(vehicle, rule or self.layout.block_rule)

    def in_box(self, vehicle: Vehicle, b: Box, rule: str) -> bool:
        """Whether ``vehicle`` is in box ``b`` by ``rule`` (``centre`` or ``footprint``)."""
        x, y = vehicle.centre_xy()
        if rule == "centre":
            return b.contains(x, y)
        return _rects_overlap(
            (x, y, vehicle.state.heading_rad, vehicle.params.length_m, vehicle.params.width_m),
            (b.x_m, b.y_m, b.heading_rad, b.length_m, b.width_m),
        )

    def victim_pose(self) -> Pose:
        """The victim's centre pose."""
        return self.victim.centre_pose()


def _slab_ranges(d: np.ndarray, o: np.ndarray, half: np.ndarray, n_boxes: int,
                 max_range_m: float) -> np.ndarray:
    """Ranges from ray directions ``d`` (..., 2B, R) and origins ``o`` (..., 2B) per box axis.

    The slab method, element by element (so a batch of worlds gives each world's numbers
    exactly): per box the entry and exit distances over its two axes, the nearest hit per ray.
    """
    flat = np.abs(d) < 1e-12
    if flat.any():
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            inv = 1.0 / np.where(flat, 1e-12, d)
            t1 = (-half - o)[..., None] * inv
            t2 = (half - o)[..., None] * inv
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
        # An axis-parallel ray crosses that slab always (origin inside it) or never.
        inside = np.broadcast_to((np.abs(o) <= half)[..., None], d.shape)
        lo[flat] = np.where(inside[flat], -np.inf, np.inf)
        hi[flat] = np.inf
    else:  # |d| >= 1e-12 everywhere: nothing to silence (the context costs ~1/5 of a read)
        inv = 1.0 / d
        t1 = (-half - o)[..., None] * inv
        t2 = (half - o)[..., None] * inv
        lo, hi = np.minimum(t1, t2), np.maximum(t1, t2)
    shape = (*d.shape[:-2], 2, n_boxes, d.shape[-1])
    t_near = lo.reshape(shape).max(axis=-3)
    t_far = hi.reshape(shape).min(axis=-3)
    t_hit = np.maximum(t_near, 0.0)
    hit = (t_far >= t_hit) & (t_near < np.inf)
    dist = np.where(hit, t_hit, np.inf).min(axis=-2)
    return np.minimum(dist, max_range_m).astype(np.float32)


def victim_ranges_batch(worlds: Sequence[World]) -> list[np.ndarray]:
    """``[w.victim_ranges() for w in worlds]``, the same numbers, with numpy calls per group.

    Worlds with the same number of boxes and the same sensor are stacked: their matrix
    products run as one stacked ``matmul`` (each world's product is the same 2-D product as
    on its own) and the slab arithmetic element by element over the stack.
    """
    out: list[np.ndarray | None] = [None] * len(worlds)
    groups: dict[tuple[int, int, float], list[int]] = {}
    for i, world in enumerate(worlds):
        key = (len(world._centres), world.sensor.n_rays, world.sensor.max_range_m)
        if key[0] == 0:
            out[i] = world.victim_ranges()
        else:
            groups.setdefault(key, []).append(i)
    for (n_boxes, _, max_range), members in groups.items():
        if len(members) == 1:
            out[members[0]] = worlds[members[0]].victim_ranges()
            continue
        states = [worlds[i]._sensor_state() for i in members]
        axes = np.stack([st[0] for st in states])  # (W, 2B, 2)
        offsets = np.stack([st[1] for st in states])  # (W, 2B)
        half = np.stack([st[2] for st in states])  # (W, 2B)
        base = states[0][3]  # (R, 2), the same rays in every world of the group
        rot = np.array([((c, s), (-s, c)) for *_, c, s in states])  # (W, 2, 2)
        xy = np.array([(x, y) for *_, x, y, _c, _s in states])  # (W, 2)
        d = axes @ (base @ rot).transpose(0, 2, 1)  # (W, 2B, R)
        o = (axes @ xy[:, :, None])[..., 0] - offsets  # (W, 2B)
        ranges = _slab_ranges(d, o, half, n_boxes, max_range)
        for row, i in enumerate(members):
            out[i] = ranges[row]
    return out  # type: ignore[return-value]


class Footprint:
    """A car's footprint at one moment, for ``BoxTest.hit``: centre, corners, axes, radius."""

    __slots__ = ("x", "y", "corners", "axes", "radius")

    def __init__(self, vehicle: Vehicle) -> None:
        x, y = vehicle.centre_xy()
        h, p = vehicle.state.heading_rad, vehicle.params
        c, s = math.cos(h), math.sin(h)
        self.x, self.y = x, y
        self.corners = _corners(x, y, h, p.length_m, p.width_m)
        self.axes = ((c, s), (-s, c))
        self.radius = math.hypot(p.length_m, p.width_m) / 2.0


class BoxTest:
    """``World.in_box`` for one fixed box, with the box's constants computed once.

    The same arithmetic in the same order as ``Box.contains`` (rule ``centre``) and
    ``_rects_overlap`` (rule ``footprint``), so the same answers; the hot loops call it for the
    blocking area of every adversary on every step (``hit`` with one ``Footprint`` per car and
    step serves several boxes).
    """

    __slots__ = ("_centre", "_corners", "_axes", "_radius")

    def __init__(self, b: Box) -> None:
        c, s = math.cos(b.heading_rad), math.sin(b.heading_rad)
        self._centre = (c, s, b.x_m, b.y_m, b.length_m / 2.0, b.width_m / 2.0)
        self._corners = _corners(b.x_m, b.y_m, b.heading_rad, b.length_m, b.width_m)
        self._axes = ((c, s), (-s, c))
        self._radius = math.hypot(b.length_m, b.width_m) / 2.0

    def __call__(self, vehicle: Vehicle, rule: str) -> bool:
        """Whether ``vehicle`` is in the box by ``rule`` (``centre`` or ``footprint``)."""
        if rule == "centre":  # no footprint needed (the hot loops' default rule)
            return self._contains(*vehicle.centre_xy())
        return self.hit(Footprint(vehicle), rule)

    def _contains(self, x: float, y: float) -> bool:
        """``Box.contains(x, y)`` with the box's constants."""
        c, s, bx, by, hl, hw = self._centre
        dx, dy = x - bx, y - by
        return abs(c * dx + s * dy) <= hl and abs(-s * dx + c * dy) <= hw

    def hit(self, car: Footprint, rule: str) -> bool:
        """``self(vehicle, rule)`` for the car whose footprint ``car`` is."""
        if rule == "centre":
            return self._contains(car.x, car.y)
        dx, dy = car.x - self._centre[2], car.y - self._centre[3]
        # Bounding circles 1 mm apart: the rectangles are apart by more than any rounding of
        # the separating-axis test below, so its answer (False) is known without it.
        reach = self._radius + car.radius + 1e-3
        if dx * dx + dy * dy > reach * reach:
            return False
        (a0x, a0y), (a1x, a1y), (a2x, a2y), (a3x, a3y) = car.corners
        (b0x, b0y), (b1x, b1y), (b2x, b2y), (b3x, b3y) = self._corners
        for ax, ay in (*car.axes, *self._axes):
            pa0, pa1, pa2, pa3 = a0x * ax + a0y * ay, a1x * ax + a1y * ay, \
                a2x * ax + a2y * ay, a3x * ax + a3y * ay
            pb0, pb1, pb2, pb3 = b0x * ax + b0y * ay, b1x * ax + b1y * ay, \
                b2x * ax + b2y * ay, b3x * ax + b3y * ay
            if max(pa0, pa1, pa2, pa3) < min(pb0, pb1, pb2, pb3) or \
                    max(pb0, pb1, pb2, pb3) < min(pa0, pa1, pa2, pa3):
                return False
        return True


def _unpack(action: Sequence[float] | np.ndarray | None) -> tuple[float, float, float, bool]:
    """Physical controls from an action (None or empty: brake to a stop, in the current gear)."""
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
