"""Property tests of advtest.strategies: drawn specs and layouts are valid and simulate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, find, given, settings
from hypothesis.errors import InvalidArgument

from advtest.envs.core import Match
from advtest.scenario import dump_scenario, load_scenario_text, sample_layout
from advtest.scenario.layout import Box, Layout
from advtest.strategies import layouts, parking_scenarios

FAST = settings(max_examples=40, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow])


def _footprints(layout: Layout) -> list[tuple[str, Box]]:
    v, a = layout.victim_params, layout.adversary_params
    boxes = [("victim", Box(layout.victim_start.x_m, layout.victim_start.y_m, v.length_m,
                            v.width_m, layout.victim_start.heading_rad))]
    boxes += [(f"parked{i}", Box(p.x_m, p.y_m, v.length_m, v.width_m, p.heading_rad))
              for i, p in enumerate(layout.parked)]
    boxes += [(f"adversary{i}", Box(s.pose.x_m, s.pose.y_m, a.length_m, a.width_m,
                                    s.pose.heading_rad))
              for i, s in enumerate(layout.adversaries)]
    return boxes


def _overlap(a: Box, b: Box) -> bool:
    """Separating-axis test of two oriented rectangles (touching is not overlapping)."""
    ca, cb = a.corners(), b.corners()
    for box in (a, b):
        for angle in (box.heading_rad, box.heading_rad + math.pi / 2):
            ax = (math.cos(angle), math.sin(angle))
            pa = [x * ax[0] + y * ax[1] for x, y in ca]
            pb = [x * ax[0] + y * ax[1] for x, y in cb]
            if max(pa) <= min(pb) + 1e-9 or max(pb) <= min(pa) + 1e-9:
                return False
    return True


@FAST
@given(parking_scenarios(max_vehicles=3, adversaries=None))
def test_drawn_specs_round_trip_through_yaml(spec):
    text = dump_scenario(spec)
    again = load_scenario_text(text, "drawn.yaml")
    assert again == spec
    assert dump_scenario(again) == text


@FAST
@given(layouts(max_vehicles=3, adversaries=1))
def test_layouts_have_no_overlapping_vehicles(layout):
    boxes = _footprints(layout)
    assert len(boxes) == 1 + len(layout.parked) + len(layout.adversaries)
    for i, (name_a, a) in enumerate(boxes):
        for name_b, b in boxes[i + 1:]:
            assert not _overlap(a, b), f"{name_a} overlaps {name_b}"
    xmin, ymin, xmax, ymax = layout.lot.bounds_m
    for name, box in boxes:
        for x, y in box.corners():
            assert xmin - 1e-6 <= x <= xmax + 1e-6 and ymin - 1e-6 <= y <= ymax + 1e-6, name


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(layouts(adversaries=1))
def test_layouts_build_a_match_that_steps_without_nan(layout):
    match = Match(layout)
    for _ in range(5):
        if match.done:
            break
        outcome = match.step(np.array([0.5, 0.0, 0.0, 0.0]), [np.array([0.3, 0.0, 0.2, 1.0])])
        assert math.isfinite(outcome.victim_reward)
        assert np.all(np.isfinite(match.victim_observation()))
        assert np.all(np.isfinite(match.adversary_observation(0)))


@FAST
@given(parking_scenarios())
def test_sampling_a_drawn_spec_is_deterministic(spec):
    assert sample_layout(spec, 7) == sample_layout(spec, 7)


def test_bounds_are_respected():
    spec = find(parking_scenarios(min_vehicles=2, max_vehicles=2, adversaries=2, two_rows=True,
                                  min_slots=6, max_slots=8),
                lambda s: True, settings=settings(database=None, derandomize=True))
    assert len(spec.lot.rows) == 2
    assert len(spec.adversaries) == 2
    assert spec.environment_vehicles.effective_count() == 2
    assert all(6 <= row.slots <= 8 for row in spec.lot.rows)


def test_failures_shrink_to_a_simple_lot():
    # The simplest spec with a parked car: one row of two slots, everything fixed.
    spec = find(parking_scenarios(),
                lambda s: s.environment_vehicles.effective_count() >= 1,
                settings=settings(database=None, derandomize=True, max_examples=200))
    assert len(spec.lot.rows) == 1 and spec.lot.rows[0].slots == 2
    assert spec.adversaries == ()
    assert spec.target.index == 0 and spec.target.alignment == "front"
    assert isinstance(spec.victim.distance, float) and isinstance(spec.lot.slot_width, float)


@pytest.mark.parametrize("kwargs", [
    {"min_vehicles": 3, "max_vehicles": 1},
    {"min_vehicles": -1},
    {"max_vehicles": -2},
    {"min_slots": 0},
    {"min_slots": 9, "max_slots": 4},
    {"max_slots": 1000},
    {"adversaries": -1},
    {"adversaries": 9},
    {"two_rows": "yes"},
    {"min_vehicles": 1.5},
    {"min_vehicles": 4, "max_vehicles": 4, "max_slots": 4},
])
@pytest.mark.parametrize("strategy", [parking_scenarios, layouts])
def test_bad_arguments_raise_invalid_argument(strategy, kwargs):
    with pytest.raises(InvalidArgument):
        strategy(**kwargs)
