"""Ar_tgt's configurable area and rule, and the victim's start side."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from advtest.scenario import ScenarioError, fix_layout_spec, load_scenario_text, sample_layout
from advtest.scenario.layout import Pose
from advtest.sim.vehicle import Vehicle
from advtest.sim.world import World

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "scenarios" / "adjacent_exit.yaml").read_text())


def spec_with(**sections):
    data = {k: v for k, v in BASE.items() if k != "expect"}
    data.update(sections)
    return load_scenario_text(yaml.safe_dump(data), "test.yaml")


@pytest.mark.parametrize("area, rule, in_aisle, overlapping_edge", [
    ("slot_and_aisle", "centre", True, False),
    ("slot_and_aisle", "footprint", True, True),
    ("slot", "centre", False, False),
    ("slot", "footprint", False, True),
])
def test_blocking_area_and_rule(area, rule, in_aisle, overlapping_edge):
    spec = spec_with(blocking={"area": area, "rule": rule})
    layout = sample_layout(spec, 0)
    world = World(layout)
    slot = layout.target_slot
    car = Vehicle(layout.adversary_params, Pose(slot.x_m, 0.0, 0.0))  # in the aisle in front
    assert world.in_block_area(car) is in_aisle
    # Half a car width over the slot's side line, centre outside the slot.
    edge = Vehicle(layout.adversary_params, Pose(slot.x_m + slot.width_m / 2 + 0.5, slot.y_m,
                                                 math.pi / 2))
    assert world.in_block_area(edge) is overlapping_edge


def test_default_blocking_is_the_centre_in_slot_and_aisle():
    layout = sample_layout(spec_with(), 0)
    assert layout.block_rule == "centre"
    assert layout.block_area.length_m == pytest.approx(layout.lot.slot_depth_m
                                                       + layout.lot.aisle_width_m)


def test_east_start_drives_west_and_round_trips():
    spec = spec_with(victim={"side": "east", "distance": {"uniform": [10, 16]},
                             "lateral": 0.0, "heading": {"uniform": [-10, 10]}})
    for seed in range(5):
        layout = sample_layout(spec, seed)
        assert layout.victim_start.x_m > layout.target_slot.x_m + 9.9
        assert math.cos(layout.victim_start.heading_rad) < -0.98  # facing -x
        fixed = fix_layout_spec(spec, layout)
        again = sample_layout(fixed, seed)
        assert again.victim_start.x_m == pytest.approx(layout.victim_start.x_m)
        assert again.victim_start.heading_rad == pytest.approx(layout.victim_start.heading_rad)


def test_a_negative_distance_is_rejected_with_the_east_spelling():
    with pytest.raises(ScenarioError, match="victim.side: east"):
        spec_with(victim={"distance": {"uniform": [-16, -10]}})


def test_records_of_older_layouts_keep_their_footprint_rule():
    layout = sample_layout(spec_with(), 0)
    data = layout.to_dict()
    del data["block_rule"]
    from advtest.scenario.layout import Layout

    assert Layout.from_dict(data).block_rule == "footprint"
    assert dataclasses.replace(layout).block_rule == "centre"


def test_sensitivity_table_averages_every_definition(tmp_path):
    from advtest.records import EpisodeRecord
    from advtest.report.sensitivity import sensitivity_markdown, sensitivity_rows

    def record(i, counts, own):
        return EpisodeRecord(episode=i, seed=i, scenario="s", scenario_sha256="", scenario_path="s",
                             run_seed=0, victim="v", adversary="a", alignment="front",
                             termination="success", success=True, steps=10, duration_s=1.0,
                             alignment_error_deg=1.0, position_error_m=0.1, reverse_changes=0,
                             block_time_steps=own, block_time_by_rule=counts)

    folder = tmp_path / "zero-sum"
    folder.mkdir()
    lines = [record(0, {"slot/centre": 2, "slot/footprint": 4}, 2),
             record(1, {"slot/centre": 0, "slot/footprint": 2}, 0)]
    (folder / "episodes.jsonl").write_text("".join(r.to_json() + "\n" for r in lines))
    [(name, n, means, own)] = sensitivity_rows(tmp_path)
    assert (name, n, own) == ("zero-sum", 2, 1.0)
    assert means == {"slot/centre": 1.0, "slot/footprint": 3.0}
    assert "| zero-sum | 2 | 1.00 | 3.00 | 1.00 |" in sensitivity_markdown(tmp_path)
