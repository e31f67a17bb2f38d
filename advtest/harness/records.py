"""Episode records: one JSON line per episode, the only input metrics and reports need.

A record carries its scene (``layout``, the ``Layout.to_dict()`` of the draw) and the decimated
trajectory, so that a report can be rebuilt and an episode redrawn from ``episodes.jsonl`` alone.
"""

from __future__ import annotations

import json
import shlex
from collections.abc import Iterable, Iterator
from dataclasses import MISSING
from pathlib import Path
from types import UnionType
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from advtest.fileio import open_regular
from advtest.records import (  # noqa: F401 - the contract lives on the ground floor
    ADVERSARY_PARTIES,
    OPTIONAL_FIELDS,
    TERMINATIONS,
    EpisodeRecord,
    Termination,
)

# The scenario layout (pydantic) only when a record's layout is rebuilt: reading records (the
# pytest plugin's gates, reports) stays light.


def run_command_line(scenario: str, *, victim: str, adversary: str, seed: int,
                     episodes: int | None = None, episode: int | None = None) -> str:
    """The ``advtest run`` command line of a run (``episodes``), or of one of its episodes."""
    words = ["advtest run", shlex.quote(scenario), "--victim", shlex.quote(victim),
             "--adversary", shlex.quote(adversary)]
    if episodes is not None:
        words += ["--episodes", str(episodes)]
    words += ["--seed", str(seed)]
    if episode is not None:
        words += ["--episode", str(episode)]
    return " ".join(words)


def replay_command(record: EpisodeRecord) -> str:
    """The exact ``advtest run`` command that replays this one episode."""
    return run_command_line(record.scenario_path, victim=record.victim,
                            adversary=record.adversary, seed=record.run_seed,
                            episode=record.episode)


def write_records(path: Path, records: Iterable[EpisodeRecord]) -> None:
    """Write records to ``path`` as JSON lines, replacing the file."""
    with path.open("w", encoding="utf-8") as handle:
        for record in records:
            handle.write(record.to_json() + "\n")


class RecordError(ValueError):
    """A line of an ``episodes.jsonl`` that is not a record; ``str()`` is ``file:line: why``."""


def read_records(path: Path) -> list[EpisodeRecord]:
    """Read every complete record of an ``episodes.jsonl``; a torn last line is dropped.

    Raises:
        RecordError: a complete line is not valid JSON or not a well-formed record.
        NotRegularFileError: ``path`` is a FIFO, a device or a folder.
    """
    return list(iter_records(path))


def iter_records(path: Path) -> Iterator[EpisodeRecord]:
    """Iterate over the complete records of an ``episodes.jsonl``, validating each line.

    A last line without its newline is a write that was interrupted: it is not a record and
    is skipped. Every other line must be a JSON object with the record's fields and types
    (unknown keys are allowed, for forward compatibility), else ``RecordError`` names the file
    and the line.
    """
    with open_regular(path) as raw:
        for number, line_bytes in enumerate(raw, start=1):
            if not line_bytes.endswith(b"\n"):
                break  # a write interrupted mid-line: not a record
            if not line_bytes.strip():
                continue
            yield parse_record_line(line_bytes, path, number)


def condition_record_files(folder: Path) -> list[tuple[str, Path]]:
    """``(condition, episodes.jsonl)`` for each condition folder of a study, in name order.

    A run folder (its own ``episodes.jsonl``, no condition folders) is one condition, named
    after the folder.
    """
    files = sorted(folder.glob("*/episodes.jsonl"))
    if files:
        return [(path.parent.name, path) for path in files]
    return [(folder.name, path) for path in sorted(folder.glob("episodes.jsonl"))]


def parse_record_line(line: bytes | str, path: Path | str = "<records>",
                      number: int = 1) -> EpisodeRecord:
    """One validated record from one JSONL line; ``RecordError`` locates what is wrong."""
    where = f"{path}:{number}"
    try:
        text = line.decode("utf-8") if isinstance(line, bytes) else line
        data = json.loads(text, parse_constant=_no_constant)
    except UnicodeDecodeError as exc:
        raise RecordError(f"{where}: not UTF-8 text (byte offset {exc.start})") from None
    except (ValueError, RecursionError) as exc:
        detail = " ".join(str(exc).split())[:120]
        raise RecordError(f"{where}: not valid JSON ({detail})") from None
    problem = record_problem(data)
    if problem is not None:
        raise RecordError(f"{where}: not an episode record: {problem}")
    return EpisodeRecord.from_dict(data)


def _no_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number (records are written without NaN or inf)")


def record_problem(data: Any) -> str | None:
    """Why ``data`` (a parsed JSON line) is not a record, or None if it is one."""
    if not isinstance(data, dict):
        return f"expected a JSON object, got {_json_kind(data)}"
    for name, fld in EpisodeRecord.__dataclass_fields__.items():
        if name not in data:
            if fld.default is MISSING and fld.default_factory is MISSING:
                return f"missing field {name!r}"
            continue
        problem = _type_problem(data[name], _FIELD_TYPES[name])
        if problem is not None:
            return f"field {name!r}: {problem}"
    for name, check in (("trajectory", _trajectory_problem), ("layout", _layout_problem)):
        problem = check(data.get(name) or {})
        if problem is not None:
            return f"field {name!r}: {problem}"
    return None


def _poses_problem(poses: Any) -> str | None:
    if not isinstance(poses, list):
        return f"poses: expected an array, got {_json_kind(poses)}"
    for pose in poses:
        if not (isinstance(pose, list) and len(pose) == 3 and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in pose)):
            return "a pose is not [x, y, heading] numbers"
    return None


def _trajectory_problem(trajectory: dict[str, Any]) -> str | None:
    """Why a non-empty trajectory is not ``{dt_s, victim: poses, adversaries: [poses]}``."""
    if not trajectory:
        return None  # slimmed records keep none
    dt = trajectory.get("dt_s")
    if not isinstance(dt, int | float) or isinstance(dt, bool) or not dt > 0:
        return "dt_s is not a positive number"
    problem = _poses_problem(trajectory.get("victim"))
    if problem is not None:
        return f"victim {problem}"
    adversaries = trajectory.get("adversaries", [])
    if not isinstance(adversaries, list):
        return "adversaries: expected an array"
    for poses in adversaries:
        problem = _poses_problem(poses)
        if problem is not None:
            return f"adversaries {problem}"
    return None


def _layout_problem(layout: dict[str, Any]) -> str | None:
    """Why a non-empty layout is not a ``Layout.to_dict()`` (the reports redraw it)."""
    if not layout:
        return None
    from advtest.scenario.layout import Layout

    try:
        Layout.from_dict(dict(layout))
    except Exception as exc:  # noqa: BLE001 - any malformed part of the scene
        return f"not a scene ({type(exc).__name__}: {' '.join(str(exc).split())[:80]})"
    return None


def _json_kind(value: Any) -> str:
    return {dict: "an object", list: "an array", str: "a string", bool: "a boolean",
            type(None): "null", int: "a number", float: "a number"}.get(type(value),
                                                                       type(value).__name__)


def _type_problem(value: Any, annotation: Any, depth: int = 0) -> str | None:
    """Why ``value`` does not have the (simple) type ``annotation``, or None."""
    origin = get_origin(annotation)
    if annotation is Any or depth > 8:
        return None
    if origin in (Union, UnionType):
        options = get_args(annotation)
        if any(_type_problem(value, option, depth + 1) is None for option in options):
            return None
        names = " or ".join("null" if o is type(None) else getattr(o, "__name__", str(o))
                            for o in options)
        return f"expected {names}, got {_json_kind(value)}"
    if origin is Literal:
        return None if value in get_args(annotation) else f"unexpected value {value!r}"[:80]
    if annotation is type(None):
        return None if value is None else f"expected null, got {_json_kind(value)}"
    if annotation is bool:
        return None if isinstance(value, bool) else f"expected a boolean, got {_json_kind(value)}"
    if annotation is int:
        ok = isinstance(value, int) and not isinstance(value, bool)
        return None if ok else f"expected an integer, got {_json_kind(value)}"
    if annotation is float:
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return None if ok else f"expected a number, got {_json_kind(value)}"
    if annotation is str:
        return None if isinstance(value, str) else f"expected a string, got {_json_kind(value)}"
    if origin is dict or annotation is dict:
        if not isinstance(value, dict):
            return f"expected an object, got {_json_kind(value)}"
        args = get_args(annotation)
        if len(args) == 2:
            for item in value.values():
                problem = _type_problem(item, args[1], depth + 1)
                if problem is not None:
                    return problem
        return None
    if origin is list or annotation is list:
        if not isinstance(value, list):
            return f"expected an array, got {_json_kind(value)}"
        args = get_args(annotation)
        if args:
            for item in value:
                problem = _type_problem(item, args[0], depth + 1)
                if problem is not None:
                    return problem
        return None
    return None  # a type this checker does not know: accepted as it is


_FIELD_TYPES = get_type_hints(EpisodeRecord)
