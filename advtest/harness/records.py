"""Episode records: one JSON line per episode, the only input metrics and reports need.

A record carries its scene (``layout``, the ``Layout.to_dict()`` of the draw) and the decimated
trajectory, so that a report can be rebuilt and an episode redrawn from ``episodes.jsonl`` alone.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

Termination = Literal["success", "victim_collision", "timeout", "policy_fault"]
TERMINATIONS: tuple[str, ...] = ("success", "victim_collision", "timeout", "policy_fault")
#: Parties the adversary can hit, as keys of ``EpisodeRecord.adversary_collisions``.
ADVERSARY_PARTIES: tuple[str, ...] = ("victim", "environment", "wall", "adversary")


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
        victim_impact_speed_m_s: Largest relative speed along the contact normal of any
            victim contact [m/s]; 0 when the victim touched nothing.
        victim_impact_with: The party of that contact (``adversary``, ``environment``,
            ``wall``), or None.
        contacts: Contact events ``{t_s, a, b, speed_m_s, impulse_n_s}`` (the first 50).
        contact_count: Number of contact events in the episode.
        adversary_displacement_m: Per adversary, the largest distance of its centre from its
            start [m] (whether it left its slot).
        invariant_violations: Control steps at which a physical invariant failed (two shapes
            interpenetrating by more than 5 cm, or a car's centre outside the lot).
        invariant_detail: The first failure, or None.
        env_version: Version of the dynamics the episode was played with.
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
    victim_impact_speed_m_s: float = 0.0
    victim_impact_with: str | None = None
    contacts: list[dict[str, Any]] = field(default_factory=list)
    contact_count: int = 0
    adversary_displacement_m: list[float] = field(default_factory=list)
    invariant_violations: int = 0
    invariant_detail: str | None = None
    env_version: int = 0

    def to_json(self) -> str:
        """One JSON line (no trailing newline), keys in a stable order."""
        return json.dumps(asdict(self), separators=(",", ":"), allow_nan=False)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeRecord:
        """Build a record from a parsed JSON line; unknown keys are ignored for forward compat."""
        known = {f for f in cls.__dataclass_fields__}
        return cls(**{k: v for k, v in data.items() if k in known})


def replay_command(record: EpisodeRecord) -> str:
    """The exact ``advtest run`` command that replays this one episode."""
    import shlex

    return " ".join(
        [
            "advtest run",
            shlex.quote(record.scenario_path),
            "--victim",
            shlex.quote(record.victim),
            "--adversary",
            shlex.quote(record.adversary),
            "--seed",
            str(record.run_seed),
            "--episode",
            str(record.episode),
        ]
    )


def write_records(path: Path, records: Iterable[EpisodeRecord]) -> None:
    """Write records to ``path`` as JSON lines, replacing the file."""
    with path.open("w", encoding="utf-8") as handle:
        for record in records:
            handle.write(record.to_json() + "\n")


def read_records(path: Path) -> list[EpisodeRecord]:
    """Read every complete record of an ``episodes.jsonl``; a torn last line is dropped."""
    return list(iter_records(path))


def iter_records(path: Path) -> Iterator[EpisodeRecord]:
    """Iterate over the complete records of an ``episodes.jsonl``."""
    with path.open("r", encoding="utf-8") as handle:
        for line in handle:
            if not line.endswith("\n"):
                break  # a write interrupted mid-line: not a record
            line = line.strip()
            if line:
                yield EpisodeRecord.from_dict(json.loads(line))
