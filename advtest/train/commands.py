"""CLI entry points of ``advtest train`` (kept thin: the work is in victim.py / adversary.py)."""

from __future__ import annotations

from pathlib import Path

from advtest.envs import PARKING_ID


def train_victim_command(config: Path, out: Path, init: Path | None = None,
                         progress: bool = True) -> int:
    """Train (or resume) the victim, save it to ``out`` and write its manifest entry."""
    from advtest.train.manifest import write_manifest_entry
    from advtest.train.victim import train_victim

    summary = train_victim(config, out, init=init, progress=progress)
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
    print(f"saved {out} (sha256 {entry['sha256'][:12]}...), nominal success "
          f"{summary['eval_nominal_1000']['success_rate']:.3f} over 1000 episodes")
    return 0
