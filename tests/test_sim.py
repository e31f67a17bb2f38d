"""Simulator: kinematic bicycle limits, contact events, tunnelling, range sensor, block area."""

from __future__ import annotations

import dataclasses
import math
import struct
import warnings
from collections import Counter
from enum import IntEnum
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from advtest.scenario import ScenarioError, load_scenario, sample_layout
from advtest.scenario.layout import AdversaryStart, Box, EpisodeSettings, Layout, Pose
from advtest.scenario.sampling import parked_pose
from advtest.sim.sensors import RangeSensor
from advtest.sim.vehicle import Vehicle, wrap_angle
from advtest.sim.world import Category, World

ROOT = Path(__file__).resolve().parents[1]
NOMINAL = load_scenario(ROOT / "scenarios" / "nominal.yaml")
ADJACENT_EXIT = load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml")
NORTH = math.pi / 2
DT_S = 0.05  # one physics substep of the shipped scenarios (10 Hz, 2 substeps)


def nominal_layout(**changes: object) -> Layout:
    """Nominal seed 0 (one north row, target north[7] at x = 22.5 m), with fields replaced."""
    return dataclasses.replace(sample_layout(NOMINAL, 0), **changes)  # type: ignore[arg-type]


def place(vehicle: Vehicle, pose: Pose, speed_m_s: float = 0.0) -> None:
    """Put a vehicle's centre at ``pose`` (the world syncs its body on the next step)."""
    d = vehicle.params.rear_axle_to_centre_m
    s = vehicle.state
    s.rear_x_m = pose.x_m - d * math.cos(pose.heading_rad)
    s.rear_y_m = pose.y_m - d * math.sin(pose.heading_rad)
    s.heading_rad = pose.heading_rad
    s.speed_m_s = speed_m_s


def state_bits(vehicle: Vehicle) -> tuple[bytes | int | bool, ...]:
    """The state as exact bit patterns (so -0.0 and 0.0, or 1 ulp, differ)."""
    return tuple(
        struct.pack("<d", v) if isinstance(v, float) else v
        for v in dataclasses.asdict(vehicle.state).values()
    )


# -- vehicle ---------------------------------------------------------------------------------

finite = st.floats(allow_nan=False, allow_infinity=False)
actions = st.tuples(
    st.one_of(finite, st.floats(-0.5, 1.5)),  # throttle
    st.one_of(finite, st.floats(-0.5, 1.5)),  # brake
    st.one_of(finite, st.floats(-1.5, 1.5)),  # steer
    st.booleans(),  # reverse
)
action_sequences = st.lists(actions, min_size=1, max_size=120)


@settings(max_examples=60, deadline=None)
@given(sequence=action_sequences)
def test_vehicle_limits_hold_under_any_finite_actions(sequence):
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), Pose(0.0, 0.0, 0.3))
    p = vehicle.params
    max_delta = p.max_steer_rate_rad_s * DT_S
    for action in sequence:
        steer_before = vehicle.state.steer_rad
        vehicle.step(*action, DT_S)
        s = vehicle.state
        values = [v for v in dataclasses.asdict(s).values() if isinstance(v, float)]
        assert all(math.isfinite(v) for v in values), s
        assert -p.max_reverse_speed_m_s <= s.speed_m_s <= p.max_speed_m_s
        assert abs(s.steer_rad) <= p.max_steer_rad + 1e-12
        assert abs(s.steer_rad - steer_before) <= max_delta + 1e-12
        assert -math.pi <= s.heading_rad < math.pi


@pytest.mark.parametrize("reverse", [False, True])
def test_full_throttle_reaches_exactly_the_top_speed(reverse):
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), Pose(0.0, 0.0, 0.0))
    p = vehicle.params
    top = -p.max_reverse_speed_m_s if reverse else p.max_speed_m_s
    for _ in range(100):
        vehicle.step(1.0, 0.0, 0.0, reverse, DT_S)
    assert vehicle.state.speed_m_s == top
    # Over-range throttle changes nothing.
    vehicle.step(50.0, -3.0, 0.0, reverse, DT_S)
    assert vehicle.state.speed_m_s == top
    x0 = vehicle.centre_xy()[0]
    vehicle.step(1.0, 0.0, 0.0, reverse, DT_S)
    assert vehicle.centre_xy()[0] - x0 == pytest.approx(top * DT_S, abs=1e-12)


@settings(max_examples=40, deadline=None)
@given(gears=st.lists(st.booleans(), max_size=60))
def test_reverse_changes_count_every_gear_change(gears):
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), Pose(0.0, 0.0, 0.0))
    expected, current = 0, False
    for reverse in gears:
        expected += reverse != current
        current = reverse
        vehicle.step(0.5, 0.0, 0.0, reverse, DT_S)
        assert vehicle.state.reverse is reverse
        assert vehicle.state.reverse_changes == expected


@settings(max_examples=60, deadline=None)
@given(
    speed=st.floats(-2.0, 3.0),
    steps=st.lists(
        st.tuples(st.floats(0.0, 1.0), st.floats(-1.0, 1.0), st.booleans()),
        min_size=1,
        max_size=80,
    ),
)
def test_braking_never_reverses_motion(speed, steps):
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), Pose(0.0, 0.0, 0.0))
    vehicle.state.speed_m_s = speed
    for brake, steer, reverse in steps:
        before = vehicle.state.speed_m_s
        vehicle.step(0.0, brake, steer, reverse, DT_S)
        after = vehicle.state.speed_m_s
        assert after * before >= 0.0, (before, after)
        assert abs(after) <= abs(before)


@pytest.mark.parametrize("speed", [3.0, -2.0, 0.7])
def test_full_brake_stops_and_holds(speed):
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), Pose(0.0, 0.0, 0.0))
    vehicle.state.speed_m_s = speed
    reverse = speed < 0  # in the gear of the motion: no throttle pushes either way
    n_stop = math.ceil(abs(speed) / (vehicle.params.max_brake_m_s2 * DT_S))
    for _ in range(n_stop):
        vehicle.step(0.0, 1.0, 0.0, reverse, DT_S)
    assert vehicle.state.speed_m_s == 0.0
    x, y = vehicle.centre_xy()
    for _ in range(20):
        vehicle.step(0.0, 1.0, 0.0, not reverse, DT_S)
    assert vehicle.state.speed_m_s == 0.0
    assert vehicle.centre_xy() == (x, y)


@settings(max_examples=30, deadline=None)
@given(sequence=action_sequences)
def test_vehicle_is_deterministic_bit_for_bit(sequence):
    a = Vehicle(NOMINAL.vehicle.to_params(), Pose(1.0, -2.0, 0.4))
    b = Vehicle(NOMINAL.vehicle.to_params(), Pose(1.0, -2.0, 0.4))
    for action in sequence:
        a.step(*action, DT_S)
        b.step(*action, DT_S)
        assert state_bits(a) == state_bits(b)


def test_wrap_angle_range():
    for angle in (-10.0, -math.pi, 0.0, math.pi, 3 * math.pi + 0.1, 100.0):
        wrapped = wrap_angle(angle)
        assert -math.pi <= wrapped < math.pi
        assert math.isclose(math.cos(wrapped), math.cos(angle), abs_tol=1e-9)
        assert math.isclose(math.sin(wrapped), math.sin(angle), abs_tol=1e-9)


def test_centre_pose_round_trips_the_start():
    start = Pose(3.0, -1.5, 2.0)
    vehicle = Vehicle(NOMINAL.vehicle.to_params(), start)
    pose = vehicle.centre_pose()
    assert pose.x_m == pytest.approx(start.x_m, abs=1e-12)
    assert pose.y_m == pytest.approx(start.y_m, abs=1e-12)
    assert pose.heading_rad == start.heading_rad
    assert vehicle.centre_xy() == (pose.x_m, pose.y_m)


# -- world: categories and contacts ----------------------------------------------------------


def test_category_is_an_int_enum_of_the_four_parties():
    assert issubclass(Category, IntEnum)
    assert {c.name for c in Category} == {"VICTIM", "ADVERSARY", "ENVIRONMENT", "WALL"}
    assert len({int(c) for c in Category}) == 4
    world = World(sample_layout(ADJACENT_EXIT, 0))
    types = Counter(Category(shape.collision_type) for shape in world.space.shapes)
    layout = world.layout
    assert types == {
        Category.VICTIM: 1,
        Category.ADVERSARY: len(layout.adversaries),
        Category.ENVIRONMENT: len(layout.parked),
        Category.WALL: len(layout.lot.walls),
    }


def _adversary_layout(adversary_pose: Pose, victim_start: Pose, parked: tuple[Pose, ...]) -> Layout:
    base = sample_layout(ADJACENT_EXIT, 0)
    start = base.adversaries[0]
    return dataclasses.replace(
        base,
        adversaries=(AdversaryStart(start.slot, start.facing, adversary_pose),),
        victim_start=victim_start,
        parked=parked,
    )


PARKED_19_5 = (Pose(19.5, 6.5, NORTH),)  # north[6], nose in
#: (mover, layout, expected pair). Victims idle away from everything when the adversary moves.
CONTACT_CASES = {
    "victim-parked-car": (
        "victim",
        nominal_layout(parked=PARKED_19_5, victim_start=Pose(19.5, 0.0, NORTH)),
        (Category.VICTIM, Category.ENVIRONMENT),
    ),
    "victim-wall": (
        "victim",
        nominal_layout(parked=(), victim_start=Pose(-8.0, 0.0, math.pi)),
        (Category.VICTIM, Category.WALL),
    ),
    "adversary-wall": (
        "adversary",
        _adversary_layout(Pose(-8.0, 0.0, math.pi), Pose(30.0, 0.0, 0.0), ()),
        (Category.ADVERSARY, Category.WALL),
    ),
    "adversary-parked-car": (
        "adversary",
        _adversary_layout(Pose(19.5, 0.0, NORTH), Pose(30.0, 0.0, 0.0), PARKED_19_5),
        (Category.ADVERSARY, Category.ENVIRONMENT),
    ),
    "adversary-victim": (
        "adversary",
        _adversary_layout(Pose(0.0, 0.0, 0.0), Pose(12.0, 0.0, 0.0), ()),
        (Category.VICTIM, Category.ADVERSARY),
    ),
}


@pytest.mark.parametrize("case", list(CONTACT_CASES))
def test_contact_begin_recorded_once_per_category_pair(case):
    mover, layout, pair = CONTACT_CASES[case]
    world = World(layout)
    assert world.contacts == Counter()
    drive = (1.0, 0.0, 0.0, 0.0)
    hit_step = None
    for step in range(120):
        new = world.step(drive, ()) if mover == "victim" else world.step(None, [drive])
        if new:
            assert new == [pair]
            hit_step = step
            break
    assert hit_step is not None, "never touched the obstacle"
    # Keep pushing into it: the contact persists, so no new begin events.
    for _ in range(5):
        new = world.step(drive, ()) if mover == "victim" else world.step(None, [drive])
        assert new == []
    assert world.contacts == Counter({pair: 1})


@pytest.mark.parametrize("substeps", [1, 2, 5])
def test_world_follows_the_bicycle_model_in_free_driving(substeps):
    layout = nominal_layout(parked=(), episode=EpisodeSettings(physics_substeps=substeps))
    world = World(layout)
    # The world raises the substep count so no car travels more than MAX_TRAVEL_M per step.
    from advtest.sim.world import MAX_TRAVEL_M

    expected = max(substeps, math.ceil(layout.victim_params.max_speed_m_s * layout.episode.dt_s
                                       / MAX_TRAVEL_M))
    assert world.substeps == expected
    substeps = expected
    reference = Vehicle(layout.victim_params, layout.victim_start)
    dt = layout.episode.dt_s
    # The rigid body follows the closed-form bicycle step (midpoint rule) to within a millimetre
    # over the whole manoeuvre while nothing touches it.
    for action in [(1.0, 0.0, 0.4, 0.0)] * 10 + [(0.2, 0.5, -1.0, 1.0)] * 5:
        world.step(action, ())
        reference.step(action[0], action[1], action[2], action[3] > 0.5, dt)
        got, want = world.victim.centre_pose(), reference.centre_pose()
        assert (got.x_m, got.y_m, got.heading_rad) == pytest.approx(
            (want.x_m, want.y_m, want.heading_rad), abs=1e-2)
        assert world.victim.state.speed_m_s == pytest.approx(reference.state.speed_m_s, abs=1e-6)


def test_no_contacts_when_standing_still():
    world = World(sample_layout(ADJACENT_EXIT, 3))
    for _ in range(30):
        assert world.step(None, [None]) == []  # type: ignore[list-item]
    assert world.contacts == Counter()


# -- world: no tunnelling at top speed --------------------------------------------------------

#: (layout, start pose before the offset, gear reverse?, axis, direction, obstacle near face).
#: The car starts at its top speed in the direction of travel, ``offset`` metres short.
TUNNEL_CASES = {
    # East wall: inner face x = 44 m; forward at 3 m/s.
    "forward-east-wall": (nominal_layout(parked=()), Pose(30.0, 0.0, 0.0), False, 0, 1.0, 44.0),
    # West wall: inner face x = -14 m; reversing at 2 m/s (heading east, moving west).
    "reverse-west-wall": (nominal_layout(parked=()), Pose(-2.0, 0.0, 0.0), True, 0, -1.0, -14.0),
    # North wall: inner face y = 9.25 m, over an empty slot column.
    "forward-north-wall": (nominal_layout(parked=()), Pose(10.5, 0.0, NORTH), False, 1, 1.0,
                           9.25),
    # Parked car north[6] end-on from the aisle: its aisle end is at y = 6.5 - 2.25 m.
    "forward-parked-end-on": (nominal_layout(parked=PARKED_19_5), Pose(19.5, 0.0, NORTH), False,
                              1, 1.0, 4.25),
    # The same car side-on, driving along the row: its west side is at x = 19.5 - 0.9 m.
    "forward-parked-side-on": (nominal_layout(parked=PARKED_19_5), Pose(8.0, 6.5, 0.0), False, 0,
                               1.0, 18.6),
}
SETTINGS = {
    "shipped": EpisodeSettings(),
    "one-substep": EpisodeSettings(physics_substeps=1),
}


@pytest.mark.parametrize("settings_name", list(SETTINGS))
@pytest.mark.parametrize("case", list(TUNNEL_CASES))
def test_no_tunnelling_at_top_speed(case, settings_name):
    layout, start, reverse, axis, direction, face = TUNNEL_CASES[case]
    episode = SETTINGS[settings_name]
    params = layout.victim_params
    top_speed = params.max_reverse_speed_m_s if reverse else params.max_speed_m_s
    step_m = top_speed * episode.dt_s  # travel in one control step (all its substeps)
    # Centre-to-bumper in the direction of travel.
    reach_m = params.length_m / 2.0
    offsets = np.linspace(0.0, top_speed * episode.dt_s, 13)
    for offset in offsets:
        delta = [0.0, 0.0]
        delta[axis] = -direction * offset
        pose = Pose(start.x_m + delta[0], start.y_m + delta[1], start.heading_rad)
        world = World(dataclasses.replace(layout, victim_start=pose, episode=episode))
        place(world.victim, pose, speed_m_s=(-1.0 if reverse else 1.0) * top_speed)
        world.victim.state.reverse = reverse
        hit = None
        for _ in range(400):
            new = world.step((1.0, 0.0, 0.0, float(reverse)), ())
            centre = world.victim.centre_xy()[axis]
            if new:
                hit = centre
                break
            assert direction * (centre - face) < 0.0, f"centre passed the obstacle, offset {offset}"
        assert hit is not None, f"no contact from offset {offset}"
        # Contacts are reported per control step: when the first one is, the bumper is at most
        # one control step of travel into the obstacle.
        penetration = direction * (hit - face) + reach_m
        assert 0.0 <= penetration <= step_m + 1e-9, (offset, penetration)


def test_slow_control_rate_scenarios_are_rejected_or_do_not_tunnel(tmp_path):
    data = yaml.safe_load((ROOT / "scenarios" / "nominal.yaml").read_text())
    data["episode"] = {"timeout": 120, "control_hz": 0.5, "physics_substeps": 1}
    path = tmp_path / "slow.yaml"
    path.write_text(yaml.safe_dump(data))
    try:
        spec = load_scenario(path)
    except ScenarioError:
        return  # rejected when loaded: fine
    layout = dataclasses.replace(sample_layout(spec, 0), parked=())
    for start_x in np.arange(34.0, 40.01, 0.25):
        pose = Pose(float(start_x), 0.0, 0.0)
        world = World(dataclasses.replace(layout, victim_start=pose))
        place(world.victim, pose, speed_m_s=layout.victim_params.max_speed_m_s)
        for _ in range(10):
            if world.step((1.0, 0.0, 0.0, 0.0), ()):
                break
            assert world.victim.centre_xy()[0] < 44.0, f"tunnelled from x = {start_x}"


# -- range sensor ----------------------------------------------------------------------------


@pytest.mark.parametrize("distance_m", [0.25, 1.0, 3.3, 7.77, 9.99])
def test_ray_at_wall_reads_its_distance(distance_m):
    # Facing west at the west wall (inner face x = -14 m); nothing else in range on ray 0.
    world = World(nominal_layout(parked=(), victim_start=Pose(-14.0 + distance_m, 0.0, math.pi)))
    ranges = world.victim_ranges()
    assert ranges.shape == (16,)
    assert ranges.dtype == np.float32
    assert abs(float(ranges[0]) - distance_m) <= 1e-6
    # Ray 4 is 90 degrees counter-clockwise of the heading: south, the wall at y = -3.75 m.
    assert abs(float(ranges[4]) - 3.75) <= 1e-6
    # Ray 12 points north, at the north wall's inner face y = 9.25 m.
    assert abs(float(ranges[12]) - 9.25) <= 1e-6


@pytest.mark.parametrize("distance_m", [10.0, 12.5, 40.0])
def test_ray_beyond_max_range_reads_max_range(distance_m):
    world = World(nominal_layout(parked=(), victim_start=Pose(44.0 - distance_m, 0.0, 0.0)))
    ranges = world.victim_ranges()
    assert float(ranges[0]) == 10.0
    assert np.all((ranges >= 0.0) & (ranges <= 10.0))


def _layout_boxes(world: World) -> list[Box]:
    """Every obstacle the victim's sensor should see, built from the layout and the adversaries."""
    layout = world.layout
    p = layout.victim_params
    boxes = list(layout.lot.walls)
    boxes += [Box(q.x_m, q.y_m, p.length_m, p.width_m, q.heading_rad) for q in layout.parked]
    for adversary in world.adversaries:
        q = adversary.centre_pose()
        ap = adversary.params
        boxes.append(Box(q.x_m, q.y_m, ap.length_m, ap.width_m, q.heading_rad))
    return boxes


def _cross(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


def reference_ranges(
    x: float, y: float, heading: float, boxes: list[Box], n_rays: int, max_range_m: float
) -> np.ndarray:
    """Brute force: each ray against each edge of each (closed) box; 0 from inside a box."""
    out = np.full(n_rays, max_range_m)
    for k in range(n_rays):
        angle = heading + k * (2.0 * math.pi / n_rays)
        dx, dy = math.cos(angle), math.sin(angle)
        best = math.inf
        for box in boxes:
            if box.contains(x, y):
                best = 0.0
                break
            corners = box.corners()
            for i in range(4):
                (px, py), (qx, qy) = corners[i], corners[(i + 1) % 4]
                ex, ey = qx - px, qy - py
                denom = _cross(dx, dy, ex, ey)
                if denom == 0.0:
                    continue  # parallel: the adjacent edges catch a grazing ray
                wx, wy = px - x, py - y
                t = _cross(wx, wy, ex, ey) / denom
                s = _cross(wx, wy, dx, dy) / denom
                if t >= 0.0 and -1e-12 <= s <= 1.0 + 1e-12:
                    best = min(best, t)
        out[k] = min(best, max_range_m)
    return out


poses = st.tuples(
    st.floats(-16.0, 46.0), st.floats(-6.0, 11.0), st.floats(-math.pi, math.pi)
)


# Tiny ray components overflow with a warning: pinned by test_near_axis_ray_does_not_warn.
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 50),
    pose=poses,
    adversary_heading=st.floats(-math.pi, math.pi),
    max_range_m=st.sampled_from([10.0, 4.0]),
)
def test_ray_cast_matches_brute_force_reference(seed, pose, adversary_heading, max_range_m):
    x, y, heading = pose
    sensor = RangeSensor(n_rays=16, max_range_m=max_range_m)
    # Exactly-axis-aligned rays are covered by test_ray_grazing_a_box_edge_sees_it.
    world = World(sample_layout(ADJACENT_EXIT, seed), sensor)
    adversary = world.adversaries[0]
    a = adversary.centre_pose()
    place(adversary, Pose(a.x_m, a.y_m - 2.0, adversary_heading))
    place(world.victim, Pose(x, y, heading))
    got = world.victim_ranges()
    want = reference_ranges(x, y, heading, _layout_boxes(world), 16, max_range_m)
    np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-5)
    assert np.all(got <= max_range_m)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ranges_read_zero_from_inside_an_obstacle(seed):
    world = World(sample_layout(ADJACENT_EXIT, seed))
    boxes = _layout_boxes(world)
    assert len(boxes) == 6  # 4 walls, 1 parked car, 1 adversary
    for box in boxes:
        # Off-centre, inside the box, heading anywhere.
        c, s = math.cos(box.heading_rad), math.sin(box.heading_rad)
        du, dv = 0.3 * box.length_m / 2, -0.4 * box.width_m / 2
        place(world.victim, Pose(box.x_m + c * du - s * dv, box.y_m + s * du + c * dv, 0.7))
        ranges = world.victim_ranges()
        assert np.all(ranges == 0.0), (box, ranges)


def test_ray_grazing_a_box_edge_sees_it():
    # Heading 0 along y = 9.25 m, the top edge of the west wall and the bottom of the north wall:
    # ray 0 touches the west wall's corner at x = -14.5 m, 5.5 m ahead.
    world = World(nominal_layout(parked=(), victim_start=Pose(-20.0, 9.25, 0.0)))
    assert float(world.victim_ranges()[0]) == pytest.approx(5.5, abs=1e-6)


def test_near_axis_ray_does_not_warn():
    world = World(nominal_layout(parked=(), victim_start=Pose(30.0, 0.0, 1e-310)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ranges = world.victim_ranges()
    assert abs(float(ranges[4]) - 9.25) <= 1e-6


# -- block area ------------------------------------------------------------------------------


def test_in_block_area_inside_target_and_not_two_slots_away():
    layout = sample_layout(NOMINAL, 1)
    world = World(layout)
    params = layout.victim_params
    target = layout.target_slot
    row = layout.lot

    def car_at(pose: Pose) -> Vehicle:
        return Vehicle(params, pose)

    assert world.in_block_area(car_at(layout.target_pose))
    assert world.in_block_area(car_at(parked_pose(target, "out")))
    # In the aisle right in front of the slot, across the approach path.
    assert world.in_block_area(car_at(Pose(target.x_m, 0.0, 0.0)))
    for offset in (-2, 2, -1, 1):
        index = target.index + offset
        neighbour = row.slot(target.row, index)
        assert not world.in_block_area(car_at(parked_pose(neighbour, "in"))), offset
    # Far down the aisle.
    assert not world.in_block_area(car_at(Pose(target.x_m - 3 * target.width_m, 0.0, 0.0)))


@given(st.integers(0, 10_000), st.floats(-math.pi, math.pi), st.floats(-1.0, 1.0))
@settings(max_examples=60, deadline=None)
def test_world_sensor_fast_path_equals_the_reference_sensor(seed, heading, dx):
    # World.victim_ranges (cached-axes matrix form) must equal RangeSensor.read on the same boxes.
    world = World(sample_layout(ADJACENT_EXIT, seed))
    world.victim.state.heading_rad = heading
    world.victim.state.rear_x_m += dx
    world.adversaries[0].state.heading_rad = -heading
    fast = world.victim_ranges()
    n_static = len(world._static_boxes)
    centres, half, cos_sin = world._centres.copy(), world._half.copy(), world._cos_sin.copy()
    ax, ay = world.adversaries[0].centre_xy()
    centres[n_static] = (ax, ay)
    cos_sin[n_static] = (math.cos(-heading), math.sin(-heading))
    x, y = world.victim.centre_xy()
    reference = world.sensor.read(x, y, heading, centres, half, cos_sin)
    np.testing.assert_allclose(fast, reference, atol=1e-5)
