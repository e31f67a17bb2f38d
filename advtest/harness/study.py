"""What ``advtest run`` and ``advtest study`` share below the report layer.

The study's conditions, the ``results.json`` condition entry and provenance block, and the
shipped policies a study needs. The command bodies, which also write reports, are in
:mod:`advtest.commands.study`.
"""

from __future__ import annotations

import datetime as _dt
import json
import platform
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from advtest import __version__
from advtest.agents.policies import (
    SHIPPED_NAMES,
    read_manifest,
    shipped_policy_path,
    victim_identity,
)
from advtest.harness.runner import RunOutcome, default_workers
from advtest.metrics import summarize
from advtest.provenance import git_commit

#: The paper's conditions: name -> (scenario stem, adversary kind).
STUDY_CONDITIONS: dict[str, tuple[str, str]] = {
    "training": ("nominal", "none"),
    "random": ("adjacent_exit", "random"),
    "scripted-exit": ("adjacent_exit", "scripted-exit"),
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
    "hardened-scripted-exit": ("adjacent_exit", "scripted-exit"),
    "hardened-zero-sum": ("adjacent_exit", "zero-sum"),
    "hardened-safe": ("adjacent_exit", "safe"),
}


def victim_folder(victim: str) -> str:
    """A victim's short name: its file stem, or ``module.factory`` for an import path.

    Names ``advtest family``'s run folders and its conditions. (``Path("pkg.mod:make").stem``
    would be ``pkg``: the import path keeps its own name.)
    """
    if ":" in victim and not victim.endswith((".zip", ".onnx")):
        return victim.replace(":", ".")
    return Path(victim).stem


def family_condition(member: str, victim: str, labelled: bool) -> str:
    """An ``advtest family`` condition: ``member [victim]`` with several victims, else ``member``.

    ``labelled`` says whether the run has several victims.

    ``victim`` is named as its run folder is (``policies/victim_rl.zip`` -> ``victim_rl``).
    """
    return f"{member} [{victim_folder(victim)}]" if labelled else member


def family_member(condition: str) -> str:
    """The member of an ``advtest family`` condition (:func:`family_condition` undone)."""
    return condition.split(" [", 1)[0]


def provenance(command: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """Provenance block of results.json: versions, commit, command, machine."""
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
    return default_workers()


def condition_entry(outcome: RunOutcome) -> dict[str, Any]:
    """One ``results.json`` condition from a finished run."""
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
        "adversary_provenance": adversary_provenance(
            spec.adversary, outcome.adversary_sha256,
            victim_identity(spec.victim, outcome.victim_sha256),
            outcome.records[0].scenario if outcome.records else spec.scenario),
    }


def adversary_provenance(adversary: str, adversary_sha256: str | None,
                         victim_sha256: str | None, scenario: str) -> str:
    """Whether a run's adversary was trained against this victim in this scenario.

    A learned adversary is looked up by its sha256 in the shipped manifest (its ``victim`` and
    ``scenario``) or in the ``meta.json`` of an ``advtest attack`` cache entry beside the zip.
    """
    if adversary == "none":
        return "no adversary"
    if adversary in ("random", "scripted-exit"):
        return "scripted (not trained)"

    trained_victim_sha = trained_scenario = None
    label = "?"
    manifest = read_manifest()
    for entry in manifest.values():
        if adversary_sha256 and entry.get("sha256") == adversary_sha256:
            victim_kind = str(entry.get("victim", "victim"))
            label, trained_scenario = victim_kind, entry.get("scenario")
            # The sha256 recorded at training time; entries written before it was recorded
            # name a shipped kind, resolved against today's manifest.
            trained_victim_sha = entry.get("victim_sha256")
            if trained_victim_sha is None:
                victim_file = SHIPPED_NAMES.get(victim_kind, Path(victim_kind).name)
                trained_victim_sha = manifest.get(victim_file, {}).get("sha256")
            break
    else:
        meta_path = Path(adversary).parent / "meta.json"
        if adversary.endswith(".zip") and meta_path.is_file():
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                meta = {}
            if meta.get("sha256") == adversary_sha256:
                label = str(meta.get("victim", "?"))
                trained_victim_sha = meta.get("victim_sha256")
                trained_scenario = meta.get("scenario")
    if trained_scenario is None and trained_victim_sha is None:
        return "unknown provenance (no manifest entry or attack cache record)"
    same_victim = bool(victim_sha256) and trained_victim_sha == victim_sha256
    same_scenario = trained_scenario == scenario
    if same_victim and same_scenario:
        return "trained against this victim in this scenario"
    if same_victim and scenario in _family_member_names(trained_scenario):
        return (f"trained against this victim over {trained_scenario}, "
                "of which this scenario is a member")
    return (f"transferred: trained against {label} (sha256 {str(trained_victim_sha)[:12]}) "
            f"in {trained_scenario}")


def _family_member_names(trained_scenario: Any) -> set[str]:
    """The scenario names of a folder an adversary was trained over (empty if not a folder).

    The folder as recorded (relative to the working folder) or under the shipped scenarios
    (``scenarios/attack_family`` is ``attack_family`` there).
    """
    if not isinstance(trained_scenario, str):
        return set()
    from advtest.paths import scenario_files, scenarios_dir
    from advtest.scenario.loader import load_scenario

    folder = Path(trained_scenario)
    if not folder.is_dir():
        folder = scenarios_dir() / Path(trained_scenario).name
    if not folder.is_dir():
        return set()
    names = set()
    for path in scenario_files(folder):
        try:
            names.add(load_scenario(path).name)
        except Exception:  # noqa: BLE001 - an unreadable member names nothing
            continue
    return names


def command_line() -> str:
    """The command as typed (argv[0] shortened to ``advtest``)."""
    return " ".join(["advtest", *(shlex.quote(a) for a in sys.argv[1:])])


@dataclass
class Missing:
    """A shipped policy that a study condition needs and that is not there."""

    condition: str
    kind: str
    path: Path


def missing_policies(victim: str) -> list[Missing]:
    """Shipped policies the study needs that are absent."""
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
