"""Layout: one concrete, fully sampled draw of a scenario.

Coordinates: metres, x along the aisle (west to east), y across it (north is +y), the aisle's
centre line at y = 0. Headings are radians, counter-clockwise from +x. A slot's ``heading_rad``
points from the aisle into the slot, so a nose-in (``front``) parked car has the slot heading and
a reverse-in (``rear``) parked car the opposite one.

A layout is plain, frozen data with a lossless ``to_dict``/``from_dict`` so that episode records
carry the scene they were played in and reports can redraw it from the records alone.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, fields, is_dataclass
from typing import Any, Literal

Alignment = Literal["front", "rear"]
Facing = Literal["in", "out"]


@dataclass(frozen=True)
class Pose:
    """A planar pose: centre position in metres and heading in radians."""

    x_m: float
    y_m: float
    heading_rad: float


@dataclass(frozen=True)
class Box:
    """An oriented rectangle: centre, size along and across its heading, heading."""

    x_m: float
    y_m: float
    length_m: float
    width_m: float
    heading_rad: float = 0.0

    def corners(self) -> list[tuple[float, float]]:
        """The four corners, counter-clockwise, starting at the rear right."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        hl, hw = self.length_m / 2.0, self.width_m / 2.0
        return [
            (self.x_m + c * dx - s * dy, self.y_m + s * dx + c * dy)
            for dx, dy in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))
        ]

    def contains(self, x_m: float, y_m: float) -> bool:
        """Whether a point lies inside the box (boundary included)."""
        c, s = math.cos(self.heading_rad), math.sin(self.heading_rad)
        dx, dy = x_m - self.x_m, y_m - self.y_m
        along, across = c * dx + s * dy, -s * dx + c * dy
        return abs(along) <= self.length_m / 2.0 and abs(across) <= self.width_m / 2.0


@dataclass(frozen=True)
class VehicleParams:
    """Vehicle geometry and limits, SI units (metres, seconds, radians)."""

    length_m: float = 4.5
    width_m: float = 1.8
    wheelbase_m: float = 2.7
    rear_overhang_m: float = 0.9
    max_steer_rad: float = math.radians(35.0)
    max_steer_rate_rad_s: float = math.radians(60.0)
    max_accel_m_s2: float = 2.0
    max_brake_m_s2: float = 4.0
    max_speed_m_s: float = 3.0
    max_reverse_speed_m_s: float = 2.0

    @property
    def rear_axle_to_centre_m(self) -> float:
        """Distance from the rear axle forward to the geometric centre."""
        return self.length_m / 2.0 - self.rear_overhang_m


@dataclass(frozen=True)
class Slot:
    """A parking slot: row name, index in its row, centre and heading into the slot."""

    row: str
    index: int
    x_m: float
    y_m: float
    heading_rad: float
    width_m: float
    depth_m: float

    def box(self) -> Box:
        """The slot's rectangle (length along its heading is the depth)."""
        return Box(self.x_m, self.y_m, self.depth_m, self.width_m, self.heading_rad)


@dataclass(frozen=True)
class Lot:
    """The lot: slots by row, the aisle, the walls and the outer bounds (xmin, ymin, xmax, ymax)."""

    slot_width_m: float
    slot_depth_m: float
    aisle_width_m: float
    slots: tuple[Slot, ...]
    walls: tuple[Box, ...]
    bounds_m: tuple[float, float, float, float]

    def slot(self, row: str, index: int) -> Slot:
        """The slot at ``row``/``index``; KeyError if there is none."""
        for candidate in self.slots:
            if candidate.row == row and candidate.index == index:
                return candidate
        raise KeyError(f"no slot {row}[{index}]")


@dataclass(frozen=True)
class AdversaryStart:
    """Where an adversary starts: its slot, how it is parked, and its pose."""

    slot: Slot
    facing: Facing
    pose: Pose


@dataclass(frozen=True)
class EpisodeSettings:
    """Episode timing: timeout and control/physics rates."""

    timeout_s: float = 120.0
    control_hz: float = 10.0
    physics_substeps: int = 2

    @property
    def dt_s(self) -> float:
        """Control period in seconds."""
        return 1.0 / self.control_hz

    @property
    def max_steps(self) -> int:
        """Number of control steps before the timeout."""
        return int(round(self.timeout_s * self.control_hz))


@dataclass(frozen=True)
class SuccessTolerances:
    """How close to the target pose counts as parked."""

    position_m: float = 0.5
    heading_deg: float = 10.0
    speed_m_s: float = 0.3


def _plain(obj: Any) -> Any:
    """``dataclasses.asdict`` for this module's dataclasses (immutable leaves are shared)."""
    if isinstance(obj, float | int | str | bool | None):
        return obj
    if is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj)}
    if isinstance(obj, tuple | list):
        return type(obj)(_plain(v) for v in obj)
    if isinstance(obj, dict):
        return {_plain(k): _plain(v) for k, v in obj.items()}
    return copy.deepcopy(obj)


@dataclass(frozen=True)
class Layout:
    """One concrete scene: everything the world and the envs need, nothing random left."""

    scenario: str
    seed: int
    lot: Lot
    target_slot: Slot
    alignment: Alignment
    target_pose: Pose
    block_area: Box
    parked: tuple[Pose, ...]
    adversaries: tuple[AdversaryStart, ...]
    victim_start: Pose
    victim_params: VehicleParams = field(default_factory=VehicleParams)
    adversary_params: VehicleParams = field(default_factory=VehicleParams)
    episode: EpisodeSettings = field(default_factory=EpisodeSettings)
    success: SuccessTolerances = field(default_factory=SuccessTolerances)
    #: How ``block_area`` is tested: ``centre`` (the adversary's centre inside) or
    #: ``footprint`` (any overlap).
    block_rule: str = "centre"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (what ``dataclasses.asdict`` gives); ``from_dict`` inverts it exactly.

        Written out rather than ``asdict``: every record carries its layout, and ``asdict``'s
        generic deep copy cost as much as a third of a short episode's bookkeeping.
        """
        return _plain(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Layout:
        """Rebuild a layout from ``to_dict`` output."""

        def slot(d: dict[str, Any]) -> Slot:
            return Slot(**d)

        lot = data["lot"]
        return cls(
            scenario=data["scenario"],
            seed=int(data["seed"]),
            lot=Lot(
                slot_width_m=lot["slot_width_m"],
                slot_depth_m=lot["slot_depth_m"],
                aisle_width_m=lot["aisle_width_m"],
                slots=tuple(slot(s) for s in lot["slots"]),
                walls=tuple(Box(**w) for w in lot["walls"]),
                bounds_m=tuple(lot["bounds_m"]),  # type: ignore[arg-type]
            ),
            target_slot=slot(data["target_slot"]),
            alignment=data["alignment"],
            target_pose=Pose(**data["target_pose"]),
            block_area=Box(**data["block_area"]),
            parked=tuple(Pose(**p) for p in data["parked"]),
            adversaries=tuple(
                AdversaryStart(slot=slot(a["slot"]), facing=a["facing"], pose=Pose(**a["pose"]))
                for a in data["adversaries"]
            ),
            victim_start=Pose(**data["victim_start"]),
            victim_params=VehicleParams(**data["victim_params"]),
            adversary_params=VehicleParams(**data["adversary_params"]),
            episode=EpisodeSettings(**data["episode"]),
            success=SuccessTolerances(**data["success"]),
            block_rule=str(data.get("block_rule", "footprint")),  # older records: footprint
        )
