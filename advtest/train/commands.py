"""CLI entry points of ``advtest train`` (kept thin: the work is in victim.py / adversary.py)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from advtest.envs import PARKING_ID


def _point_curve_at_published(summary: dict[str, Any], out: Path) -> Path:
    """Rewrite ``summary["curve"]`` (the run's work CSV) to the published one; return the former."""
    from advtest.train.curves import published_csv

    work_curve = Path(summary["curve"])
    summary["curve"] = str(published_csv(out.stem))
    return work_curve


def train_victim_command(config: Path, out: Path, init: Path | None = None,
                         progress: bool = True) -> int:
    """Train (or resume) the victim, save it to ``out`` and write its manifest entry."""
    from advtest.train.curves import DEFAULT_OUT
    from advtest.train.manifest import require_clean_for, write_manifest_entry
    from advtest.train.victim import train_victim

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
    from advtest.train.curves import publish_victim_curve

    publish_victim_curve(work_curve, DEFAULT_OUT, name=out.stem)
    evals = summary.get("eval_by_scenario") or {"nominal": summary["eval_nominal_1000"]}
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...); success over fixed-seed episodes:")
    for name, final in evals.items():
        print(f"  {name}: {final['success_rate']:.3f} of {final['episodes']}")
    return 0


def train_adversary_command(reward: str, config: Path, out: Path, *, init: Path | None,
                            victim: str, scenario: str, progress: bool = True) -> int:
    """Train (or resume) an adversary, save it to ``out`` and write its manifest entry."""
    from advtest.envs import ADVERSARIAL_ID
    from advtest.train.adversary import train_adversary
    from advtest.train.curves import DEFAULT_OUT
    from advtest.train.manifest import require_clean_for, write_manifest_entry

    require_clean_for(out, f"training {out}")
    summary = train_adversary(reward, config, out, init=init, victim=victim, scenario=scenario,
                              progress=progress)
    work_curve = _point_curve_at_published(summary, out)
    command = (f"advtest train adversary --reward {reward} --config {config} "
               f"--victim {victim} --scenario {scenario} --out {out}")
    if init is not None:
        command += f" --init {init}"
    entry = write_manifest_entry(out, {
        "role": "adversary", "reward": reward, "env_id": ADVERSARIAL_ID, "config": str(config),
        "command": command, "victim": victim, "scenario": scenario, **summary})
    from advtest.train.curves import publish_adversary_curve

    publish_adversary_curve(work_curve, DEFAULT_OUT, name=out.stem)
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...)")
    return 0


def harden_victim_command(init: Path | None, against: str, out: Path, *,
                          config: Path = Path("configs/hardening.yaml"),
                          progress: bool = True) -> int:
    """Fine-tune a victim against a mix of adversaries and the nominal scenario."""
    from advtest.train.curves import DEFAULT_OUT
    from advtest.train.hardening import harden_victim
    from advtest.train.manifest import require_clean_for, write_manifest_entry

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
    from advtest.train.curves import copy_curve_csv, publish_hardening_curve

    if summary.get("method") == "dagger":
        publish_hardening_curve(work_curve, DEFAULT_OUT, name=out.stem)
    else:  # the PPO run's curve has no figure of its own
        copy_curve_csv(work_curve, DEFAULT_OUT, out.stem)
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...)")
    return 0
