"""``advtest train victim|adversary`` and ``advtest harden``: train, save, record, publish.

Kept thin: the work is in ``advtest.train`` (victim.py, adversary.py, hardening.py); these
commands resolve the default configs, refuse to overwrite tracked files, write the manifest
entry and publish the training curves. Default configs come from the package
(``advtest.paths``): ./configs/ in a checkout, the wheel's shipped copies elsewhere.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from advtest.attack import victim_sha256
from advtest.envs import ADVERSARIAL_ID, PARKING_ID
from advtest.paths import policies_dir, resolve_config
from advtest.train import curves  # curves.DEFAULT_OUT read at call time (tests point it away)
from advtest.train.adversary import train_adversary
from advtest.train.curves import (
    copy_curve_csv,
    publish_adversary_curve,
    publish_hardening_curve,
    publish_victim_curve,
    published_csv,
)
from advtest.train.hardening import DEFAULT_CONFIG, ROUNDS_CONFIG, harden_rounds, harden_victim
from advtest.train.manifest import require_clean_for, write_manifest_entry
from advtest.train.victim import train_victim


def curve_dir(out: Path) -> Path:
    """Where a training run's curve files go.

    ``reports/training`` for a shipped policy (an ``--out`` in the checkout's ``policies/``),
    else beside ``--out``, so that training a policy of one's own writes nothing outside
    ``--out``'s folder.
    """
    if out.resolve().parent == policies_dir().resolve():
        return curves.DEFAULT_OUT
    return out.parent


def _point_curve_at_published(summary: dict[str, Any], out: Path) -> Path:
    """Rewrite ``summary["curve"]`` (the run's work CSV) to the published one; return the former."""
    work_curve = Path(summary["curve"])
    summary["curve"] = str(published_csv(out.stem, curve_dir(out)))
    return work_curve


def train_victim_command(config: Path, out: Path, init: Path | None = None,
                         progress: bool = True) -> int:
    """Train (or resume) the victim, save it to ``out`` and write its manifest entry."""
    require_clean_for(out, f"training {out}")
    summary = train_victim(config, out, init=init, progress=progress)
    work_curve = _point_curve_at_published(summary, out)
    command = f"advtest train victim --config {config} --out {out}"
    if init is not None:
        command += f" --init {init}"
    entry = write_manifest_entry(out, {
        "role": "victim",
        "env_id": PARKING_ID,
        "config": str(config),
        "command": command,
        **summary,
    })
    publish_victim_curve(work_curve, curve_dir(out), name=out.stem,
                         scenarios=len(summary.get("scenarios") or [None]))
    evals = summary.get("eval_by_scenario") or {"nominal": summary["eval_nominal_1000"]}
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...); success over fixed-seed episodes:")
    for name, final in evals.items():
        print(f"  {name}: {final['success_rate']:.3f} of {final['episodes']}")
    return 0


def train_adversary_command(reward: str, config: Path, out: Path, *, init: Path | None,
                            victim: str, scenario: str, progress: bool = True) -> int:
    """Train (or resume) an adversary, save it to ``out`` and write its manifest entry."""
    require_clean_for(out, f"training {out}")
    trained_against = victim_sha256(victim)  # before training: the weights it is trained against
    summary = train_adversary(reward, config, out, init=init, victim=victim, scenario=scenario,
                              progress=progress)
    work_curve = _point_curve_at_published(summary, out)
    command = (f"advtest train adversary --reward {reward} --config {config} "
               f"--victim {victim} --scenario {scenario} --out {out}")
    if init is not None:
        command += f" --init {init}"
    entry = write_manifest_entry(out, {
        "role": "adversary", "reward": reward, "env_id": ADVERSARIAL_ID, "config": str(config),
        "command": command, "victim": victim, "victim_sha256": trained_against,
        "scenario": scenario, **summary})
    kept = (summary.get("kept_checkpoint") or {}).get("env_steps")
    publish_adversary_curve(work_curve, curve_dir(out), name=out.stem,
                            kept_steps=int(kept) if kept is not None else None)
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...)")
    return 0


def harden_victim_command(init: Path | None, against: str, out: Path, *,
                          config: Path = DEFAULT_CONFIG,
                          progress: bool = True) -> int:
    """Fine-tune a victim against a mix of adversaries and the nominal scenario."""
    require_clean_for(out, f"training {out}")
    init = init or Path("policies/victim.zip")
    summary = harden_victim(init, [k.strip() for k in against.split(",") if k.strip()], out,
                            config=config, progress=progress)
    work_curve = _point_curve_at_published(summary, out)
    entry = write_manifest_entry(out, {
        "role": "victim", "env_id": PARKING_ID,
        "command": f"advtest train victim --init {init} --against {against} --config {config} "
                   f"--out {out}",
        **summary})
    if summary.get("method") == "dagger":
        publish_hardening_curve(work_curve, curve_dir(out), name=out.stem)
    else:  # the PPO run's curve has no figure of its own
        copy_curve_csv(work_curve, curve_dir(out), out.stem)
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...)")
    return 0


def harden_rounds_command(rounds: int, victim: Path, out: Path, *, progress: bool = True,
                          config: Path = ROUNDS_CONFIG) -> int:
    """``advtest harden``: rounds of fresh adversary, then victim fine-tuning; a report."""
    report = harden_rounds(rounds, victim, out, progress=progress, config=config)
    print(f"wrote {report}")
    return 0


def train_from_args(args: argparse.Namespace) -> int:
    """``advtest train victim [--against KINDS] ...`` and ``advtest train adversary ...``."""
    if args.role == "victim":
        if args.against:
            return harden_victim_command(
                args.init, args.against, args.out,
                config=resolve_config(args.config or "configs/hardening.yaml"),
                progress=not args.no_progress)
        return train_victim_command(resolve_config(args.config or "configs/victim.yaml"),
                                    args.out, init=args.init, progress=not args.no_progress)
    config = resolve_config(
        args.config or f"configs/adversary_{args.reward.replace('-', '_')}.yaml")
    return train_adversary_command(args.reward, config, args.out, init=args.init,
                                   victim=args.victim, scenario=args.scenario,
                                   progress=not args.no_progress)


def harden_from_args(args: argparse.Namespace) -> int:
    """``advtest harden [--rounds N] ...``."""
    return harden_rounds_command(args.rounds, args.victim, args.out,
                                 config=resolve_config(args.config),
                                 progress=not args.no_progress)
