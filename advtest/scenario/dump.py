"""Writing specs back to YAML, and freezing one sampled layout into a spec with no draws left."""

from __future__ import annotations

import math
from typing import Any

import yaml

from advtest.scenario.layout import Layout
from advtest.scenario.sampling import Draws, sample_with_draws
from advtest.scenario.spec import ScenarioSpec


def spec_to_data(spec: ScenarioSpec) -> dict[str, Any]:
    """The spec as plain YAML-ready data (unset optional keys left out)."""
    return spec.model_dump(mode="json", exclude_none=True)


def dump_scenario(spec: ScenarioSpec) -> str:
    """YAML text that ``load_scenario_text`` turns back into a spec equal to ``spec``."""
    return yaml.safe_dump(
        spec_to_data(spec), sort_keys=False, allow_unicode=True, default_flow_style=None
    )


def _draws_from_layout(spec: ScenarioSpec, layout: Layout) -> Draws:
    """Best-effort reconstruction of the draws from the layout's geometry alone."""
    lot = layout.lot
    target = layout.target_slot
    per_row: dict[str, int] = {row.side: 0 for row in spec.lot.rows}
    for slot in lot.slots:
        per_row[slot.row] = per_row.get(slot.row, 0) + 1
    row_slots = [s for s in lot.slots if s.row == target.row]
    environment = []
    for pose in layout.parked:
        slot = min(row_slots, key=lambda s: abs(s.x_m - pose.x_m) + abs(s.y_m - pose.y_m))
        facing = "in" if math.cos(pose.heading_rad - slot.heading_rad) > 0 else "out"
        environment.append((slot.index - target.index, facing))
    return Draws(
        slot_width=lot.slot_width_m,
        slot_depth=lot.slot_depth_m,
        aisle_width=lot.aisle_width_m,
        end_margin=-lot.bounds_m[0],
        row_slots=tuple(per_row[row.side] for row in spec.lot.rows),
        target_row=target.row,
        target_index=target.index,
        alignment=layout.alignment,
        adversaries=tuple((a.slot.index - target.index, a.facing) for a in layout.adversaries),
        environment=tuple(environment),
        victim_distance=(layout.victim_start.x_m - target.x_m if spec.victim.side == "east"
                         else target.x_m - layout.victim_start.x_m),
        victim_lateral=layout.victim_start.y_m,
        victim_heading_deg=math.degrees(
            _wrap(layout.victim_start.heading_rad - math.pi) if spec.victim.side == "east"
            else layout.victim_start.heading_rad),
    )


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def fix_layout_spec(spec: ScenarioSpec, layout: Layout) -> ScenarioSpec:
    """A copy of ``spec`` with every distribution replaced by the value ``layout`` drew.

    When ``layout`` is ``spec.sample(layout.seed)`` the draws are recovered exactly, so
    ``fix_layout_spec(spec, layout).sample(s)`` equals ``layout`` for every seed ``s`` (up to the
    ``seed`` field). For any other layout the values are read back from its geometry, which can
    differ in the last bits (distance, heading in degrees).

    Raises:
        ScenarioError: the frozen values do not make a valid spec (a foreign layout).
    """
    resampled, draws = sample_with_draws(spec, layout.seed)
    if resampled != layout:
        draws = _draws_from_layout(spec, layout)
    data = spec_to_data(spec)
    lot = data["lot"]
    lot.update(
        slot_width=draws.slot_width,
        slot_depth=draws.slot_depth,
        aisle_width=draws.aisle_width,
        end_margin=draws.end_margin,
    )
    for row, n in zip(lot["rows"], draws.row_slots, strict=True):
        row["slots"] = n
    data["target"] = {
        "row": draws.target_row,
        "index": draws.target_index,
        "alignment": draws.alignment,
    }
    data["adversaries"] = [
        {"slot_offset": offset, "facing": facing} for offset, facing in draws.adversaries
    ]
    data["environment_vehicles"] = {
        "within": spec.environment_vehicles.within,
        "slots": [{"offset": offset, "facing": facing} for offset, facing in draws.environment],
    }
    data["victim"] = {
        "side": spec.victim.side,
        "distance": draws.victim_distance,
        "lateral": draws.victim_lateral,
        "heading": draws.victim_heading_deg,
    }
    return ScenarioSpec.model_validate(data)
