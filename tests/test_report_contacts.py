"""advtest.report.contacts: who was moving at a victim-adversary contact."""

from __future__ import annotations

import math

import pytest

from advtest.records import EpisodeRecord
from advtest.report.contacts import contact_rows, contacts_markdown, speeds_before_contact


def _record(i: int, victim_speed: float, adversary_speed: float, *, contact: bool = True,
            steps: int = 4, dt: float = 0.1) -> EpisodeRecord:
    # The victim drives east at victim_speed; the adversary north at adversary_speed; a second
    # adversary far away stands still and is not the one touched.
    victim = [[i * victim_speed * dt, 0.0, 0.0] for i in range(steps + 1)]
    touched = [[5.0, 3.0 + i * adversary_speed * dt, 1.57] for i in range(steps + 1)]
    far = [[50.0, 50.0, 0.0]] * (steps + 1)
    return EpisodeRecord(
        episode=i, seed=i, scenario="s", scenario_sha256="", scenario_path="s", run_seed=0,
        victim="v", adversary="a", alignment="front",
        termination="victim_collision" if contact else "success", success=not contact,
        steps=steps, duration_s=steps * dt, alignment_error_deg=1.0, position_error_m=0.1,
        reverse_changes=0, victim_hit="adversary" if contact else None,
        trajectory={"dt_s": dt, "victim": victim, "adversaries": [far, touched]})


def test_speeds_over_the_step_before_the_contact():
    assert speeds_before_contact(_record(0, 3.0, 0.0)) == pytest.approx((3.0, 0.0))
    assert speeds_before_contact(_record(0, 1.0, 2.0)) == pytest.approx((1.0, 2.0))
    # No contact with an adversary, or a decimated trajectory: nothing to say.
    assert speeds_before_contact(_record(0, 3.0, 0.0, contact=False)) is None
    short = _record(0, 3.0, 0.0)
    short.trajectory["victim"] = short.trajectory["victim"][::2]
    assert speeds_before_contact(short) is None


def test_table_counts_standing_adversaries(tmp_path):
    folder = tmp_path / "safe"
    folder.mkdir()
    records = [_record(0, 3.0, 0.0), _record(1, 3.0, 0.1), _record(2, 2.0, 1.5),
               _record(3, 3.0, 0.0, contact=False)]
    (folder / "episodes.jsonl").write_text("".join(r.to_json() + "\n" for r in records))
    [row] = contact_rows(tmp_path)
    assert (row.condition, row.episodes, row.contacts) == ("safe", 4, 3)
    assert row.victim_median_m_s == pytest.approx(3.0)
    assert row.adversary_median_m_s == pytest.approx(0.1)
    assert row.adversary_standing == pytest.approx(2 / 3) and row.victim_standing == 0.0
    assert "| safe | 4 | 3 | 3.00 | 0.10 | 66.7% | 0.0% |" in contacts_markdown(tmp_path)


def test_condition_without_contacts_and_empty_folder(tmp_path):
    folder = tmp_path / "training"
    folder.mkdir()
    (folder / "episodes.jsonl").write_text(_record(0, 3.0, 0.0, contact=False).to_json() + "\n")
    [row] = contact_rows(tmp_path)
    assert row.contacts == 0 and math.isnan(row.victim_median_m_s)
    assert "| training | 1 | 0 | — |" in contacts_markdown(tmp_path)
    assert "no episodes.jsonl" in contacts_markdown(tmp_path / "nothing")
