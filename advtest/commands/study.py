"""``advtest run``, ``advtest study`` and ``advtest publish``: play, write results and reports.

``advtest study`` writes to a scratch folder (``runs/study`` by default) and refuses a folder
that holds files git tracks, so that it never rewrites the committed report. ``advtest publish``
is the one step that writes the committed ``reports/study``: it refuses a checkout with
uncommitted changes, includes ``docs/study_notes.md`` and records the clean commit.
``advtest study --victim V --publish-to reports/DIR`` does the same for another victim's study
(another committed folder under ``reports/``, never ``reports/study``).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from advtest.agents.policies import shipped_policy_path
from advtest.attack import attack, parse_trained
from advtest.fileio import check_regular
from advtest.harness.records import EpisodeRecord
from advtest.harness.runner import (
    CHUNK,
    RunSpec,
    _init_worker,
    default_workers,
    execute,
    out_lock,
    play_chunk,
    write_results,
)
from advtest.harness.study import (
    ABLATION_CONDITIONS,
    HARDENED_CONDITIONS,
    STUDY_CONDITIONS,
    command_line,
    condition_entry,
    missing_policies,
    provenance,
)
from advtest.paths import DEFAULT_VICTIM, resolve_scenario
from advtest.provenance import REPO_ROOT, clean_commit, tracked_files_under
from advtest.report.build import write_reports
from advtest.report.figures import trajectory_figure, write_svg

#: Where ``advtest study`` writes by default (ignored by git).
SCRATCH_STUDY = Path("runs/study")
#: What ``advtest publish`` writes and includes, relative to the checkout.
PUBLISHED_STUDY = Path("reports/study")
STUDY_NOTES = Path("docs/study_notes.md")


def run_command(scenario: str, *, victim: str, adversary: str, episodes: int, seed: int,
                workers: int, backend: str, out: Path, resume: bool, address: str | None,
                episode: int | None = None, progress: bool = True,
                label: str | None = None) -> dict[str, Any]:
    """``advtest run``: play, write episodes.jsonl, results.json, report.md and report.html.

    ``label`` names the condition in the results and reports (default the adversary as given;
    ``advtest run --adversary trained:zero-sum`` passes that spelling, not the cache path).
    """
    # Keep what the user typed (a path, or a shipped stem): replay commands stay portable.
    resolve_scenario(scenario)
    scenario_path = scenario
    if episode is not None:
        # Replay one episode exactly: play its chunk (determinism is per chunk), keep it.
        return _replay(scenario_path, victim, adversary, seed, episode, out)
    spec = RunSpec(scenario_path, victim, adversary, episodes, seed)
    outcome = execute(spec, out, workers=workers, backend=backend, resume=resume,
                      address=address, progress=progress)
    condition = label or (adversary if adversary not in ("none",) else "no adversary")
    results = write_results(out, {condition: condition_entry(outcome)},
                            provenance(command_line(), {"backend": backend, "workers": workers}))
    write_reports(out, results, {condition: outcome.records})
    return results


def _replay(scenario_path: str, victim: str, adversary: str, seed: int, episode: int,
            out: Path) -> dict[str, Any]:
    spec = RunSpec(scenario_path, victim, adversary, episodes=(episode // CHUNK + 1) * CHUNK,
                   seed=seed)
    _init_worker(spec)
    records = play_chunk((episode // CHUNK) * CHUNK)
    record = next(r for r in records if r["episode"] == episode)
    out.mkdir(parents=True, exist_ok=True)

    rec = EpisodeRecord.from_dict(record)
    (out / "replay.jsonl").write_text(rec.to_json() + "\n", encoding="utf-8")
    write_svg(trajectory_figure(rec, f"episode {episode}: {rec.termination}"),
              out / f"replay_{episode}.svg")
    print(f"episode {episode} (seed {rec.seed}): {rec.termination}, victim hit "
          f"{rec.victim_hit or '-'}, steps {rec.steps}; wrote {out / 'replay.jsonl'} and "
          f"{out / f'replay_{episode}.svg'}")
    return asdict(rec)


def study_command(*, victim: str, episodes: int, seed: int, workers: int, backend: str,
                  out: Path, resume: bool, address: str | None, progress: bool = True,
                  notes: Path | None = None, publish: bool = False,
                  extra_provenance: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """``advtest study``: the paper's four conditions on the shipped defaults.

    Args:
        victim: Victim kind or ``.zip``.
        episodes: Episodes per condition.
        seed: Run seed.
        workers: Worker processes.
        backend: ``local`` or ``ray``.
        out: Output folder. Without ``publish`` it must not hold files git tracks.
        resume: Continue an interrupted study in ``out``.
        address: Ray address.
        progress: Show progress bars.
        notes: Markdown to include in the report.
        publish: Allow writing over tracked files (``advtest publish`` only).
        extra_provenance: Entries that override the provenance block (the published commit).

    Returns:
        The results dict, or None when the victim policy is missing.

    Raises:
        ValueError: ``out`` holds tracked files and ``publish`` is not set.
    """
    if not publish:
        tracked = tracked_files_under(out)
        if tracked:
            raise ValueError(
                f"advtest study does not write over files git tracks ({out} holds "
                f"{len(tracked)}, e.g. {tracked[0]}): write to a scratch folder (default "
                f"{SCRATCH_STUDY}), or publish the committed report with `advtest publish`")
    missing = missing_policies(victim)
    if any(m.condition == "all" for m in missing):
        m = next(m for m in missing if m.condition == "all")
        print(f"advtest study: the victim policy is missing: {m.path}\n"
              "  train it first:  advtest train victim --config configs/victim.yaml "
              "--out policies/victim.zip\n  (or pass --victim PATH.zip, or --victim scripted "
              "to study the scripted parker)", file=sys.stderr)
        return None
    skipped = {m.condition: m for m in missing}
    for m in skipped.values():
        print(f"advtest study: skipping condition {m.condition!r}: shipped adversary "
              f"{m.path} is missing (train it: advtest train adversary --reward {m.kind} "
              f"--out {m.path})", file=sys.stderr)
    conditions: dict[str, Any] = {}
    records: dict[str, Any] = {}

    plan = [(name, scenario, adversary, victim)
            for name, (scenario, adversary) in STUDY_CONDITIONS.items()]
    plan += [(name, scenario, adversary, victim)
             for name, (scenario, adversary) in ABLATION_CONDITIONS.items()
             if shipped_policy_path(adversary).exists()]
    if victim == DEFAULT_VICTIM and shipped_policy_path("victim_hardened").exists():
        plan += [(name, scenario, adversary, "victim_hardened")
                 for name, (scenario, adversary) in HARDENED_CONDITIONS.items()]
    for name, scenario, adversary, condition_victim in plan:
        if name in skipped or name.removeprefix("hardened-") in skipped:
            continue
        spec = RunSpec(scenario, condition_victim, adversary, episodes, seed)
        folder = name
        outcome = execute(spec, out / folder, workers=workers, backend=backend, resume=resume,
                          address=address, progress=progress, label=name)
        conditions[name] = condition_entry(outcome)
        records[name] = outcome.records
    notes_text: str | None = None
    if skipped:
        notes_text = "Conditions not run because their shipped policy is missing: " + ", ".join(
            f"`{m.condition}` ({m.path.name})" for m in skipped.values()) + "."
    combined: str | None
    if notes is not None:
        text = Path(notes).read_text(encoding="utf-8")
        combined = (notes_text + "\n\n" if notes_text else "") + text
    else:
        combined = notes_text
    total = sum(c["wall_time_s"] for c in conditions.values())
    results = write_results(
        out, conditions,
        provenance(command_line(), {"backend": backend, "workers": workers,
                                    "wall_time_s": round(total, 1), **(extra_provenance or {})}),
        combined)
    write_reports(out, results, records)
    return results


def publish_command(*, episodes: int, seed: int, workers: int, backend: str,
                    address: str | None, progress: bool = True, resume: bool = False,
                    root: Path | None = None) -> dict[str, Any] | None:
    """``advtest publish``: the study on the shipped defaults, into the committed report.

    Runs :func:`study_command` with the shipped victim into ``reports/study`` of the checkout,
    with ``docs/study_notes.md`` as its notes, and records the checkout's commit.

    Raises:
        DirtyTreeError: Tracked files have uncommitted changes (checked before any episode).
        ValueError: Not in a git checkout, or the notes file is missing.
    """
    root = root or REPO_ROOT
    commit = clean_commit("advtest publish", root)
    if commit == "unknown":
        raise ValueError(f"advtest publish writes the committed report of a git checkout; "
                         f"{root} is not one")
    notes = root / STUDY_NOTES
    if not notes.is_file():
        raise ValueError(f"advtest publish includes {STUDY_NOTES}, which is missing in {root}")
    return study_command(victim=DEFAULT_VICTIM, episodes=episodes, seed=seed, workers=workers,
                         backend=backend, out=root / PUBLISHED_STUDY, resume=resume,
                         address=address, progress=progress, notes=notes, publish=True,
                         extra_provenance={"git_commit": commit})


def print_summary(results: dict, out: Path) -> None:
    """One line per condition (the headline metrics), then the files written."""
    for name, condition in results["conditions"].items():
        m = condition["metrics"]
        lo, hi = m["success_rate_ci95"]
        # Keys of advtest.metric_registry (docs/metrics.md); CR_V is the paper's adversary-victim
        # contact rate, "victim collisions" every collision of the victim (walls included).
        print(f"{name:>14}: success {m['success_rate']:.1%} [{lo:.1%}, {hi:.1%}]  "
              f"A_err {m['alignment_error_deg']:.2f} deg  N_rev {m['reverse_changes']:.2f}  "
              f"CR_V {m['adversary_victim_contact_rate']:.1%}  "
              f"victim collisions {m['victim_collision_rate']:.1%}  "
              f"T_block {m['block_time_steps']:.2f}  ({condition['episodes']} episodes)")
    print(f"wrote {out / 'results.json'}, {out / 'report.md'}, {out / 'report.html'}")


def run_from_args(args: argparse.Namespace) -> int:
    """``advtest run SCENARIO ...``: ``trained:<reward>`` resolved, ``--out`` locked."""
    adversary, label = args.adversary, None
    reward = parse_trained(adversary)
    if reward is not None:
        label = adversary  # the condition keeps the spelling; its records keep the path
        # An adversary trained against this victim in this scenario (cached).
        adversary = str(attack(args.scenario, args.victim, reward,
                               progress=not args.no_progress).path)
    with out_lock(args.out):  # reports included: a second run into --out fails at once
        results = run_command(
            args.scenario, victim=args.victim, adversary=adversary, episodes=args.episodes,
            seed=args.seed, workers=args.workers or default_workers(), backend=args.backend,
            out=args.out, resume=args.resume, address=args.address, episode=args.episode,
            progress=not args.no_progress, label=label)
    if args.episode is None:
        print_summary(results, args.out)
    return 0


def publish_target(folder: Path, *, reserved: tuple[Path, ...] = ()) -> Path:
    """``folder`` checked as a ``--publish-to`` target: a folder under the checkout's ``reports/``.

    Returns it relative to the checkout. ``reserved`` folders belong to another command
    (``reports/study`` is ``advtest publish``'s).

    Raises:
        ValueError: ``folder`` is outside ``reports/``, is ``reports/`` itself, or is reserved.
    """
    reports = (REPO_ROOT / "reports").resolve()
    target = (folder if folder.is_absolute() else Path.cwd() / folder).resolve()
    if target == reports or reports not in target.parents:
        raise ValueError(f"--publish-to must name a folder under {reports} (a committed "
                         f"report), got {folder}")
    relative = target.relative_to(REPO_ROOT.resolve())
    for other in reserved:
        if relative == other or other in relative.parents:
            raise ValueError(f"--publish-to {folder}: {other} is written by another command")
    return relative


def study_from_args(args: argparse.Namespace) -> int:
    """``advtest study ...``: 1 when the victim policy is missing."""
    if args.notes is not None:
        check_regular(args.notes)  # a FIFO would block the study's end; OSError: 1 line
    out, publish, extra = args.out, False, None
    publish_to = getattr(args, "publish_to", None)
    if publish_to is not None:
        if args.out != SCRATCH_STUDY:
            raise ValueError("--publish-to writes its folder: drop --out")
        out = REPO_ROOT / publish_target(publish_to, reserved=(PUBLISHED_STUDY,))
        commit = clean_commit("advtest study --publish-to", REPO_ROOT)
        publish, extra = True, {"git_commit": commit}
    with out_lock(out):
        results = study_command(
            victim=args.victim, episodes=args.episodes, seed=args.seed,
            workers=args.workers or default_workers(), backend=args.backend, out=out,
            resume=args.resume, address=args.address, progress=not args.no_progress,
            notes=args.notes, publish=publish, extra_provenance=extra)
    if results is None:
        return 1
    print_summary(results, out)
    return 0


def publish_from_args(args: argparse.Namespace) -> int:
    """``advtest publish ...``: 1 when the victim policy is missing."""
    results = publish_command(
        episodes=args.episodes, seed=args.seed, workers=args.workers or default_workers(),
        backend=args.backend, address=args.address, progress=not args.no_progress,
        resume=args.resume)
    if results is None:
        return 1
    print_summary(results, REPO_ROOT / PUBLISHED_STUDY)
    return 0
