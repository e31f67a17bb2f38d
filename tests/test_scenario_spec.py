"""Spec models, distributions and semantic checks."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from advtest.scenario.distributions import Choice, RandInt, Uniform, bounds, support
from advtest.scenario.errors import ScenarioError
from advtest.scenario.geometry import max_abs_trig_extent
from advtest.scenario.spec import ScenarioSpec

BASE = {"name": "t", "target": {"index": 4}}


def make(**overrides):
    data = {**BASE, **overrides}
    return ScenarioSpec.model_validate(data)


def paths_of(exc: ScenarioError) -> list[str]:
    return [p.field_path for p in exc.problems]


def test_defaults_match_the_shipped_lot():
    spec = make()
    assert spec.lot.slot_width == 3.0 and spec.lot.slot_depth == 5.5
    assert spec.lot.aisle_width == 7.5 and spec.lot.end_margin == 14.0
    assert spec.lot.wall_thickness == 0.5
    assert spec.victim.distance == Uniform(uniform=(10.0, 16.0))
    assert spec.episode.timeout == 120.0 and spec.episode.control_hz == 10.0
    assert spec.episode.physics_substeps == 2
    assert spec.success.position == 0.5 and spec.success.heading == 10.0
    assert spec.vehicle.max_steer == 35.0
    assert spec.adversary_vehicle_spec == spec.vehicle
    params = spec.vehicle.to_params()
    assert params.max_steer_rad == pytest.approx(math.radians(35))
    assert params.max_steer_rate_rad_s == pytest.approx(math.radians(60))


def test_distribution_syntax():
    spec = make(
        target={"index": {"randint": [2, 7]}, "alignment": {"choice": ["front", "rear"]}},
        victim={"distance": {"uniform": [8, 9]}, "heading": 3},
    )
    assert spec.target.index == RandInt(randint=(2, 7))
    assert spec.target.alignment == Choice(choice=("front", "rear"))
    assert spec.victim.distance == Uniform(uniform=(8.0, 9.0))
    assert spec.victim.heading == 3.0 and isinstance(spec.victim.heading, float)
    assert support(RandInt(randint=(2, 4))) == (2, 3, 4)
    assert bounds(Choice(choice=(3, -1, 2))) == (-1, 3)


def test_models_are_frozen_and_strict():
    spec = make()
    with pytest.raises(ValidationError, match="frozen"):
        spec.name = "other"  # type: ignore[misc]
    with pytest.raises(ValidationError, match="Extra inputs"):
        make(bogus=1)


@pytest.mark.parametrize(
    ("overrides", "path", "fragment"),
    [
        ({"target": {"index": {"choice": []}}}, "target.index", "empty"),
        ({"target": {"index": {"randint": [5, 2]}}}, "target.index", "inverted"),
        ({"victim": {"distance": {"uniform": [9, 8]}}}, "victim.distance", "inverted"),
        ({"target": {"index": 2.5}}, "target.index", "integer"),
        ({"target": {"index": {"uniform": [1, 2]}}}, "target.index", "not allowed"),
        ({"target": {"index": 4, "alignment": "sideways"}}, "target.alignment", "front"),
        ({"victim": {"lateral": {"uniform": [0, float("nan")]}}}, "victim.lateral", "finite"),
        ({"episode": {"timeout": 0}}, "episode.timeout", "greater than 0"),
        ({"episode": {"control_hz": -1}}, "episode.control_hz", "greater than 0"),
        ({"lot": {"rows": []}}, "lot.rows", "one or two"),
        (
            {"lot": {"rows": [{"side": "north", "slots": 3}, {"side": "north", "slots": 3}]}},
            "lot.rows",
            "different sides",
        ),
        (
            {"environment_vehicles": {"within": 0}},
            "environment_vehicles.within",
            "greater than or equal to 1",
        ),
        ({"name": "a/b"}, "name", "pattern"),
    ],
)
def test_structural_errors(overrides, path, fragment):
    with pytest.raises(ValidationError) as info:
        make(**overrides)
    errors = info.value.errors()
    assert any(".".join(map(str, e["loc"])) == path and fragment in e["msg"] for e in errors), (
        errors
    )


@pytest.mark.parametrize(
    ("overrides", "path"),
    [
        ({"target": {"index": {"randint": [0, 10]}}}, "target.index"),
        ({"target": {"index": 4, "row": "south"}}, "target.row"),
        ({"adversaries": [{"slot_offset": 0}]}, "adversaries.0.slot_offset"),
        ({"adversaries": [{"slot_offset": {"randint": [-1, 1]}}]}, "adversaries.0.slot_offset"),
        (
            {"target": {"index": 9}, "adversaries": [{"slot_offset": 1}]},
            "adversaries.0.slot_offset",
        ),
        (
            {"adversaries": [{"slot_offset": {"choice": [-1, 1]}}, {"slot_offset": 1}]},
            "adversaries.1.slot_offset",
        ),
        (
            {"adversaries": [{"slot_offset": 1}], "environment_vehicles": {"slots": [1]}},
            "environment_vehicles.slots.0",
        ),
        ({"environment_vehicles": {"slots": [1, 1]}}, "environment_vehicles.slots.1"),
        ({"environment_vehicles": {"slots": [0]}}, "environment_vehicles.slots.0"),
        ({"environment_vehicles": {"slots": [1], "count": 2}}, "environment_vehicles.count"),
        ({"environment_vehicles": {"count": 3, "within": 1}}, "environment_vehicles.count"),
        (
            {
                "adversaries": [{"slot_offset": {"choice": [-1, 1]}}],
                "environment_vehicles": {"count": 2, "within": 1},
            },
            "environment_vehicles.count",
        ),
        ({"lot": {"slot_width": {"uniform": [1.9, 3.0]}}}, "lot.slot_width"),
        ({"lot": {"slot_depth": 4.0}}, "lot.slot_depth"),
        (
            {
                "adversaries": [{"slot_offset": 1}],
                "adversary_vehicle": {"length": 6.0, "wheelbase": 3.5},
            },
            "lot.slot_depth",
        ),
        ({"victim": {"lateral": {"uniform": [-2.7, 0]}}}, "victim.lateral"),
        ({"victim": {"distance": 30}}, "victim.distance"),
        ({"victim": {"distance": -30}}, "victim.distance"),
        ({"lot": {"aisle_width": {"uniform": [3.0, 7.0]}}}, "victim.lateral"),
        ({"vehicle": {"wheelbase": 4.0}}, "vehicle.wheelbase"),
        ({"episode": {"timeout": 0.01}}, "episode.timeout"),
        ({"victim": {"heading": 200}}, "victim.heading"),
    ],
)
def test_semantic_errors_name_the_field(overrides, path):
    with pytest.raises(ScenarioError) as info:
        make(**overrides)
    assert path in paths_of(info.value), str(info.value)


def test_semantic_checks_accept_the_tight_but_valid():
    # The adversary takes one side, the one env vehicle the other: exactly enough slots.
    make(
        target={"index": {"randint": [1, 8]}},
        adversaries=[{"slot_offset": {"choice": [-1, 1]}}],
        environment_vehicles={"count": 1, "within": 1},
    )
    make(lot={"slot_width": 2.0})  # car 1.8 m + 0.2 m margin


def test_heading_extent_is_exact():
    half_l, half_w = 2.25, 0.9
    for lo, hi in [(-0.2, 0.2), (0.0, math.pi / 2), (-math.pi, math.pi), (1.0, 1.1)]:
        dense = max(
            half_l * abs(math.sin(h)) + half_w * abs(math.cos(h))
            for h in [lo + (hi - lo) * k / 20000 for k in range(20001)]
        )
        exact = max_abs_trig_extent(half_l, half_w, lo, hi)
        assert exact >= dense - 1e-12
        assert exact == pytest.approx(dense, abs=1e-6)


def test_source_info_does_not_affect_equality():
    spec = make()
    tagged = spec.with_source(None, "abc")
    assert tagged.sha256 == "abc" and spec.sha256 is None
    assert tagged == spec
