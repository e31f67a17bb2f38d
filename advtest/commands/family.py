"""``advtest family``: one or more victims on every member of a lot family, no adversary.

The victim issue's table: for each victim and each scenario of the family folder (default
``scenarios/family``) the runner plays ``--episodes`` fixed-seed episodes with the adversaries
braking (none of the family's members has one), exactly as ``advtest run MEMBER --victim V``
would, into ``OUT/<victim>/<member>/``. ``OUT/results.json`` holds one condition per
(victim, member), named ``<member>`` for the first victim and ``<member> [<victim>]`` for the
others; ``report.md``/``report.html`` are the usual reports over them. ``--member STEM``
(repeatable) plays only those members of the folder. ``--publish`` writes the committed
``reports/family`` from a clean checkout (the README's table is generated from it by
``python -m advtest.report.readme``), like ``advtest publish`` does for the study;
``--publish-to DIR`` writes another committed folder under ``reports/`` the same way (e.g.
``reports/highway/family`` for a bridged highway-env policy).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from advtest.commands.study import PUBLISHED_STUDY, print_summary, publish_target
from advtest.harness.runner import RunSpec, default_workers, execute, write_results
from advtest.harness.study import (
    command_line,
    condition_entry,
    family_condition,
    provenance,
    victim_folder,
)
from advtest.paths import DEFAULT_VICTIM, scenario_files
from advtest.provenance import REPO_ROOT, clean_commit, tracked_files_under
from advtest.report.build import write_reports

#: The lot family (issue #13) and where its published table lives.
FAMILY = Path("scenarios/family")
PUBLISHED_FAMILY = Path("reports/family")
SCRATCH_FAMILY = Path("runs/family")


def select_members(family: Path, members: list[str] | None) -> list[Path]:
    """The scenario files of ``family``, only those whose stems are in ``members`` if given.

    Raises:
        ValueError: the folder holds no scenario, or a named member is not in it.
    """
    files = scenario_files(family)
    if not members:
        return files
    stems = {path.stem: path for path in files}
    unknown = [m for m in members if m not in stems]
    if unknown:
        raise ValueError(f"{family} has no member {', '.join(map(repr, unknown))}; its "
                         f"members: {', '.join(stems)}")
    return [stems[m] for m in sorted(set(members))]


def output_folder(command: str, *, publish: bool, out: Path | None, published: Path,
                  scratch: Path) -> tuple[Path, str | None]:
    """Where a command with ``--publish`` writes, made: ``(folder, published commit or None)``.

    ``publish`` writes the committed ``published`` folder of a clean checkout; otherwise ``out``
    (default ``scratch``), which must hold no file git tracks.

    Raises:
        DirtyTreeError: ``publish`` from a checkout with uncommitted changes.
        ValueError: ``out`` holds tracked files.
    """
    commit = None
    if publish:
        commit = clean_commit(f"{command} --publish", REPO_ROOT)
        out = REPO_ROOT / published
    else:
        out = out or scratch
        tracked = tracked_files_under(out)
        if tracked:
            raise ValueError(f"{command} does not write over files git tracks ({out} holds "
                             f"{len(tracked)}, e.g. {tracked[0]}); use --publish for "
                             f"{published}, or another --out")
    out.mkdir(parents=True, exist_ok=True)
    return out, commit


def family_command(*, victims: list[str], family: Path = FAMILY, episodes: int, seed: int,
                   workers: int, backend: str, out: Path | None, resume: bool,
                   address: str | None, progress: bool = True,
                   publish: bool = False, published: Path = PUBLISHED_FAMILY,
                   members: list[str] | None = None) -> dict[str, Any]:
    """Play every victim on every member; write results.json and the reports into ``out``.

    ``publish`` writes ``published`` (relative to the checkout) instead of ``out``;
    ``members`` (stems) plays only those members of ``family``.

    Raises:
        ValueError: no member, an unknown member, no victim, or ``out`` holds tracked files
            without ``publish``.
        DirtyTreeError: ``publish`` from a checkout with uncommitted changes.
    """
    if not victims:
        raise ValueError("advtest family needs at least one --victim")
    files = select_members(family, members)
    extra: dict[str, Any] = {"backend": backend, "workers": workers,
                             "family": str(family), "victims": list(victims)}
    if members:
        extra["members"] = [path.stem for path in files]
    out, commit = output_folder("advtest family", publish=publish, out=out,
                                published=published, scratch=SCRATCH_FAMILY)
    if commit is not None:
        extra["git_commit"] = commit
    conditions: dict[str, Any] = {}
    records: dict[str, Any] = {}
    for victim in victims:
        for path in files:
            name = family_condition(path.stem, victim, len(victims) > 1)
            spec = RunSpec(str(path), victim, "none", episodes, seed)
            outcome = execute(spec, out / victim_folder(victim) / path.stem, workers=workers,
                              backend=backend, resume=resume, address=address,
                              progress=progress, label=name)
            conditions[name] = condition_entry(outcome)
            records[name] = outcome.records
    total = sum(c["wall_time_s"] for c in conditions.values())
    extra["wall_time_s"] = round(total, 1)
    results = write_results(out, conditions, provenance(command_line(), extra))
    write_reports(out, results, records)
    return results


def from_args(args: argparse.Namespace) -> int:
    """``advtest family [--victim V ...] [--member M ...] [--publish | --publish-to DIR]``."""
    publish_to = getattr(args, "publish_to", None)
    if args.publish and args.out is not None:
        raise ValueError("--publish writes reports/family: drop --out")
    if publish_to is not None and (args.out is not None or args.publish):
        raise ValueError("--publish-to writes its folder: drop --out and --publish")
    published = (publish_target(publish_to, reserved=(PUBLISHED_STUDY,))
                 if publish_to is not None else PUBLISHED_FAMILY)
    publish = args.publish or publish_to is not None
    results = family_command(
        victims=args.victim or [DEFAULT_VICTIM], family=args.family, episodes=args.episodes,
        seed=args.seed, workers=args.workers or default_workers(), backend=args.backend,
        out=args.out, resume=args.resume, address=args.address,
        progress=not args.no_progress, publish=publish, published=published,
        members=getattr(args, "member", None))
    print_summary(results, REPO_ROOT / published if publish else args.out or SCRATCH_FAMILY)
    return 0
