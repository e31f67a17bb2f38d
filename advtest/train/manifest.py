"""Writing MANIFEST.yaml entries for trained policies."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any

import yaml

from advtest import __version__
from advtest.agents.policies import MANIFEST, sha256_of
from advtest.provenance import DirtyTreeError, changed_files, head_commit

# policies_dir is looked up at call time (tests point it elsewhere); torch, stable-baselines3 and
# advtest.spaces (gymnasium) only when an entry records their versions.

#: What a training run itself writes into a checkout: not a change to the code that made it.
TRAINING_OUTPUTS = ("policies/", "reports/training/")


def git_commit() -> str:
    """HEAD, with ``-dirty`` if tracked files other than training outputs changed."""
    head = head_commit()
    if head is None:
        return "unknown"
    changed = [f for f in changed_files() if not f.startswith(TRAINING_OUTPUTS)]
    return head + ("-dirty" if changed else "")


def require_clean_for(out: Path, what: str) -> None:
    """Refuse to train a shipped policy from a checkout with uncommitted changes.

    A shipped policy is one written into the shipped policies folder: its manifest must name a
    commit that reproduces it.
    """
    from advtest.paths import policies_dir
    try:
        shipped = Path(out).resolve().parent == policies_dir().resolve()
    except OSError:
        shipped = False
    if shipped:
        # Outputs of earlier training runs (policies/, their curves) are not code changes.
        changed = [f for f in changed_files() if not f.startswith(TRAINING_OUTPUTS)]
        if changed:
            shown = ", ".join(changed[:5]) + (f" and {len(changed) - 5} more"
                                              if len(changed) > 5 else "")
            raise DirtyTreeError(f"{what} needs a clean git tree (a commit that reproduces it), "
                                 f"but tracked files have uncommitted changes: {shown}; commit "
                                 "or stash them first")


def write_manifest_entry(policy: Path, entry: dict[str, Any]) -> dict[str, Any]:
    """Add or replace ``policy``'s entry in the MANIFEST.yaml of its folder."""
    import stable_baselines3
    import torch

    from advtest.spaces import ENV_VERSION

    path = policy.parent / MANIFEST
    data = yaml.safe_load(path.read_text(encoding="utf-8")) if path.exists() else None
    data = data or {"policies": {}}
    full = {
        "sha256": sha256_of(policy),
        "algorithm": "PPO",
        "advtest_version": __version__,
        "stable_baselines3": str(stable_baselines3.__version__),
        "torch": str(torch.__version__),
        "commit": git_commit(),
        "env_version": ENV_VERSION,
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        **entry,
    }
    data["policies"][policy.name] = full
    # Entries whose file is gone describe nothing that ships: drop them.
    data["policies"] = {name: value for name, value in data["policies"].items()
                        if (policy.parent / name).exists()}
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return full
