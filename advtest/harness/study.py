"""``advtest run`` and ``advtest study``: runs, results.json and reports in one place."""

from __future__ import annotations

import datetime as _dt
import platform
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from advtest.harness.runner import RunOutcome, RunSpec, execute, write_results

#: The paper's conditions: name -> (scenario stem, adversary kind).
STUDY_CONDITIONS: dict[str, tuple[str, str]] = {
    "training": ("nominal", "none"),
    "random": ("adjacent_exit", "random"),
    "zero-sum": ("adjacent_exit", "zero-sum"),
    "safe": ("adjacent_exit", "safe"),
}
#: Beyond the paper: the ablation (a safe adversary trained from scratch), run when shipped.
ABLATION_CONDITIONS: dict[str, tuple[str, str]] = {
    "safe-scratch": ("adjacent_exit", "safe-scratch"),
}
#: Beyond the paper: the hardened victim (policies/victim_hardened.zip) in the same conditions,
#: run when it is shipped and the study uses the default victim.
HARDENED_CONDITIONS: dict[str, tuple[str, str]] = {
    "hardened-training": ("nominal", "none"),
    "hardened-random": ("adjacent_exit", "random"),
    "hardened-zero-sum": ("adjacent_exit", "zero-sum"),
    "hardened-safe": ("adjacent_exit", "safe"),
}


def provenance(command: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Provenance block of results.json: versions, commit, command, machine."""
    from advtest import __version__
    from advtest.train.manifest import git_commit

    block = {
        "advtest_version": __version__,
        "git_commit": git_commit(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command,
        "python": platform.python_version(),
        "machine": f"{platform.machine()} {platform.system()}, {_cores()} cores",
    }
    block.update(extra or {})
    return block


def _cores() -> int:
    from advtest.harness.runner import default_workers

    return default_workers()


def condition_entry(outcome: RunOutcome) -> dict[str, Any]:
    """One ``results.json`` condition from a finished run."""
    from advtest.metrics import summarize

    spec = outcome.spec
    return {
        "scenario": outcome.records[0].scenario if outcome.records else spec.scenario,
        "scenario_path": spec.scenario,
        "scenario_sha256": outcome.scenario_sha256,
        "victim": spec.victim,
        "victim_sha256": outcome.victim_sha256,
        "adversary": spec.adversary,
        "adversary_sha256": outcome.adversary_sha256,
        "episodes": len(outcome.records),
        "seed": spec.seed,
        "wall_time_s": round(outcome.wall_time_s, 2),
        "metrics": summarize(outcome.records),
    }


def command_line() -> str:
    """The command as typed (argv[0] shortened to ``advtest``)."""
    import shlex

    return " ".join(["advtest", *(shlex.quote(a) for a in sys.argv[1:])])


def run_command(scenario: str, *, victim: str, adversary: str, episodes: int, seed: int,
                workers: int, backend: str, out: Path, resume: bool, address: str | None,
                episode: int | None = None, progress: bool = True) -> dict[str, Any]:
    """``advtest run``: play, write episodes.jsonl, results.json, report.md and report.html."""
    from advtest.paths import resolve_scenario
    from advtest.report.build import write_reports

    # Keep what the user typed (a path, or a shipped stem): replay commands stay portable.
    resolve_scenario(scenario)
    scenario_path = scenario
    if episode is not None:
        # Replay one episode exactly: play its chunk (determinism is per chunk), keep it.
        return _replay(scenario_path, victim, adversary, seed, episode, out)
    spec = RunSpec(scenario_path, victim, adversary, episodes, seed)
    outcome = execute(spec, out, workers=workers, backend=backend, resume=resume,
                      address=address, progress=progress)
    condition = adversary if adversary not in ("none",) else "no adversary"
    results = write_results(out, {condition: condition_entry(outcome)},
                            provenance(command_line(), {"backend": backend, "workers": workers}))
    write_reports(out, results, {condition: outcome.records})
    return results


def _replay(scenario_path: str, victim: str, adversary: str, seed: int, episode: int,
            out: Path) -> dict[str, Any]:
    from dataclasses import asdict

    from advtest.harness.runner import CHUNK, _init_worker, play_chunk

    spec = RunSpec(scenario_path, victim, adversary, episodes=(episode // CHUNK + 1) * CHUNK,
                   seed=seed)
    _init_worker(spec)
    records = play_chunk((episode // CHUNK) * CHUNK)
    record = next(r for r in records if r["episode"] == episode)
    out.mkdir(parents=True, exist_ok=True)
    from advtest.harness.records import EpisodeRecord

    rec = EpisodeRecord.from_dict(record)
    (out / "replay.jsonl").write_text(rec.to_json() + "\n", encoding="utf-8")
    from advtest.report.figures import trajectory_figure, write_svg

    write_svg(trajectory_figure(rec, f"episode {episode}: {rec.termination}"),
              out / f"replay_{episode}.svg")
    print(f"episode {episode} (seed {rec.seed}): {rec.termination}, victim hit "
          f"{rec.victim_hit or '-'}, steps {rec.steps}; wrote {out / 'replay.jsonl'} and "
          f"{out / f'replay_{episode}.svg'}")
    return asdict(rec)


@dataclass
class Missing:
    """A shipped policy that a study condition needs and that is not there."""

    condition: str
    kind: str
    path: Path


def missing_policies(victim: str) -> list[Missing]:
    """Shipped policies the study needs that are absent."""
    from advtest.agents.policies import SHIPPED_NAMES, shipped_policy_path

    missing = []
    if victim in SHIPPED_NAMES or victim.endswith((".zip", ".onnx")):  # not module:factory
        path = Path(victim) if victim.endswith((".zip", ".onnx")) else shipped_policy_path(victim)
        if not path.exists():
            missing.append(Missing("all", victim, path))
    for name, (_, adversary) in STUDY_CONDITIONS.items():
        if adversary in ("zero-sum", "safe"):
            path = shipped_policy_path(adversary)
            if not path.exists():
                missing.append(Missing(name, adversary, path))
    return missing


def study_command(*, victim: str, episodes: int, seed: int, workers: int, backend: str,
                  out: Path, resume: bool, address: str | None, progress: bool = True,
                  notes: Path | None = None) -> dict[str, Any] | None:
    """``advtest study``: the paper's four conditions on the shipped defaults."""
    from advtest.report.build import write_reports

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
    from advtest.agents.policies import shipped_policy_path

    plan = [(name, scenario, adversary, victim)
            for name, (scenario, adversary) in STUDY_CONDITIONS.items()]
    plan += [(name, scenario, adversary, victim)
             for name, (scenario, adversary) in ABLATION_CONDITIONS.items()
             if shipped_policy_path(adversary).exists()]
    if victim == "victim" and shipped_policy_path("victim_hardened").exists():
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
                                    "wall_time_s": round(total, 1)}),
        combined)
    write_reports(out, results, records)
    return results
