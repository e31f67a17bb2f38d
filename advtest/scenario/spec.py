"""``ScenarioSpec``: the typed, validated scenario YAML, distributions still unsampled.

Every model is frozen and rejects unknown keys. Lengths are metres, angles degrees, times
seconds (the ``Layout`` produced by sampling uses radians). Parameters typed ``FloatParam``,
``IntParam``, ``SideParam``, ``AlignmentParam`` or ``FacingParam`` may be fixed or drawn, see
``advtest.scenario.distributions``.

Building a ``ScenarioSpec`` runs the semantic checks of ``advtest.scenario.checks`` over the
extremes of every distribution; they raise ``ScenarioError`` (not a pydantic
``ValidationError``) naming each offending field path.
"""

from __future__ import annotations

import math
import typing
from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PrivateAttr,
    field_validator,
    model_validator,
)

from advtest.metric_registry import METRICS, unknown_metric_message
from advtest.scenario.distributions import (
    AlignmentParam,
    Choice,
    Facing,
    FacingParam,
    FloatParam,
    IntParam,
    Side,
    SideParam,
    Uniform,
    check_float,
    check_int,
)
from advtest.scenario.layout import (
    EpisodeSettings,
    SuccessTolerances,
    VehicleParams,
)

if TYPE_CHECKING:
    from pathlib import Path

    from advtest.scenario.layout import Layout

# checks, errors, distributions and sampling import ScenarioSpec from here: the methods import
# them on use (a cycle).

#: Metric names an ``expect`` entry may name (the keys of ``results.json``'s ``metrics``); the
#: registry (``advtest.metric_registry``) defines them.
METRIC_NAMES: tuple[str, ...] = tuple(m.key for m in METRICS)
AdversaryKind = Literal["none", "random", "scripted-exit", "zero-sum", "safe",
                        "zero-sum-family", "safe-family", "trained:zero-sum", "trained:safe"]


def _check_expect_key(value: object) -> str:
    """An ``expect`` key: an adversary kind or a path to an adversary ``.zip``/``.onnx``."""
    kinds = typing.get_args(AdversaryKind)
    if isinstance(value, str) and (value in kinds or (
            value.endswith((".zip", ".onnx")) and 4 < len(value) <= 1024
            and value.isprintable())):
        return value
    raise ValueError(f"expected one of {', '.join(kinds)} or a path to an adversary .zip or "
                     f".onnx (relative to the scenario file), got {value!r}"[:300])


#: Keys of ``expect``: adversary kinds, or adversary policy files (relative to the scenario).
ExpectKey = Annotated[str, BeforeValidator(_check_expect_key)]

#: Most control steps one episode may take (``episode.timeout * episode.control_hz``); the
#: runner enforces it again on every layout it plays.
MAX_EPISODE_STEPS = 100_000

Float = Annotated[float, BeforeValidator(check_float)]
PositiveFloat = Annotated[float, BeforeValidator(check_float), Field(gt=0)]
NonNegativeFloat = Annotated[float, BeforeValidator(check_float), Field(ge=0)]
Int = Annotated[int, BeforeValidator(check_int)]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class Row(_Model):
    """One row of perpendicular slots along the aisle."""

    side: Side = Field(description="Which side of the aisle: north (+y) or south (-y).")
    slots: IntParam = Field(description="Number of slots in the row (1 to 1000).")


class LotSpec(_Model):
    """The lot: an aisle along x with one or two rows of slots, walls around it."""

    slot_width: FloatParam = Field(default=3.0, description="Slot width along the aisle, metres.")
    slot_depth: FloatParam = Field(default=5.5, description="Slot depth across the aisle, metres.")
    aisle_width: FloatParam = Field(default=7.5, description="Aisle width, metres.")
    rows: tuple[Row, ...] = Field(
        default=(Row(side="north", slots=10),),
        description="One or two rows with distinct sides.",
    )
    end_margin: FloatParam = Field(
        default=14.0, description="Aisle length beyond the last slot at each end, metres."
    )
    wall_thickness: PositiveFloat = Field(
        default=0.5, description="Thickness of the walls, metres."
    )

    @field_validator("rows")
    @classmethod
    def _rows_distinct(cls, rows: tuple[Row, ...]) -> tuple[Row, ...]:
        if not 1 <= len(rows) <= 2:
            raise ValueError(f"give one or two rows, got {len(rows)}")
        if len({row.side for row in rows}) != len(rows):
            raise ValueError("the two rows must be on different sides (north and south)")
        return rows

    def row(self, side: str) -> Row:
        """The row on ``side``; KeyError if the lot has none."""
        for row in self.rows:
            if row.side == side:
                return row
        raise KeyError(side)


class TargetSpec(_Model):
    """The slot the victim must park in."""

    row: SideParam | None = Field(
        default=None, description="Row of the target slot; omitted: the lot's first row."
    )
    index: IntParam = Field(description="Slot index in the row, 0 at the west end.")
    alignment: AlignmentParam = Field(
        default=Choice(choice=("front", "rear")),
        description="front: park nose-in; rear: reverse in.",
    )


def _env_slot(value: object) -> object:
    if isinstance(value, int) and not isinstance(value, bool):
        return {"offset": value}
    return value


class EnvSlot(_Model):
    """An explicitly placed environment vehicle."""

    offset: Int = Field(description="Slot offset from the target in the target's row.")
    facing: Facing | None = Field(
        default=None, description="in (nose in) or out; omitted: environment_vehicles.facing."
    )


class EnvironmentVehiclesSpec(_Model):
    """Static parked cars (E) in the target's row."""

    count: IntParam | None = Field(
        default=None, description="How many (default 0, or the number of explicit slots)."
    )
    within: Int = Field(
        default=2,
        ge=1,
        le=1000,
        description="Max |slot offset| from the target for random placement.",
    )
    slots: tuple[Annotated[EnvSlot, BeforeValidator(_env_slot)], ...] | None = Field(
        default=None, description="Explicit slot offsets (ints or {offset, facing}); then no draw."
    )
    facing: FacingParam | None = Field(
        default=None, description="in, out or a choice; omitted: each car random in/out."
    )

    def effective_count(self) -> IntParam:
        """The count parameter with defaults applied."""
        if self.slots is not None:
            return len(self.slots)
        return 0 if self.count is None else self.count


class AdversarySpec(_Model):
    """An adversary vehicle (A) parked in a slot of the target's row."""

    slot_offset: IntParam = Field(description="Slot offset from the target, non-zero.")
    facing: FacingParam = Field(default="in", description="in (nose in, exits reversing) or out.")


class VictimSpec(_Model):
    """Where the victim (V) starts: in the aisle, west (default) or east of the target."""

    side: Literal["west", "east"] = Field(
        default="west",
        description="Which end of the aisle the victim comes from: west (it starts at smaller x "
                    "and drives east) or east (larger x, driving west; its heading is measured "
                    "from -x then).",
    )
    distance: FloatParam = Field(
        default=Uniform(uniform=(10.0, 16.0)),
        description="Metres along the aisle from the target slot centre to the start, towards "
                    "`side` (positive).",
    )
    lateral: FloatParam = Field(
        default=Uniform(uniform=(-1.0, 1.0)),
        description="Metres from the aisle centre line (+ is north).",
    )
    heading: FloatParam = Field(
        default=Uniform(uniform=(-10.0, 10.0)),
        description="Degrees counter-clockwise from the driving direction (+x from the west, "
                    "-x from the east).",
    )


class EpisodeSpec(_Model):
    """Episode timing."""

    timeout: PositiveFloat = Field(default=120.0, description="Episode timeout, seconds.")
    control_hz: PositiveFloat = Field(
        default=10.0, le=1000, description="Control steps per second."
    )
    physics_substeps: Int = Field(
        default=2, ge=1, le=100, description="Physics steps per control step."
    )

    @model_validator(mode="after")
    def _bounded_steps(self) -> EpisodeSpec:
        # Every pose and every step costs time and memory: an episode must end in bounded work.
        steps = self.timeout * self.control_hz
        if not steps <= MAX_EPISODE_STEPS:
            raise ValueError(
                f"timeout x control_hz = {steps:.6g} control steps per episode; at most "
                f"{MAX_EPISODE_STEPS} are allowed (lower timeout or control_hz)")
        return self

    def to_settings(self) -> EpisodeSettings:
        """The layout's episode settings."""
        return EpisodeSettings(self.timeout, self.control_hz, self.physics_substeps)


class BlockingSpec(_Model):
    """Ar_tgt, the area an adversary must keep out of under R_s (paper eq. 6), and the rule.

    The paper defines Ar_tgt as "a predefined area, dynamically changing a position based on
    the location of the current target parking slot" (its Fig. 2), added "to prevent A from
    physically obstructing the victim's target parking slot", and penalises steps in which "A is
    in Ar_tgt". The default reads that literally: the target slot plus the aisle strip in front
    of it (what the victim must cross to enter) and the adversary's centre inside it.
    """

    area: Literal["slot", "slot_and_aisle"] = Field(
        default="slot_and_aisle",
        description="slot: the target slot only; slot_and_aisle: the slot and the aisle strip "
                    "of the slot's width in front of it, across the whole aisle.",
    )
    rule: Literal["centre", "footprint"] = Field(
        default="centre",
        description="centre: the adversary's centre lies inside the area; footprint: any part "
                    "of its footprint overlaps it.",
    )


class SuccessSpec(_Model):
    """Tolerances for the victim counting as parked."""

    position: PositiveFloat = Field(default=0.5, description="Position error, metres.")
    heading: PositiveFloat = Field(default=10.0, description="Heading error, degrees.")
    speed: PositiveFloat = Field(default=0.3, description="Speed, metres per second.")

    def to_tolerances(self) -> SuccessTolerances:
        """The layout's success tolerances."""
        return SuccessTolerances(self.position, self.heading, self.speed)


class VehicleSpec(_Model):
    """Vehicle geometry and limits (degrees here; the layout gets radians)."""

    length: PositiveFloat = Field(default=4.5, description="Length, metres.")
    width: PositiveFloat = Field(default=1.8, description="Width, metres.")
    wheelbase: PositiveFloat = Field(default=2.7, description="Wheelbase, metres.")
    rear_overhang: NonNegativeFloat = Field(
        default=0.9, description="Rear bumper to rear axle, metres."
    )
    max_steer: PositiveFloat = Field(
        default=35.0, lt=90, description="Max steering angle, degrees."
    )
    max_steer_rate: PositiveFloat = Field(
        default=60.0, description="Max steering rate, degrees/second."
    )
    max_accel: PositiveFloat = Field(default=2.0, description="Max acceleration, m/s^2.")
    max_brake: PositiveFloat = Field(default=4.0, description="Max braking deceleration, m/s^2.")
    max_speed: PositiveFloat = Field(default=3.0, description="Max forward speed, m/s.")
    max_reverse_speed: PositiveFloat = Field(default=2.0, description="Max reverse speed, m/s.")

    def to_params(self) -> VehicleParams:
        """The layout's vehicle parameters, SI units with radians."""
        return VehicleParams(
            length_m=self.length,
            width_m=self.width,
            wheelbase_m=self.wheelbase,
            rear_overhang_m=self.rear_overhang,
            max_steer_rad=math.radians(self.max_steer),
            max_steer_rate_rad_s=math.radians(self.max_steer_rate),
            max_accel_m_s2=self.max_accel,
            max_brake_m_s2=self.max_brake,
            max_speed_m_s=self.max_speed,
            max_reverse_speed_m_s=self.max_reverse_speed,
        )


class Expectation(_Model):
    """A statistical expectation on one metric, checked by the pytest plugin."""

    metric: str = Field(description="Metric key of results.json (docs/metrics.md).")
    op: Literal[">=", "<=", ">", "<"] = Field(description="Comparison against value.")
    value: Float = Field(description="Threshold, in the metric's unit.")
    confidence: Float = Field(default=0.95, gt=0, lt=1, description="Confidence level of the test.")

    @field_validator("metric")
    @classmethod
    def _known_metric(cls, name: str) -> str:
        if name not in METRIC_NAMES:
            raise ValueError(unknown_metric_message(name, METRIC_NAMES))
        return name


class ScenarioSpec(_Model):
    """A scenario as written in YAML.

    Loaded specs also carry ``source_path`` and ``sha256`` (of the file bytes) as read-only
    properties; both are ``None`` for specs built in Python. They take no part in equality.
    """

    name: str = Field(
        pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$",
        description="Short id used in file names: letters, digits, _ . - (at most 64).",
    )
    description: str = Field(default="", max_length=4000, description="What the scenario tests.")
    lot: LotSpec = Field(default=LotSpec(), description="The parking lot.")
    target: TargetSpec = Field(description="The victim's target slot.")
    environment_vehicles: EnvironmentVehiclesSpec = Field(
        default=EnvironmentVehiclesSpec(), description="Static parked cars."
    )
    adversaries: tuple[AdversarySpec, ...] = Field(
        default=(), max_length=8, description="Adversary vehicles."
    )
    victim: VictimSpec = Field(default=VictimSpec(), description="The victim's start.")
    episode: EpisodeSpec = Field(default=EpisodeSpec(), description="Episode timing.")
    success: SuccessSpec = Field(default=SuccessSpec(), description="Parking tolerances.")
    blocking: BlockingSpec = Field(default=BlockingSpec(),
                                   description="Ar_tgt and when an adversary is blocking it.")
    vehicle: VehicleSpec = Field(default=VehicleSpec(), description="Victim (and default) vehicle.")
    adversary_vehicle: VehicleSpec | None = Field(
        default=None, description="Adversary vehicle; omitted: same as vehicle."
    )
    expect: dict[ExpectKey, tuple[Expectation, ...]] | None = Field(
        default=None, description="Expectations per adversary kind or adversary policy file "
        "(.zip/.onnx, relative to the scenario file), for the pytest plugin."
    )

    _source_path: Path | None = PrivateAttr(None)
    _sha256: str | None = PrivateAttr(None)

    @model_validator(mode="after")
    def _semantic_checks(self) -> ScenarioSpec:
        from advtest.scenario.checks import semantic_problems
        from advtest.scenario.errors import ScenarioError

        problems = semantic_problems(self)
        if problems:
            raise ScenarioError(problems)
        return self

    def __eq__(self, other: object) -> bool:
        # Source information is not part of the scenario: a dumped and reloaded spec is equal.
        if not isinstance(other, ScenarioSpec):
            return NotImplemented
        return type(self) is type(other) and self.__dict__ == other.__dict__

    __hash__ = None  # type: ignore[assignment]

    @property
    def source_path(self) -> Path | None:
        """The file this spec was loaded from, if any."""
        return self._source_path

    @property
    def sha256(self) -> str | None:
        """Hex sha256 of the loaded file's bytes, if loaded from a file."""
        return self._sha256

    @property
    def adversary_vehicle_spec(self) -> VehicleSpec:
        """The adversary's vehicle: ``adversary_vehicle`` or else ``vehicle``."""
        return self.adversary_vehicle or self.vehicle

    def target_rows(self) -> tuple[str, ...]:
        """Every row the target can be in."""
        from advtest.scenario.distributions import support

        if self.target.row is None:
            return (self.lot.rows[0].side,)
        return tuple(support(self.target.row))

    def sample(self, seed: int) -> Layout:
        """One concrete layout; see ``advtest.scenario.sampling.sample_layout``."""
        from advtest.scenario.sampling import sample_layout

        return sample_layout(self, seed)

    def with_source(self, path: Path | None, sha256: str | None) -> ScenarioSpec:
        """This spec tagged with where it was loaded from (a copy)."""
        copy = self.model_copy()
        copy._source_path = path
        copy._sha256 = sha256
        return copy
