"""T_block under every Ar_tgt definition, from a run or study folder's records.

``python -m advtest.report.sensitivity runs/study`` prints a Markdown table: per condition with
an adversary, the mean blocking steps per episode under each (area, rule) the records counted
(``block_time_by_rule``), beside the scenario's own definition (``block_time_steps``).
"""

from __future__ import annotations

import sys
from pathlib import Path

from advtest.harness.records import condition_record_files, iter_records


def sensitivity_rows(folder: Path) -> list[tuple[str, int, dict[str, float], float]]:
    """``(condition, episodes, {area/rule: mean steps}, mean of block_time_steps)``."""
    rows = []
    for name, path in condition_record_files(folder):
        records = list(iter_records(path))
        tracked = [r for r in records if r.block_time_by_rule]
        if not tracked:
            continue
        keys = list(tracked[0].block_time_by_rule or {})
        means = {k: sum((r.block_time_by_rule or {}).get(k, 0) for r in tracked) / len(tracked)
                 for k in keys}
        own = sum(r.block_time_steps for r in tracked) / len(tracked)
        rows.append((name, len(tracked), means, own))
    return rows


def sensitivity_markdown(folder: Path) -> str:
    """The table for ``folder``."""
    rows = sensitivity_rows(folder)
    if not rows:
        return f"no records with block_time_by_rule under {folder}\n"
    keys = list(rows[0][2])
    lines = ["| condition | episodes | " + " | ".join(keys) + " | scenario's own |",
             "|---|---|" + "---|" * len(keys) + "---|"]
    for name, n, means, own in rows:
        lines.append(f"| {name} | {n} | " + " | ".join(f"{means[k]:.2f}" for k in keys)
                     + f" | {own:.2f} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(sensitivity_markdown(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/study")), end="")
