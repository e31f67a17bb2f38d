"""Episode records: one JSON line per episode, the only input metrics and reports need.

A record carries its scene (``layout``, the ``Layout.to_dict()`` of the draw) and the decimated
trajectory, so that a report can be rebuilt and an episode redrawn from ``episodes.jsonl`` alone.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path

from advtest.records import ADVERSARY_PARTIES, TERMINATIONS, EpisodeRecord  # noqa: F401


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
