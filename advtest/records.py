"""The episode record: the contract between the runner, metrics, reports and baselines.

One JSON line per episode (``episodes.jsonl``); the only input metrics and reports need. A
record carries its scene (``layout``, the ``Layout.to_dict()`` of the draw) and the decimated
trajectory, so that a report can be rebuilt and an episode redrawn from the records alone.

This module sits on the ground floor: it imports nothing from advtest, so every layer may use
it. Reading and writing ``episodes.jsonl`` lives in :mod:`advtest.harness.records`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, Literal

Termination = Literal["success", "victim_collision", "timeout", "policy_fault"]
TERMINATIONS: tuple[str, ...] = ("success", "victim_collision", "timeout", "policy_fault")
#: Parties the adversary can hit, as keys of ``EpisodeRecord.adversary_collisions``.
ADVERSARY_PARTIES: tuple[str, ...] = ("victim", "environment", "wall", "adversary")
#: Record fields that only some runs produce (the physical world's contact data); a record
#: read from an older ``episodes.jsonl`` has them None, and ``to_json`` omits them while None.
OPTIONAL_FIELDS: tuple[str, ...] = (
    "victim_impact_speed_m_s",
    "victim_impact_with",
    "invariant_violations",
    "contacts",
    "contact_count",
    "adversary_displacement_m",
    "invariant_detail",
    "env_version",
    "block_time_by_rule",
)


@dataclass
class EpisodeRecord:
    """The outcome of one episode.

    Attributes:
        episode: Episode index within the run (0-based).
        seed: The episode's seed, derived from the run seed and ``episode``.
        scenario: Scenario name.
        scenario_sha256: sha256 of the scenario file's bytes.
        scenario_path: The scenario file as given to the run (for the replay command).
        run_seed: The run's seed; with ``episode`` it replays this episode exactly.
        victim: Victim policy label (path or kind).
        adversary: Adversary kind or path (``none``, ``random``, ``zero-sum``, ``safe``, a zip).
        alignment: The target alignment of this episode, ``front`` or ``rear``.
        termination: Why the episode ended.
        success: Whether the victim parked.
        steps: Control steps played.
        duration_s: Simulated time in seconds.
        alignment_error_deg: Absolute heading error of the victim against the target alignment at
            the episode's end, degrees in [0, 180].
        position_error_m: Distance of the victim's centre from the target centre at the end.
        reverse_changes: Number of gear changes of the victim (forward<->reverse).
        adversary_collisions: Contact-begin events of the adversaries by party
            (``victim``, ``environment``, ``wall``, ``adversary``: two adversaries).
        victim_hit: What the victim collided with (``adversary``, ``environment``, ``wall``),
            or None.
        block_time_steps: Steps with an adversary inside the blocking area Ar_tgt.
        min_distance_av_m: Minimum centre distance between an adversary and the victim, None if
            there is no adversary.
        fault: Description of a policy fault (NaN/inf/out-of-range action), else None.
        trajectory: ``{"dt_s": float, "victim": [[x, y, heading], ...],
            "adversaries": [[[x, y, heading], ...], ...]}``, decimated to at most a few
            hundred poses.
        layout: ``Layout.to_dict()`` of the episode's scene.
        victim_impact_speed_m_s: Largest relative normal speed of a victim contact, m/s (0 if
            none). Optional (``OPTIONAL_FIELDS``): records of the kinematic world lack it.
        victim_impact_with: The party of that contact (``adversary``, ``environment``,
            ``wall``), or None. Optional.
        invariant_violations: Control steps at which a physical invariant failed (two shapes
            interpenetrating by more than 5 cm, or a car's centre outside the lot). Optional.
        contacts: Contact events ``[{t_s, a, b, speed_m_s, impulse_n_s}]`` (the first 50).
            Optional.
        contact_count: Number of contact events in the episode. Optional.
        adversary_displacement_m: Per adversary, the largest distance of its centre from its
            start [m] (whether it left its slot). Optional.
        invariant_detail: The first invariant failure, or None.
        env_version: Version of the dynamics the episode was played with. Optional.
        block_time_by_rule: Blocking steps under every Ar_tgt definition (``area/rule``:
            ``slot_and_aisle`` or ``slot``, ``centre`` or ``footprint``), for the sensitivity
            table; ``block_time_steps`` is the scenario's own definition. Optional.
    """

    episode: int
    seed: int
    scenario: str
    scenario_sha256: str
    scenario_path: str
    run_seed: int
    victim: str
    adversary: str
    alignment: str
    termination: str
    success: bool
    steps: int
    duration_s: float
    alignment_error_deg: float
    position_error_m: float
    reverse_changes: int
    adversary_collisions: dict[str, int] = field(
        default_factory=lambda: {party: 0 for party in ADVERSARY_PARTIES}
    )
    victim_hit: str | None = None
    block_time_steps: int = 0
    min_distance_av_m: float | None = None
    fault: str | None = None
    trajectory: dict[str, Any] = field(default_factory=dict)
    layout: dict[str, Any] = field(default_factory=dict)
    # Optional fields (OPTIONAL_FIELDS): left out of the JSON line while None, so that records
    # of runs that do not produce them stay byte-identical to those written before they existed.
    victim_impact_speed_m_s: float | None = None
    victim_impact_with: str | None = None
    invariant_violations: int | None = None
    contacts: list[dict[str, Any]] | None = None
    contact_count: int | None = None
    adversary_displacement_m: list[float] | None = None
    invariant_detail: str | None = None
    env_version: int | None = None
    block_time_by_rule: dict[str, int] | None = None

    def to_json(self) -> str:
        """One JSON line (no trailing newline), keys in a stable order.

        Unset optional fields (``OPTIONAL_FIELDS`` that are None) are left out.
        """
        data = self.to_dict()
        for key in OPTIONAL_FIELDS:
            if data[key] is None:
                del data[key]
        return json.dumps(data, separators=(",", ":"), allow_nan=False)

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict, in field order, the values themselves (not deep copies).

        What ``dataclasses.asdict`` gives for this flat record (no field holds a dataclass),
        without copying the trajectory's lists: for serialising and sending, not for editing.
        """
        return {name: getattr(self, name) for name in self.__dataclass_fields__}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeRecord:
        """Build a record from a parsed JSON line; unknown keys are ignored for forward compat."""
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in known})
