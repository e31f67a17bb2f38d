"""The planning teacher: collision model, path geometry, search, tracking and the family gate."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from advtest.agents.planner import (
    HybridAStar,
    Obstacles,
    PlannerConfig,
    PlannerTeacher,
    PlanningError,
    _sample_pieces,
    arc_samples,
)
from advtest.envs.core import Match
from advtest.envs.scenarios import layout_factory
from advtest.harness.seeding import episode_seed
from advtest.scenario.layout import Box, Pose, VehicleParams
from advtest.sim.vehicle import Vehicle
from advtest.spaces import to_controls

FAMILY = sorted((Path(__file__).resolve().parents[1] / "scenarios" / "family").glob("*.yaml"))
CAR = VehicleParams()
D = CAR.rear_axle_to_centre_m  # rear axle to centre: 1.35 m


def _one(box: Box) -> Obstacles:
    return Obstacles([box], CAR)


# -- collision model ------------------------------------------------------------------------
def test_collides_at_the_exact_footprint_edges() -> None:
    # Car at the origin heading +x: footprint x in [-0.9, 3.6], y in [-0.9, 0.9].
    for gap, hit in ((0.01, False), (-0.01, True)):
        ahead = _one(Box(3.6 + gap + 0.5, 0.0, 1.0, 1.0))
        beside = _one(Box(1.35, 0.9 + gap + 0.5, 1.0, 1.0))
        behind = _one(Box(-0.9 - gap - 0.5, 0.0, 1.0, 1.0))
        for obstacles in (ahead, beside, behind):
            assert bool(obstacles.collides(0.0, 0.0, 0.0)) is hit


def test_margin_grows_the_footprint() -> None:
    obstacles = _one(Box(1.35, 0.9 + 0.1 + 0.5, 1.0, 1.0))  # 10 cm beside the car
    assert not obstacles.collides(0.0, 0.0, 0.0, margin_m=0.09)
    assert obstacles.collides(0.0, 0.0, 0.0, margin_m=0.11)


def test_rotated_boxes_use_the_separating_axes_not_bounding_boxes() -> None:
    # A box turned 45 deg near the car's front-left corner: the axis-aligned bounding boxes
    # overlap, the rectangles do not (separated along the box's own diagonal axis).
    # Its edge facing the corner is ``half`` from its centre along the diagonal; its
    # axis-aligned bounding box reaches ``half * sqrt(2)``.
    corner = np.array([3.6, 0.9])
    half = 0.5
    far = (half + 0.05) / math.sqrt(2.0)
    box = Box(corner[0] + far, corner[1] + far, 2 * half, 2 * half, math.pi / 4)
    assert corner[0] + far - half * math.sqrt(2.0) < 3.6  # the bounding boxes do overlap
    assert not _one(box).collides(0.0, 0.0, 0.0)
    near = (half - 0.05) / math.sqrt(2.0)
    closer = Box(corner[0] + near, corner[1] + near, 2 * half, 2 * half, math.pi / 4)
    assert _one(closer).collides(0.0, 0.0, 0.0)


def test_heading_turns_the_footprint_about_the_rear_axle() -> None:
    obstacles = _one(Box(0.0, 2.5, 1.0, 1.0))  # 2.5 m north of the rear axle
    assert not obstacles.collides(0.0, 0.0, 0.0)
    assert obstacles.collides(0.0, 0.0, math.pi / 2)  # nose now points at it
    assert not obstacles.collides(0.0, 0.0, -math.pi / 2)  # rear overhang 0.9 m only


def test_collides_broadcasts_over_pose_arrays() -> None:
    obstacles = _one(Box(10.0, 0.0, 1.0, 1.0))
    xs = np.linspace(0.0, 12.0, 25).reshape(5, 5)
    hits = obstacles.collides(xs, 0.0, 0.0)
    assert hits.shape == (5, 5)
    expected = (xs + 3.6 > 9.5) & (xs - 0.9 < 10.5)
    assert np.array_equal(hits, expected)


def test_obstacles_need_a_box() -> None:
    with pytest.raises(ValueError, match="at least one box"):
        Obstacles([], CAR)


def test_layout_obstacles_are_walls_parked_cars_and_adversaries() -> None:
    factory, _ = layout_factory("adjacent_exit")
    layout = factory(3)
    obstacles = Obstacles.from_layout(layout)
    assert len(obstacles.boxes) == len(layout.lot.walls) + len(layout.parked) + 1
    start = layout.victim_start
    rear = (start.x_m - D * math.cos(start.heading_rad),
            start.y_m - D * math.sin(start.heading_rad))
    assert not obstacles.collides(rear[0], rear[1], start.heading_rad)
    p = layout.parked[0]
    assert obstacles.collides(p.x_m - D * math.cos(p.heading_rad),
                              p.y_m - D * math.sin(p.heading_rad), p.heading_rad)


# -- path geometry --------------------------------------------------------------------------
def test_arcs_match_the_bicycle_model() -> None:
    steer = 0.8
    kappa = math.tan(steer * CAR.max_steer_rad) / CAR.wheelbase_m
    for reverse in (False, True):
        car = Vehicle(CAR, Pose(D, 0.0, 0.0))
        car.state.steer_rad = steer * CAR.max_steer_rad
        car.state.speed_m_s = -1.0 if reverse else 1.0
        travelled = 0.0
        for _ in range(40):
            s0 = (car.state.rear_x_m, car.state.rear_y_m)
            car.step(0.3, 0.0, steer, reverse, 0.05)
            travelled += math.hypot(car.state.rear_x_m - s0[0], car.state.rear_y_m - s0[1])
        x, y, h = arc_samples(0.0, 0.0, 0.0, -1 if reverse else 1, kappa, np.array([travelled]))
        assert math.hypot(x[0] - car.state.rear_x_m, y[0] - car.state.rear_y_m) < 0.01
        assert abs(h[0] - car.state.heading_rad) < 0.01


def test_reeds_shepp_pieces_reach_the_goal() -> None:
    planner = HybridAStar(_one(Box(100.0, 100.0, 1.0, 1.0)), (-50.0, -50.0, 50.0, 50.0))
    start = (0.0, 0.0, 0.3)
    for goal in ((6.0, 4.0, math.pi / 2), (-3.0, 2.0, -2.5), (1.0, -5.0, math.pi)):
        for pieces in planner._rs_candidates(start, goal):
            legs = _sample_pieces(start, pieces, 0.1)
            end = legs[-1]
            assert math.hypot(end.x[-1] - goal[0], end.y[-1] - goal[1]) < 0.02
            assert abs(math.remainder(end.heading[-1] - goal[2], 2 * math.pi)) < 0.01
            directions = [leg.direction for leg in legs]
            assert all(a != b for a, b in zip(directions, directions[1:], strict=False))


# -- search ---------------------------------------------------------------------------------
def _rear(pose: Pose) -> tuple[float, float, float]:
    return (pose.x_m - D * math.cos(pose.heading_rad), pose.y_m - D * math.sin(pose.heading_rad),
            pose.heading_rad)


@pytest.mark.parametrize("member", ["narrow_aisle", "narrow_slots", "east_start"])
def test_plans_are_collision_free_and_end_at_the_target(member: str) -> None:
    factory, _ = layout_factory(str(FAMILY[0].parent / f"{member}.yaml"))
    for seed in range(3):
        layout = factory(episode_seed(5, seed))
        obstacles = Obstacles.from_layout(layout)
        planner = HybridAStar(obstacles, layout.lot.bounds_m)
        goal = _rear(layout.target_pose)
        gear = 1 if layout.alignment == "front" else -1
        plan = planner.plan(_rear(layout.victim_start), goal, 0, gear)
        xs = np.concatenate([leg.x for leg in plan.legs])
        ys = np.concatenate([leg.y for leg in plan.legs])
        hs = np.concatenate([leg.heading for leg in plan.legs])
        assert not obstacles.collides(xs[1:], ys[1:], hs[1:], plan.margin_m - 1e-6).any()
        assert math.hypot(xs[-1] - goal[0], ys[-1] - goal[1]) < 0.05
        assert abs(math.remainder(hs[-1] - goal[2], 2 * math.pi)) < 0.02
        assert plan.legs[-1].direction == gear  # enters the slot in the alignment's gear


def test_an_occupied_target_cannot_be_planned() -> None:
    factory, _ = layout_factory(str(FAMILY[0].parent / "north_standard.yaml"))
    layout = factory(1)
    t = layout.target_pose
    blocker = Box(t.x_m, t.y_m, CAR.length_m, CAR.width_m, t.heading_rad)
    obstacles = Obstacles([*Obstacles.from_layout(layout).boxes, blocker], CAR)
    cfg = PlannerConfig(margins_m=(0.1,), max_expansions=400)
    planner = HybridAStar(obstacles, layout.lot.bounds_m, cfg)
    with pytest.raises(PlanningError, match="no collision-free path"):
        planner.plan(_rear(layout.victim_start), _rear(t), 0, 1)


# -- the teacher ----------------------------------------------------------------------------
def _drive(match: Match, teacher: PlannerTeacher, adversary_action: object = None) -> None:
    while not match.done:
        action = teacher.act_match(match, match.victim_observation())
        match.step(action, [adversary_action] * len(match.world.adversaries))


def test_teacher_actions_stay_in_the_box_and_within_the_limits() -> None:
    factory, _ = layout_factory(str(FAMILY[0].parent / "narrow_aisle.yaml"))
    match = Match(factory(episode_seed(2, 0)))
    teacher = PlannerTeacher()
    while not match.done:
        action = teacher.act_match(match, match.victim_observation())
        assert action.shape == (4,) and np.all(np.abs(action) <= 1.0)
        match.step(action, [])
    assert match.termination == "success"
    assert teacher.plans >= 1 and teacher.failures == 0


def test_teacher_yields_to_an_adversary_pulling_out() -> None:
    factory, _ = layout_factory("adjacent_exit")
    layout = next(lay for lay in (factory(s) for s in range(50))
                  if lay.adversaries[0].facing == "in")
    match = Match(layout)
    teacher = PlannerTeacher()
    pull_out = np.array([0.2, -1.0, 0.0, 1.0], dtype=np.float32)  # reverse out at 60% throttle
    threats = 0
    started = False
    for _ in range(300):
        if match.done:
            break
        threat = teacher.cautious.threat(match)
        action = teacher.act_match(match, match.victim_observation())
        if threat:
            threats += 1
            throttle, brake, _, _ = to_controls(action)
            assert throttle == 0.0 and brake == 1.0
        ax, ay = match.world.adversaries[0].centre_xy()
        vx, vy = match.world.victim.centre_xy()
        started = started or math.hypot(ax - vx, ay - vy) < 8.0
        match.step(action, [pull_out if started and ay > 4.0 else None])
    assert threats > 0  # the rule did fire in this episode


@pytest.mark.parametrize("path", FAMILY, ids=lambda p: p.stem)
def test_teacher_parks_in_every_family_member(path: Path) -> None:
    """Loose fixed-seed gate: >= 18 of 20 parked, at most one victim collision."""
    factory, _ = layout_factory(str(path))
    outcomes = []
    for i in range(20):
        match = Match(factory(episode_seed(11, i)))
        _drive(match, PlannerTeacher())
        outcomes.append(match.termination)
    assert outcomes.count("success") >= 18, outcomes
    assert outcomes.count("victim_collision") <= 1, outcomes
