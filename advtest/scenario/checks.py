"""Semantic checks of a scenario over the extremes of its distributions.

A spec that passes never fails to sample for a reason these checks could have seen; the
constraints involved are monotone or multilinear in each parameter, so the corners of the
parameter ranges are where they are tightest. Every problem names a field path.
"""

from __future__ import annotations

import itertools
import math
from typing import TYPE_CHECKING

from advtest.scenario.distributions import RandInt, bounds, is_fixed, support, support_size
from advtest.scenario.errors import Problem
from advtest.scenario.geometry import max_abs_trig_extent

if TYPE_CHECKING:
    from advtest.scenario.spec import ScenarioSpec

#: Cars need this much lateral clearance in a slot (metres, both sides together).
SLOT_WIDTH_MARGIN_M = 0.2

#: Rows have at most this many slots.
MAX_SLOTS = 1000

#: Above this many (row, index, adversary offsets) combinations the free-slot count is not
#: enumerated here; sampling then reports a shortage for the draw that hits it.
MAX_ENUMERATION = 20_000


def free_env_offsets(index: int, n_slots: int, within: int, taken: set[int]) -> list[int]:
    """Offsets in ``[-within, within]``, not 0 nor ``taken``, whose slot is in the row."""
    return [
        offset
        for offset in range(-within, within + 1)
        if offset != 0 and offset not in taken and 0 <= index + offset < n_slots
    ]


def _offset_support(param: object) -> set[int]:
    lo, hi = bounds(param)
    if hi - lo > 2 * MAX_SLOTS:  # already out of any row; keep the set small
        return {lo, hi}
    return set(support(param))


def semantic_problems(spec: ScenarioSpec) -> list[Problem]:
    """Every semantic fault of ``spec`` (empty if none), without file or line."""
    problems: list[Problem] = []

    def add(path: str, message: str) -> None:
        problems.append(Problem(None, None, path, message))

    lot = spec.lot
    for name in ("slot_width", "slot_depth", "aisle_width"):
        lo, _ = bounds(getattr(lot, name))
        if lo <= 0:
            add(f"lot.{name}", f"must be > 0 m, can be {lo}")
    if bounds(lot.end_margin)[0] < 0:
        add("lot.end_margin", f"must be >= 0 m, can be {bounds(lot.end_margin)[0]}")
    for i, row in enumerate(lot.rows):
        lo, hi = bounds(row.slots)
        if lo < 1 or hi > MAX_SLOTS:
            add(f"lot.rows.{i}.slots", f"must be 1 to {MAX_SLOTS}, can be {lo if lo < 1 else hi}")
    for name in ("vehicle", "adversary_vehicle"):
        vehicle = getattr(spec, name)
        if vehicle is not None and vehicle.wheelbase + vehicle.rear_overhang > vehicle.length:
            add(
                f"{name}.wheelbase",
                f"wheelbase {vehicle.wheelbase} m + rear_overhang {vehicle.rear_overhang} m "
                f"exceeds the length {vehicle.length} m",
            )
    if spec.episode.timeout * spec.episode.control_hz < 1:
        add("episode.timeout", "shorter than one control step (timeout * control_hz < 1)")
    if problems:
        return problems

    # Cars must fit their slots.
    width_lo, _ = bounds(lot.slot_width)
    depth_lo, _ = bounds(lot.slot_depth)
    vehicles = [("vehicle", spec.vehicle)]
    if spec.adversaries:
        vehicles.append(("adversary_vehicle", spec.adversary_vehicle_spec))
    for label, vehicle in vehicles:
        need = vehicle.width + SLOT_WIDTH_MARGIN_M
        if width_lo < need - 1e-12:
            add(
                "lot.slot_width",
                f"slots can be {width_lo} m wide, too narrow for the {label} "
                f"({vehicle.width} m wide + {SLOT_WIDTH_MARGIN_M} m margin = {need:g} m)",
            )
        if depth_lo < vehicle.length:
            add(
                "lot.slot_depth",
                f"slots can be {depth_lo} m deep, shorter than the {label} ({vehicle.length} m)",
            )

    # The target must be a slot of an existing row.
    sides = {row.side for row in lot.rows}
    target_rows = spec.target_rows()
    missing = [side for side in target_rows if side not in sides]
    if missing:
        add(
            "target.row",
            f"row {missing[0]!r} is not in lot.rows (sides: {', '.join(sorted(sides))})",
        )
        return problems
    index_lo, index_hi = bounds(spec.target.index)
    row_slots_lo = {side: bounds(lot.row(side).slots)[0] for side in target_rows}
    row_slots_hi = {side: bounds(lot.row(side).slots)[1] for side in target_rows}
    for side in target_rows:
        n = row_slots_lo[side]
        if index_lo < 0 or index_hi > n - 1:
            add(
                "target.index",
                f"index can be {index_lo if index_lo < 0 else index_hi}, outside the {side} "
                f"row of {n} slots (0 to {n - 1})",
            )
            return problems

    def outside_row(offset_lo: int, offset_hi: int) -> str | None:
        for side in target_rows:
            n = row_slots_lo[side]
            if index_lo + offset_lo < 0:
                return f"slot index {index_lo + offset_lo} (target {index_lo} {offset_lo:+d})"
            if index_hi + offset_hi > n - 1:
                return (
                    f"slot index {index_hi + offset_hi} (target {index_hi} {offset_hi:+d}) "
                    f"in the {side} row of {n} slots"
                )
        return None

    # Adversaries: real, distinct slots of the target's row.
    adversary_offsets: list[set[int]] = []
    for i, adversary in enumerate(spec.adversaries):
        path = f"adversaries.{i}.slot_offset"
        offsets = _offset_support(adversary.slot_offset)
        adversary_offsets.append(offsets)
        lo, hi = bounds(adversary.slot_offset)
        if isinstance(adversary.slot_offset, RandInt):
            has_zero = lo <= 0 <= hi
        else:
            has_zero = 0 in offsets
        if has_zero:
            add(path, "offset 0 is the target slot itself")
            continue
        where = outside_row(lo, hi)
        if where:
            add(path, f"can put the adversary outside the row: {where}")
            continue
        for j in range(i):
            if offsets & adversary_offsets[j]:
                shared = min(offsets & adversary_offsets[j], key=abs)
                add(path, f"can share slot offset {shared} with adversaries.{j}")
                break
    taken_any = set().union(*adversary_offsets) if adversary_offsets else set()

    env = spec.environment_vehicles
    if env.slots is not None:
        if env.count is not None and not (is_fixed(env.count) and env.count == len(env.slots)):
            add(
                "environment_vehicles.count",
                f"must be omitted or equal the number of slots ({len(env.slots)})",
            )
        seen: set[int] = set()
        for k, slot in enumerate(env.slots):
            path = f"environment_vehicles.slots.{k}"
            if slot.offset == 0:
                add(path, "offset 0 is the target slot itself")
            elif slot.offset in seen:
                add(path, f"slot offset {slot.offset} listed twice")
            elif slot.offset in taken_any:
                add(path, f"slot offset {slot.offset} can be taken by an adversary")
            else:
                where = outside_row(slot.offset, slot.offset)
                if where:
                    add(path, f"outside the row: {where}")
            seen.add(slot.offset)
    elif env.count is not None:
        count_lo, count_hi = bounds(env.count)
        if count_lo < 0:
            add("environment_vehicles.count", f"must be >= 0, can be {count_lo}")
        elif count_hi > 0 and not problems:
            shortage = _least_free_slots(spec, target_rows, row_slots_lo, adversary_offsets)
            if shortage is not None and shortage[0] < count_hi:
                free, side, index = shortage
                add(
                    "environment_vehicles.count",
                    f"can be {count_hi} but only {free} free slots lie within "
                    f"{env.within} of the target (target {side}[{index}])",
                )

    _check_victim(spec, add, target_rows, row_slots_lo, row_slots_hi)
    return problems


def _least_free_slots(
    spec: ScenarioSpec,
    target_rows: tuple[str, ...],
    row_slots_lo: dict[str, int],
    adversary_offsets: list[set[int]],
) -> tuple[int, str, int] | None:
    """Fewest free slots for random environment placement, or None if too many cases."""
    within = spec.environment_vehicles.within
    n_index = support_size(spec.target.index)
    n_cases = len(target_rows) * n_index * math.prod(len(o) for o in adversary_offsets)
    if n_cases > MAX_ENUMERATION:
        return None
    worst: tuple[int, str, int] | None = None
    for side in target_rows:
        n = row_slots_lo[side]
        for index in support(spec.target.index):
            for taken in itertools.product(*[sorted(o) for o in adversary_offsets]):
                free = len(free_env_offsets(index, n, within, set(taken)))
                if worst is None or free < worst[0]:
                    worst = (free, side, index)
    return worst


def _check_victim(spec, add, target_rows, row_slots_lo, row_slots_hi) -> None:  # type: ignore[no-untyped-def]
    victim, lot, vehicle = spec.victim, spec.lot, spec.vehicle
    heading_lo, heading_hi = bounds(victim.heading)
    if heading_lo < -180 or heading_hi > 180:
        add("victim.heading", "must be within [-180, 180] degrees")
        return
    h_lo, h_hi = math.radians(heading_lo), math.radians(heading_hi)
    half_across = max_abs_trig_extent(vehicle.length / 2, vehicle.width / 2, h_lo, h_hi)
    half_along = max_abs_trig_extent(vehicle.width / 2, vehicle.length / 2, h_lo, h_hi)
    lateral_lo, lateral_hi = bounds(victim.lateral)
    aisle_lo, _ = bounds(lot.aisle_width)
    reach = max(abs(lateral_lo), abs(lateral_hi)) + half_across
    if reach > aisle_lo / 2 + 1e-9:
        add(
            "victim.lateral",
            f"the victim's start footprint can reach {reach:.3f} m from the aisle centre line, "
            f"beyond the aisle's half width {aisle_lo / 2:g} m (it would overlap the slots)",
        )
    # x = (index + 0.5) * slot_width -/+ distance: multilinear, so check the corners.
    distance = bounds(victim.distance)
    sign = 1.0 if victim.side == "east" else -1.0
    if distance[0] <= 0.0:
        add("victim.distance",
            f"must be positive (it can be {distance[0]:g}); to start east of the target and "
            f"drive west, write victim.side: east with a positive distance")
    width = bounds(lot.slot_width)
    margin = bounds(lot.end_margin)
    index = bounds(spec.target.index)
    west = east = math.inf
    for side in target_rows:
        for i, w, d, m in itertools.product(index, width, distance, margin):
            x = (i + 0.5) * w + sign * d
            west = min(west, x - half_along + m)
            for n in (row_slots_lo[side], row_slots_hi[side]):
                east = min(east, n * w + m - (x + half_along))
    if west < -1e-9:
        add(
            "victim.distance",
            f"the victim can start {-west:.3f} m beyond the west end of the lot; "
            f"shorten the distance or lengthen lot.end_margin",
        )
    if east < -1e-9:
        add(
            "victim.distance",
            f"the victim can start {-east:.3f} m beyond the east end of the lot "
            f"(distance too small or negative)",
        )
