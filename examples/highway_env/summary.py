"""What the bridged highway-env policy's advtest episodes ended in, from their records.

    python examples/highway_env/summary.py --publish     # reports/highway/summary.{json,md}

Reads the episode records of the runs published under ``reports/highway/`` (each folder with a
``results.json``: ``advtest study --publish-to reports/highway/study``, ``advtest family
--publish-to reports/highway/family`` and ``.../unattacked``), and counts per condition how episodes ended and, for those ending in
a collision of the victim, what it hit first (a wall, a parked car, an adversary); and the
success rate by the number of parked cars next to the target (the goal observation sees none).
The records themselves are not committed (like the study's); this summary is.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from train_her_sac import REPO, log  # noqa: E402

PUBLISHED = REPO / "reports" / "highway"


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """Terminations, first victim contacts and success by parked-car count of one condition."""
    n = len(records)
    ends = Counter(r["termination"] for r in records)
    hits = Counter(r.get("victim_hit") or "none" for r in records
                   if r["termination"] == "victim_collision")
    by_parked: dict[str, dict[str, float]] = {}
    for count in sorted({len(r["layout"]["parked"]) for r in records}):
        group = [r for r in records if len(r["layout"]["parked"]) == count]
        by_parked[str(count)] = {"episodes": len(group),
                                 "success_rate": sum(r["success"] for r in group) / len(group)}
    return {"episodes": n, "success_rate": sum(r["success"] for r in records) / n,
            "terminations": dict(ends.most_common()),
            "victim_collision_first_hit": dict(hits.most_common()),
            "success_by_parked_cars": by_parked,
            "mean_steps": sum(r["steps"] for r in records) / n}


def read(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]


def identities(policy: Path) -> dict[str, str]:
    """The victim_sha256 that advtest records for ``policy`` bridged, per steering map."""
    import os

    from advtest.agents.policies import load_policy
    from advtest.bridges.highway import POLICY_ENV, STEERING_ENV, STEERING_MODES
    from advtest.envs.parking import action_space, victim_observation_space

    saved = {k: os.environ.get(k) for k in (POLICY_ENV, STEERING_ENV)}
    out = {}
    try:
        os.environ[POLICY_ENV] = str(policy)
        for mode in STEERING_MODES:
            os.environ[STEERING_ENV] = mode
            out[mode] = load_policy("advtest.bridges.highway:make_policy",
                                    victim_observation_space(), action_space()).sha256
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    return out


def collect(root: Path, policy: Path) -> dict[str, Any]:
    """``{condition: summary}`` over the published folders under ``root`` (``study``, ...).

    Every condition must have run ``policy`` (its victim_sha256 names the zip and the steering
    map, which the summary records).
    """
    known = {sha: mode for mode, sha in identities(policy).items()}
    conditions: dict[str, Any] = {}
    folders = sorted(p.parent for p in root.glob("*/results.json"))
    if not folders:
        raise SystemExit(f"{root} holds no published run (*/results.json): publish them first")
    for folder in folders:
        meta = json.loads((folder / "results.json").read_text(encoding="utf-8"))
        paths = sorted(folder.glob("*/episodes.jsonl")) + sorted(folder.glob("*/*/episodes.jsonl"))
        for path in paths:
            records = read(path)
            if not records:
                continue
            name = f"{folder.name}: {path.parent.name}"
            run = json.loads((path.parent / "run.json").read_text(encoding="utf-8"))
            if run.get("victim_sha256") not in known:
                raise SystemExit(f"{path.parent}: victim_sha256 {run.get('victim_sha256')} is "
                                 f"not {policy} through the bridge: rerun it")
            conditions[name] = {"scenario": records[0]["scenario"],
                                "adversary": records[0]["adversary"],
                                "steering": known[run["victim_sha256"]],
                                "git_commit": meta["provenance"].get("git_commit"),
                                **summarise(records)}
    return conditions


def markdown(data: dict[str, Any]) -> str:
    lines = ["# The bridged highway-env policy in advtest: how its episodes ended", "",
             f"From the episode records of the runs published under `reports/highway/`, all of "
             f"`{data['policy']}` (sha256 `{data['policy_sha256'][:12]}`, checked against each "
             f"run's victim_sha256) through `advtest.bridges.highway`; written by "
             f"`{data['command']}` at commit `{data['git_commit']}`. A collision is counted by "
             "what the victim hit first.", "",
             "| condition | scenario | adversary | steering | episodes | success | collisions: "
             "wall / parked car / adversary | timeouts | success with 0 / 1 / 2 parked cars |",
             "|---|---|---|---|---|---|---|---|---|"]
    for name, c in data["conditions"].items():
        ends, hits = c["terminations"], c["victim_collision_first_hit"]
        n = c["episodes"]
        share = " / ".join(f"{hits.get(k, 0) / n:.0%}" for k in ("wall", "environment",
                                                                 "adversary"))
        parked = " / ".join(
            f"{c['success_by_parked_cars'][k]['success_rate']:.0%} "
            f"(n={c['success_by_parked_cars'][k]['episodes']})"
            if k in c["success_by_parked_cars"] else "-" for k in ("0", "1", "2"))
        lines.append(f"| {name} | {c['scenario']} | {c['adversary']} | {c['steering']} | {n} | "
                     f"{c['success_rate']:.1%} | {share} | {ends.get('timeout', 0) / n:.0%} | "
                     f"{parked} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--root", type=Path, default=PUBLISHED)
    parser.add_argument("--policy", type=Path, default=Path("policies/highway_her_sac.zip"))
    parser.add_argument("--publish", action="store_true",
                        help="write reports/highway/summary.{json,md} (needs a clean tree)")
    args = parser.parse_args(argv)
    from advtest.provenance import clean_commit, git_commit

    commit = clean_commit("summary.py --publish", REPO) if args.publish else git_commit()
    from advtest.agents.policies import sha256_of

    data = {"command": " ".join(["python", "examples/highway_env/summary.py",
                                 *(argv if argv is not None else sys.argv[1:])]),
            "git_commit": commit, "policy": str(args.policy),
            "policy_sha256": sha256_of(args.policy),
            "conditions": collect(args.root, args.policy)}
    text = markdown(data)
    if args.publish:
        (PUBLISHED / "summary.json").write_text(json.dumps(data, indent=2) + "\n",
                                                encoding="utf-8")
        (PUBLISHED / "summary.md").write_text(text, encoding="utf-8")
        log(f"wrote {PUBLISHED / 'summary.json'} and {PUBLISHED / 'summary.md'}")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
