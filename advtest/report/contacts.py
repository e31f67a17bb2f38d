"""Who was moving when the victim touched an adversary, from a run or study folder's records.

``python -m advtest.report.contacts runs/study`` prints a Markdown table: per condition, the
episodes that ended in a victim-adversary contact, and over the control step before the
contact (from the records' trajectories) the median speed of the victim and of the adversary
it touched, and how often that adversary was standing (below ``STANDING_M_S``). A victim that
drives at cruising speed into a standing car failed by its own motion; one hit while standing
did not.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from advtest.harness.records import condition_record_files, iter_records
from advtest.records import EpisodeRecord

#: Below this speed [m/s] a car counts as standing (the success criterion's speed bound).
STANDING_M_S = 0.3


@dataclass(frozen=True)
class ContactRow:
    """One condition's victim-adversary contacts."""

    condition: str
    episodes: int
    contacts: int
    victim_median_m_s: float
    adversary_median_m_s: float
    adversary_standing: float
    victim_standing: float


def speeds_before_contact(record: EpisodeRecord) -> tuple[float, float] | None:
    """(victim, nearest adversary) speed over the control step before the episode's end.

    None unless the episode ended in a contact with an adversary and its trajectory holds
    every step (not decimated: one pose per control step plus the start).
    """
    if record.termination != "victim_collision" or record.victim_hit != "adversary":
        return None
    traj = record.trajectory or {}
    victim = np.asarray(traj.get("victim") or [], dtype=float)
    adversaries = [np.asarray(a, dtype=float) for a in traj.get("adversaries") or []]
    dt = float(traj.get("dt_s") or 0.0)
    if dt <= 0 or len(victim) != record.steps + 1 or len(victim) < 3 or not adversaries:
        return None
    if any(len(a) != len(victim) for a in adversaries):
        return None

    def speed(path: np.ndarray) -> float:
        return math.hypot(*(path[-2, :2] - path[-3, :2])) / dt

    # The adversary touched: the one nearest the victim at the end.
    touched = min(adversaries, key=lambda a: math.hypot(*(a[-1, :2] - victim[-1, :2])))
    return speed(victim), speed(touched)


def contact_rows(folder: Path) -> list[ContactRow]:
    """A row per condition folder (or for ``folder`` itself) with records."""
    rows = []
    for name, path in condition_record_files(folder):
        episodes, pairs = 0, []
        for record in iter_records(path):
            episodes += 1
            pair = speeds_before_contact(record)
            if pair is not None:
                pairs.append(pair)
        if not pairs:
            rows.append(ContactRow(name, episodes, 0, math.nan, math.nan, math.nan, math.nan))
            continue
        v, a = np.array(pairs).T
        rows.append(ContactRow(name, episodes, len(pairs), float(np.median(v)),
                               float(np.median(a)), float(np.mean(a < STANDING_M_S)),
                               float(np.mean(v < STANDING_M_S))))
    return rows


def contacts_markdown(folder: Path) -> str:
    """The table for ``folder``."""
    rows = contact_rows(folder)
    if not rows:
        return f"no episodes.jsonl under {folder}\n"
    lines = ["| condition | episodes | ended in a contact with an adversary | victim speed "
             "(median, m/s) | adversary speed (median, m/s) | adversary standing | victim "
             "standing |", "|---|---:|---:|---:|---:|---:|---:|"]
    for r in rows:
        if not r.contacts:
            lines.append(f"| {r.condition} | {r.episodes} | 0 | — | — | — | — |")
            continue
        lines.append(f"| {r.condition} | {r.episodes} | {r.contacts} | "
                     f"{r.victim_median_m_s:.2f} | {r.adversary_median_m_s:.2f} | "
                     f"{r.adversary_standing:.1%} | {r.victim_standing:.1%} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(contacts_markdown(Path(sys.argv[1] if len(sys.argv) > 1 else "runs/study")), end="")
