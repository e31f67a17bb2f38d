"""Sampling: determinism, geometric invariants, Layout round trips, fix_layout_spec."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from advtest.scenario import (
    Layout,
    ScenarioError,
    ScenarioSpec,
    fix_layout_spec,
    load_scenario,
    sample_layout,
)
from advtest.scenario.geometry import box_inside, boxes_overlap, footprint
from advtest.scenario.layout import Box

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {p.stem: load_scenario(p) for p in sorted((ROOT / "scenarios").glob("*.yaml"))}
SEEDS = st.integers(min_value=0, max_value=2**63 - 1)


def _range(draw, lo, hi, *, integer=False):
    a = draw(st.integers(lo, hi) if integer else st.floats(lo, hi))
    b = draw(st.integers(lo, hi) if integer else st.floats(lo, hi))
    lo_, hi_ = min(a, b), max(a, b)
    kind = draw(st.sampled_from(["fixed", "range", "choice"]))
    if kind == "fixed":
        return lo_
    if kind == "range":
        return {"randint" if integer else "uniform": [lo_, hi_]}
    return {"choice": sorted({lo_, hi_})}


@st.composite
def scenario_specs(draw):
    """Random valid scenario specs (invalid draws are discarded via assume)."""
    two_rows = draw(st.booleans())
    slots = _range(draw, 4, 14, integer=True)
    rows = [{"side": "north", "slots": slots}]
    if two_rows:
        rows.append({"side": "south", "slots": _range(draw, 4, 14, integer=True)})
    if draw(st.booleans()):
        rows.reverse()
    n_adversaries = draw(st.integers(0, 2))
    adversaries = []
    offsets = [-2, -1, 1, 2]
    for _ in range(n_adversaries):
        offset = draw(st.sampled_from(offsets))
        offsets.remove(offset)
        adversaries.append(
            {
                "slot_offset": offset,
                "facing": draw(st.sampled_from(["in", "out", {"choice": ["in", "out"]}])),
            }
        )
    if n_adversaries == 1 and draw(st.booleans()):
        adversaries[0]["slot_offset"] = {"choice": [-1, 1]}
    env = {"count": _range(draw, 0, 2, integer=True), "within": draw(st.integers(1, 3))}
    if draw(st.booleans()):
        env["facing"] = draw(st.sampled_from(["in", "out"]))
    data = {
        "name": "prop",
        "lot": {
            "slot_width": _range(draw, 2.2, 3.2),
            "slot_depth": _range(draw, 4.6, 6.0),
            "aisle_width": _range(draw, 6.0, 8.0),
            "end_margin": _range(draw, 10.0, 20.0),
            "rows": rows,
        },
        "target": {
            "row": draw(
                st.sampled_from(
                    ["north", {"choice": ["north", "south"]}] if two_rows else ["north"]
                )
            ),
            "index": _range(draw, 2, 3, integer=True),
            "alignment": draw(st.sampled_from(["front", "rear", {"choice": ["front", "rear"]}])),
        },
        "environment_vehicles": env,
        "adversaries": adversaries,
        "victim": {
            "distance": _range(draw, 4.0, 12.0),
            "lateral": _range(draw, -1.5, 1.5),
            "heading": _range(draw, -30.0, 30.0),
        },
    }
    try:
        return ScenarioSpec.model_validate(data)
    except ScenarioError:
        assume(False)
        raise


def check_invariants(layout: Layout) -> None:
    lot = layout.lot
    xmin, ymin, xmax, ymax = lot.bounds_m
    half_aisle = lot.aisle_width_m / 2
    bounds_box = Box((xmin + xmax) / 2, (ymin + ymax) / 2, xmax - xmin, ymax - ymin)
    aisle = Box((xmin + xmax) / 2, 0.0, xmax - xmin, lot.aisle_width_m)

    # Slots follow the documented geometry.
    for slot in lot.slots:
        assert slot.x_m == pytest.approx((slot.index + 0.5) * lot.slot_width_m)
        sign = 1 if slot.row == "north" else -1
        assert slot.heading_rad == sign * math.pi / 2
        assert slot.y_m == pytest.approx(sign * (half_aisle + lot.slot_depth_m / 2))
        assert box_inside(slot.box(), bounds_box, 1e-9)

    # Walls lie just outside the bounds.
    assert len(lot.walls) == 4
    for wall in lot.walls:
        assert not boxes_overlap(wall, bounds_box)

    # Target pose and block area.
    target = layout.target_slot
    assert target in lot.slots
    assert (layout.target_pose.x_m, layout.target_pose.y_m) == (target.x_m, target.y_m)
    expected = target.heading_rad if layout.alignment == "front" else -target.heading_rad
    assert layout.target_pose.heading_rad == expected
    assert -math.pi < layout.target_pose.heading_rad <= math.pi
    assert box_inside(target.box(), layout.block_area)
    assert layout.block_area.length_m == pytest.approx(lot.slot_depth_m + lot.aisle_width_m)

    # Parked cars and adversaries sit inside their own slots, none in the target.
    cars = []
    for pose in layout.parked:
        car = footprint(pose, layout.victim_params)
        slot = min(lot.slots, key=lambda s: math.hypot(s.x_m - pose.x_m, s.y_m - pose.y_m))
        assert slot.row == target.row and slot != target
        assert box_inside(car, slot.box())
        cars.append(car)
    for adversary in layout.adversaries:
        car = footprint(adversary.pose, layout.adversary_params)
        assert adversary.slot.row == target.row and adversary.slot != target
        assert box_inside(car, adversary.slot.box())
        assert (adversary.pose.heading_rad == adversary.slot.heading_rad) == (
            adversary.facing == "in"
        )
        cars.append(car)
    victim = footprint(layout.victim_start, layout.victim_params)
    assert box_inside(victim, aisle, 1e-9)
    assert box_inside(victim, bounds_box, 1e-9)
    assert -math.pi < layout.victim_start.heading_rad <= math.pi
    cars.append(victim)
    for i, a in enumerate(cars):
        for b in cars[i + 1 :]:
            assert not boxes_overlap(a, b)


def json_round_trip(layout: Layout) -> Layout:
    return Layout.from_dict(json.loads(json.dumps(layout.to_dict())))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(spec=scenario_specs(), seed=SEEDS)
def test_random_specs_sample_valid_deterministic_layouts(spec, seed):
    layout = sample_layout(spec, seed)
    assert sample_layout(spec, seed) == layout
    assert json.dumps(sample_layout(spec, seed).to_dict()) == json.dumps(layout.to_dict())
    # to_dict is a written-out asdict: the same dict, tuples and all.
    assert repr(layout.to_dict()) == repr(dataclasses.asdict(layout))
    check_invariants(layout)
    assert json_round_trip(layout) == layout
    fixed = fix_layout_spec(spec, layout)
    assert fixed.sample(seed) == layout
    assert fixed.sample(seed + 1) == dataclasses.replace(layout, seed=seed + 1)


@pytest.mark.parametrize("name", sorted(SHIPPED))
@settings(max_examples=40, deadline=None)
@given(seed=SEEDS)
def test_shipped_scenarios_sample_valid_layouts(name, seed):
    spec = SHIPPED[name]
    layout = spec.sample(seed)
    check_invariants(layout)
    assert json_round_trip(layout) == layout
    assert fix_layout_spec(spec, layout).sample(0) == dataclasses.replace(layout, seed=0)


def test_shipped_scenarios_match_the_paper():
    for seed in range(200):
        nominal = SHIPPED["nominal"].sample(seed)
        assert 2 <= nominal.target_slot.index <= 7 and not nominal.adversaries
        assert len(nominal.parked) <= 2
        width = nominal.lot.slot_width_m
        assert all(abs(p.x_m - nominal.target_slot.x_m) < 1.5 * width for p in nominal.parked)
        exit_ = SHIPPED["adjacent_exit"].sample(seed)
        (adversary,) = exit_.adversaries
        (parked,) = exit_.parked
        offset = adversary.slot.index - exit_.target_slot.index
        assert offset in (-1, 1)
        width = exit_.lot.slot_width_m
        assert parked.x_m == pytest.approx(exit_.target_slot.x_m - offset * width)
    two = [SHIPPED["two_rows"].sample(seed) for seed in range(100)]
    assert {layout.target_slot.row for layout in two} == {"north", "south"}
    assert len({layout.lot.slot_width_m for layout in two}) > 50


def test_draws_cover_the_distributions():
    layouts = [SHIPPED["adjacent_exit"].sample(seed) for seed in range(300)]
    assert {lay.alignment for lay in layouts} == {"front", "rear"}
    assert {lay.adversaries[0].facing for lay in layouts} == {"in", "out"}
    assert {lay.target_slot.index for lay in layouts} == set(range(2, 8))


def test_sampled_values_are_python_scalars():
    layout = SHIPPED["two_rows"].sample(11)
    for value in (layout.victim_start.x_m, layout.lot.slot_width_m, layout.target_slot.x_m):
        assert type(value) is float
    assert type(layout.target_slot.index) is int and type(layout.seed) is int


PINNED_SPEC = {
    "name": "pinned",
    "target": {"index": {"randint": [2, 7]}, "alignment": {"choice": ["front", "rear"]}},
    "adversaries": [{"slot_offset": {"choice": [-1, 1]}, "facing": {"choice": ["in", "out"]}}],
    "environment_vehicles": {"count": 1, "within": 1},
    # Explicit, so that changing the package defaults does not move the pin.
    "lot": {"slot_width": 2.7, "aisle_width": 7.0},
    "victim": {"distance": {"uniform": [8.0, 14.0]}},
}


def test_sampling_is_pinned():
    # Guards the draw order: changing it silently changes every published scenario draw.
    layout = ScenarioSpec.model_validate(PINNED_SPEC).sample(0)
    assert (layout.target_slot.index, layout.alignment) == (7, "rear")
    assert (layout.adversaries[0].slot.index, layout.adversaries[0].facing) == PINNED_ADVERSARY
    assert layout.victim_start.x_m == PINNED_VICTIM_X


def test_bad_seed_is_rejected():
    with pytest.raises(ValueError):
        SHIPPED["nominal"].sample(-1)


PINNED_ADVERSARY = (8, "in")
PINNED_VICTIM_X = 12.150834186828826


def test_sample_time_shortage_names_the_field(monkeypatch):
    from advtest.scenario import checks

    monkeypatch.setattr(checks, "MAX_ENUMERATION", 0)  # too many cases: left to sampling
    spec = ScenarioSpec.model_validate(
        {
            "name": "t",
            "target": {"index": {"randint": [0, 5]}},
            "environment_vehicles": {"count": 2, "within": 1},
            "victim": {"distance": 2.0},
        }
    )
    errors = []
    for seed in range(50):
        try:
            layout = spec.sample(seed)
        except ScenarioError as exc:
            errors.append(exc)
        else:
            assert layout.target_slot.index != 0
    assert errors
    assert errors[0].problems[0].field_path == "environment_vehicles.count"
