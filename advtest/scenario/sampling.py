"""Sampling: ``sample_layout(spec, seed)`` turns a spec into one concrete ``Layout``.

Deterministic bit for bit: one ``numpy.random.default_rng(seed)`` and a fixed draw order,
fixed values consuming no randomness. The order is: lot (slot_width, slot_depth,
aisle_width, end_margin, then each row's slots), target (row, index, alignment), each
adversary (slot_offset, facing), environment vehicles (count, slots, then each facing),
victim (distance, lateral, heading). Changing this order changes every sampled scenario:
treat it as part of the format.

Geometry (see ``advtest.scenario.layout``): the aisle runs along x with its centre line at
y = 0; north slots lie in y in [aisle/2, aisle/2 + depth] with heading +pi/2, south slots in
[-aisle/2 - depth, -aisle/2] with heading -pi/2; slot ``i`` is centred at x = (i + 0.5) * width.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from advtest.scenario.checks import free_env_offsets
from advtest.scenario.distributions import Choice, draw
from advtest.scenario.errors import ScenarioError
from advtest.scenario.geometry import flip_heading, normalize_angle
from advtest.scenario.layout import (
    AdversaryStart,
    Box,
    Layout,
    Lot,
    Pose,
    Slot,
)
from advtest.scenario.spec import ScenarioSpec

SLOT_HEADING_RAD = {"north": math.pi / 2, "south": -math.pi / 2}


@dataclass(frozen=True)
class Draws:
    """Every drawn value of one sample, in spec units (degrees), for ``fix_layout_spec``."""

    slot_width: float
    slot_depth: float
    aisle_width: float
    end_margin: float
    row_slots: tuple[int, ...]
    target_row: str
    target_index: int
    alignment: str
    adversaries: tuple[tuple[int, str], ...]
    environment: tuple[tuple[int, str], ...]
    victim_distance: float
    victim_lateral: float
    victim_heading_deg: float


def build_lot(
    slot_width: float,
    slot_depth: float,
    aisle_width: float,
    rows: tuple[tuple[str, int], ...],
    end_margin: float,
    wall_thickness: float,
) -> Lot:
    """The lot for concrete values: slots row by row, walls just outside the bounds."""
    slots: list[Slot] = []
    for side, n in rows:
        sign = 1.0 if side == "north" else -1.0
        y = sign * (aisle_width / 2 + slot_depth / 2)
        for i in range(n):
            slots.append(
                Slot(
                    side,
                    i,
                    (i + 0.5) * slot_width,
                    y,
                    SLOT_HEADING_RAD[side],
                    slot_width,
                    slot_depth,
                )
            )
    longest = max(n for _, n in rows)
    sides = {side for side, _ in rows}
    xmin, xmax = -end_margin, longest * slot_width + end_margin
    ymax = aisle_width / 2 + (slot_depth if "north" in sides else 0.0)
    ymin = -aisle_width / 2 - (slot_depth if "south" in sides else 0.0)
    t = wall_thickness
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    span_x, span_y = xmax - xmin, ymax - ymin
    walls = (
        Box(cx, ymax + t / 2, span_x + 2 * t, t),  # north
        Box(cx, ymin - t / 2, span_x + 2 * t, t),  # south
        Box(xmin - t / 2, cy, t, span_y),  # west
        Box(xmax + t / 2, cy, t, span_y),  # east
    )
    return Lot(slot_width, slot_depth, aisle_width, tuple(slots), walls, (xmin, ymin, xmax, ymax))


def block_area(slot: Slot, aisle_width: float, area: str = "slot_and_aisle") -> Box:
    """Ar_tgt: the target slot's width, from its back edge to its front or across the aisle.

    ``slot``: the slot only; ``slot_and_aisle``: the slot and the whole aisle in front of it.
    """
    sign = 1.0 if slot.heading_rad > 0 else -1.0
    back = sign * (aisle_width / 2 + slot.depth_m)
    front = sign * aisle_width / 2 if area == "slot" else -sign * aisle_width / 2
    depth = slot.depth_m if area == "slot" else slot.depth_m + aisle_width
    return Box(slot.x_m, (back + front) / 2, depth, slot.width_m, slot.heading_rad)


def parked_pose(slot: Slot, facing: str) -> Pose:
    """A car parked at the slot centre, nose in (``in``) or nose to the aisle (``out``)."""
    heading = slot.heading_rad if facing == "in" else flip_heading(slot.heading_rad)
    return Pose(slot.x_m, slot.y_m, heading)


def _draw_all(spec: ScenarioSpec, seed: int) -> Draws:
    rng = np.random.default_rng(seed)
    lot = spec.lot
    slot_width = float(draw(lot.slot_width, rng))
    slot_depth = float(draw(lot.slot_depth, rng))
    aisle_width = float(draw(lot.aisle_width, rng))
    end_margin = float(draw(lot.end_margin, rng))
    row_slots = tuple(int(draw(row.slots, rng)) for row in lot.rows)
    slots_of: dict[str, int] = {row.side: n for row, n in zip(lot.rows, row_slots, strict=True)}

    target = spec.target
    target_row = str(draw(target.row, rng)) if target.row is not None else lot.rows[0].side
    target_index = int(draw(target.index, rng))
    alignment = str(draw(target.alignment, rng))
    n_slots = slots_of[target_row]
    if not 0 <= target_index < n_slots:
        raise ScenarioError.single(
            f"drew index {target_index}, outside the {target_row} row of {n_slots} slots",
            "target.index",
        )

    adversaries: list[tuple[int, str]] = []
    for i, adversary in enumerate(spec.adversaries):
        offset = int(draw(adversary.slot_offset, rng))
        facing = str(draw(adversary.facing, rng))
        if offset == 0 or offset in {o for o, _ in adversaries}:
            raise ScenarioError.single(
                f"drew a taken slot offset {offset}", f"adversaries.{i}.slot_offset"
            )
        if not 0 <= target_index + offset < n_slots:
            raise ScenarioError.single(
                f"drew offset {offset}, outside the row", f"adversaries.{i}.slot_offset"
            )
        adversaries.append((offset, facing))

    env = spec.environment_vehicles
    taken = {offset for offset, _ in adversaries}
    environment: list[tuple[int, str]] = []
    if env.slots is not None:
        for slot in env.slots:
            facing_param = slot.facing or env.facing or _RANDOM_FACING
            environment.append((slot.offset, str(draw(facing_param, rng))))
    else:
        count = int(draw(env.effective_count(), rng))
        free = free_env_offsets(target_index, n_slots, env.within, taken)
        if count > len(free):
            raise ScenarioError.single(
                f"drew {count} environment vehicles but only {len(free)} free slots lie within "
                f"{env.within} of {target_row}[{target_index}]",
                "environment_vehicles.count",
            )
        if count:
            picks = rng.choice(len(free), size=count, replace=False)
            offsets = sorted(free[int(k)] for k in picks)
            for offset in offsets:
                environment.append((offset, str(draw(env.facing or _RANDOM_FACING, rng))))

    victim = spec.victim
    return Draws(
        slot_width=slot_width,
        slot_depth=slot_depth,
        aisle_width=aisle_width,
        end_margin=end_margin,
        row_slots=row_slots,
        target_row=target_row,
        target_index=target_index,
        alignment=alignment,
        adversaries=tuple(adversaries),
        environment=tuple(environment),
        victim_distance=float(draw(victim.distance, rng)),
        victim_lateral=float(draw(victim.lateral, rng)),
        victim_heading_deg=float(draw(victim.heading, rng)),
    )


def _build(spec: ScenarioSpec, seed: int, d: Draws) -> Layout:
    lot = build_lot(
        d.slot_width,
        d.slot_depth,
        d.aisle_width,
        tuple((row.side, n) for row, n in zip(spec.lot.rows, d.row_slots, strict=True)),
        d.end_margin,
        spec.lot.wall_thickness,
    )
    target_slot = lot.slot(d.target_row, d.target_index)
    target_heading = (
        target_slot.heading_rad if d.alignment == "front" else flip_heading(target_slot.heading_rad)
    )
    adversaries = []
    for offset, facing in d.adversaries:
        slot = lot.slot(d.target_row, d.target_index + offset)
        adversaries.append(AdversaryStart(slot, facing, parked_pose(slot, facing)))  # type: ignore[arg-type]
    parked = tuple(
        parked_pose(lot.slot(d.target_row, d.target_index + offset), facing)
        for offset, facing in d.environment
    )
    east = spec.victim.side == "east"
    victim_start = Pose(
        target_slot.x_m + (d.victim_distance if east else -d.victim_distance),
        d.victim_lateral,
        normalize_angle(math.radians(d.victim_heading_deg) + (math.pi if east else 0.0)),
    )
    return Layout(
        scenario=spec.name,
        seed=int(seed),
        lot=lot,
        target_slot=target_slot,
        alignment=d.alignment,  # type: ignore[arg-type]
        target_pose=Pose(target_slot.x_m, target_slot.y_m, target_heading),
        block_area=block_area(target_slot, d.aisle_width, spec.blocking.area),
        block_rule=spec.blocking.rule,
        parked=parked,
        adversaries=tuple(adversaries),
        victim_start=victim_start,
        victim_params=spec.vehicle.to_params(),
        adversary_params=spec.adversary_vehicle_spec.to_params(),
        episode=spec.episode.to_settings(),
        success=spec.success.to_tolerances(),
    )


def sample_with_draws(spec: ScenarioSpec, seed: int) -> tuple[Layout, Draws]:
    """Like ``sample_layout``, also returning the raw draws."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    draws = _draw_all(spec, int(seed))
    return _build(spec, int(seed), draws), draws


def sample_layout(spec: ScenarioSpec, seed: int) -> Layout:
    """One concrete layout of ``spec``; the same spec and seed give the same layout.

    Raises:
        ScenarioError: a draw is impossible in a way the static checks could not rule out
            (only with enumerations too large to check, see ``checks.MAX_ENUMERATION``).
        ValueError: ``seed`` is not a non-negative integer.
    """
    return sample_with_draws(spec, seed)[0]


_RANDOM_FACING = Choice(choice=("in", "out"))
