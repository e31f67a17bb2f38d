"""Reports that explain failures: verdict, taxonomy, factors, severity, replays, comparisons."""

from __future__ import annotations

import copy
import json
import math
import re
import time
from pathlib import Path

import pytest
from test_report import assert_tables_well_formed, make_record, make_results

from advtest.harness.records import write_records
from advtest.report.analysis import (
    episode_facts,
    factor_breakdown,
    severity_histogram,
    taxonomy,
    weakest_spots,
)
from advtest.report.build import _facts, rebuild_reports, write_reports
from advtest.report.plots import replay_svg

DT = 0.1


def _still(x: float, y: float, n: int, heading: float = 0.0) -> list[list[float]]:
    return [[x, y, heading] for _ in range(n)]


def _drive(x0: float, x1: float, n: int, y: float = 0.0) -> list[list[float]]:
    return [[x0 + (x1 - x0) * k / (n - 1), y, 0.0] for k in range(n)]


def _with(record, *, victim, adversary=None, termination=None, position_error=None,
          victim_hit=None):
    record = copy.deepcopy(record)
    record.trajectory = {"dt_s": DT, "victim": victim,
                         "adversaries": [adversary or _still(30.0, 3.0, len(victim))]}
    if termination:
        record.termination = termination
        record.success = termination == "success"
    if position_error is not None:
        record.position_error_m = position_error
    record.victim_hit = victim_hit
    return record


def cause_of(record) -> str | None:
    return episode_facts(record).cause


# --------------------------------------------------------------------------- taxonomy


def test_collisions_split_by_party_and_victim_motion():
    base = make_record(0, success=False)
    stopped = _with(base, victim=_drive(2, 6, 30) + _still(6, 0, 20),
                    adversary=_drive(12, 7, 50, y=0.5), victim_hit="adversary")
    moving = _with(base, victim=_drive(2, 8, 50), victim_hit="adversary")
    parked = _with(base, victim=_drive(2, 8, 50), victim_hit="environment")
    wall = _with(base, victim=_drive(2, 8, 50), victim_hit="wall")
    assert cause_of(stopped) == "hit_by_adversary_stopped"
    assert cause_of(moving) == "hit_adversary_moving"
    assert cause_of(parked) == "hit_parked_car"
    assert cause_of(wall) == "hit_wall"
    # Severity estimated from the trajectory: stopped victim, adversary at 5 m / 4.9 s.
    facts = episode_facts(stopped)
    assert facts.impact_estimated and facts.impact_speed_m_s == pytest.approx(5 / 4.9, rel=0.05)
    assert facts.victim_speed_end_m_s == pytest.approx(0.0)
    assert episode_facts(wall).impact_speed_m_s == pytest.approx(6 / 4.9, rel=0.05)
    assert facts.adversary_moved_m == pytest.approx(5.0)  # the adversary left its slot
    assert episode_facts(wall).adversary_moved_m == 0.0  # a parked car


def test_recorded_impact_speed_and_party_win_over_estimates():
    record = _with(make_record(0, success=False), victim=_drive(2, 8, 50), victim_hit="wall")
    record.victim_impact_speed_m_s = 0.42  # optional field of newer records
    record.victim_impact_with = "adversary"
    facts = episode_facts(record)
    assert facts.impact_speed_m_s == 0.42 and not facts.impact_estimated
    assert facts.cause == "hit_adversary_moving" and facts.impact_with == "adversary"


def test_timeouts_split_by_what_the_victim_did():
    base = make_record(0, success=False)
    n = 400  # 40 s; the last 20 s decide
    never = _with(base, victim=_still(2, 0, n), termination="timeout", position_error=8.0)
    approach = _drive(2, 7, 100)
    yielding = _with(base, victim=approach + _still(7, 0, n - 100), termination="timeout",
                     adversary=_still(12.15, 3.0, n), position_error=5.0)
    blocked = _with(base, victim=approach + _still(7, 0, n - 100), termination="timeout",
                    adversary=_still(9.45, 2.0, n), position_error=5.0)
    stalled = _with(base, victim=approach + _still(7, 0, n - 100), termination="timeout",
                    position_error=5.0)
    misaligned = _with(base, victim=approach + _still(7, 0, n - 100), termination="timeout",
                       position_error=0.4)
    # Forward 1 m, back 1 m, every 4 s: a victim shuffling in front of the slot.
    wiggle = [[8.0 + 0.05 * (k % 40 if k % 40 < 20 else 40 - k % 40), 4.0, 0.0]
              for k in range(n - 100)]
    oscillating = _with(base, victim=approach + wiggle, termination="timeout", position_error=1.5)
    wandering = _with(base, victim=_drive(2, 30, n), termination="timeout", position_error=12.0)
    assert cause_of(never) == "timeout_never_moved"
    assert cause_of(yielding) == "timeout_yielding"
    assert cause_of(blocked) == "timeout_blocked"
    assert cause_of(stalled) == "timeout_stalled"
    assert cause_of(misaligned) == "timeout_misaligned"
    assert cause_of(oscillating) == "timeout_oscillating"
    assert cause_of(wandering) == "timeout_wandering"
    assert episode_facts(never).impact_speed_m_s is None


def test_taxonomy_counts_intervals_and_examples_most_severe_first():
    base = make_record(0, success=False)
    records = []
    for i, speed in enumerate([1.0, 3.0, 2.0]):
        r = _with(base, victim=_drive(2, 8, 50), victim_hit="wall")
        r.episode, r.victim_impact_speed_m_s = i, speed
        records.append(r)
    records += [make_record(3 + i) for i in range(7)]
    rows = taxonomy([episode_facts(r) for r in records])
    assert [row.key for row in rows] == ["hit_wall"]
    wall = rows[0]
    assert (wall.rate.k, wall.rate.n, wall.share_of_failures) == (3, 10, 1.0)
    lo, hi = wall.rate.ci
    assert lo < 0.3 < hi
    assert wall.examples == [1, 2, 0]
    assert severity_histogram([episode_facts(r) for r in records]) == [
        (0.0, 0), (0.5, 0), (1.0, 1), (1.5, 0), (2.0, 1), (2.5, 0), (3.0, 1)]


# --------------------------------------------------------------------------- factors


def _south_row_fails(n: int = 40):
    """Records where every south-row target fails and every north-row one parks."""
    records = []
    for i in range(n):
        south = i % 2 == 1
        r = make_record(i, success=not south, alignment="front" if i % 4 < 2 else "rear",
                        scenario="two_rows", victim_hit="wall" if south else None)
        row = "south" if south else "north"
        r.layout["target_slot"]["row"] = row
        for adversary in r.layout["adversaries"]:
            adversary["slot"]["row"] = row
        r.layout["lot"]["slot_width_m"] = 2.5 + 0.5 * ((i * 7) % 10) / 9
        records.append(r)
    return records


def test_factor_breakdown_ranks_the_row_first_and_names_the_weak_spot():
    facts = [episode_facts(r) for r in _south_row_fails()]
    factors = factor_breakdown(facts)
    assert factors[0].name == "target row"
    levels = {lv.label: lv for lv in factors[0].levels}
    assert levels["south"].success.k == 0 and levels["north"].success.value == 1.0
    assert levels["south"].p_vs_rest < 1e-6
    widths = next(f for f in factors if f.name == "slot width (m)")
    # Ten widths, four episodes each: tertile bins labelled by their observed ranges.
    assert [lv.label for lv in widths.levels] == ["2.50–2.61", "2.67–2.78", "2.83–3.00"]
    assert [lv.n for lv in widths.levels] == [12, 12, 16]
    names = {f.name for f in factors}
    assert "aisle width (m)" not in names  # not drawn: constant in these records
    spot_factor, spot, significant = weakest_spots(factors)[0]
    assert (spot_factor.name, spot.label, significant) == ("target row", "south", True)


def test_weak_spots_of_small_noisy_levels_are_not_called_significant():
    records = _south_row_fails(40)
    for r in records:  # the row no longer matters: three scattered failures in 40
        r.layout["target_slot"]["row"] = "north"
        for adversary in r.layout["adversaries"]:
            adversary["slot"]["row"] = "north"
        r.success, r.termination = True, "success"
    for r in records[:3]:
        r.success, r.termination = False, "timeout"
        r.layout["victim_start"]["heading_rad"] = 0.5
    facts = [episode_facts(r) for r in records]
    spots = weakest_spots(factor_breakdown(facts))
    assert spots and not any(significant for _, _, significant in spots)


def test_verdict_comes_first_with_gates_causes_and_weak_spot(tmp_path):
    records = _south_row_fails()
    for r in records:
        r.scenario_path, r.adversary = "nominal", "none"
    results = make_results({"my-lot": records})
    results["conditions"]["my-lot"].update(scenario_path="nominal", adversary="none")
    write_reports(tmp_path, results, {"my-lot": records})
    html = (tmp_path / "report.html").read_text()
    first_screen = html.split('<h2 id="causes">')[0]
    assert '<h2 id="verdict">' in first_screen
    assert 'verdict-FAIL">FAIL' in first_screen  # nominal's success_rate >= 0.9 gate
    assert "<code>success_rate &gt;= 0.9</code>: <strong>violated</strong>" in first_screen
    assert "target row = south: 0.0% [0.0, 16.1] (n=20)" in first_screen
    assert 'href="#cause-00-my-lot-hit_wall">hit a wall</a>: 20' in first_screen
    md = (tmp_path / "report.md").read_text()
    assert md.index("## Verdict") < md.index("## Failure causes") < md.index("## Table 1")
    assert "| my-lot | FAIL<br>success\\_rate &gt;= 0.9: violated" in md or \
        "| my-lot | FAIL<br>success_rate" in md.replace("\\_", "_").replace("&gt;", ">")
    assert_tables_well_formed(md)


def test_conditions_without_gates_say_so(tmp_path):
    records = _south_row_fails(10)
    write_reports(tmp_path, make_results({"x": records}), {"x": records})
    html = (tmp_path / "report.html").read_text()
    verdict = html.split('<h2 id="causes">')[0]
    assert "no gates" in verdict
    assert "no expect: gates for adversary &#39;zero-sum&#39; in the scenario" in verdict


# --------------------------------------------------------------------------- gallery, replays


def test_slimmed_records_are_reread_from_disk_for_causes_and_replays(tmp_path):
    base = make_record(0, success=False)
    full = []
    for i in range(16):
        if i >= 12:
            r = make_record(i)
        elif i < 6:
            r = _with(base, victim=_still(2, 0, 300), termination="timeout", position_error=8)
        else:
            r = _with(base, victim=_drive(2, 8, 50), victim_hit="adversary")
        r.episode = i
        full.append(r)
    write_records(tmp_path / "episodes.jsonl", full)
    slim = []
    for r in full:
        s = copy.deepcopy(r)
        s.trajectory, s.layout = {}, {}
        slim.append(s)
    facts = _facts(slim, tmp_path / "episodes.jsonl")
    assert all("target row" in f.factors for f in facts)  # successes' layouts re-read too
    assert [f.cause for f in facts][:6] == ["timeout_never_moved"] * 6
    write_reports(tmp_path, make_results({"zero-sum": slim}), {"zero-sum": slim})
    html = (tmp_path / "report.html").read_text()
    assert "timeout: never moved" in html and "hit adversary while moving" in html
    assert html.count('class="replay"') >= 2
    assert 'id="replay-00-zero-sum-' in html
    # Gallery: the replay command replays with the run seed shown beside it.
    row = re.search(r'<tr id="ep-00-zero-sum-6".*?</tr>', html, re.S).group(0)
    cells = re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)
    assert cells[1] == "6" and cells[2] == "7" and cells[3] == str(full[6].seed)
    assert "--seed 7 --episode 6" in cells[-1]


def test_replay_is_a_self_playing_svg_with_the_contact_marked():
    base = make_record(0, success=False)
    record = _with(base, victim=_drive(2, 8, 50), adversary=_drive(12, 9, 50, y=1.0),
                   victim_hit="adversary")
    record.contacts = [{"t_s": 4.9, "a": "adversary", "b": "victim", "speed_m_s": 1.1,
                        "impulse": 3.0}]
    svg = replay_svg(record, caption='<b>"x"</b>')
    assert svg.startswith('<svg class="replay"') and svg.endswith("</svg>")
    assert svg.count("<animateTransform") == 4  # translate and rotate of two cars
    assert 'class="contact"' in svg and "contact at 4.9 s, 1.10 m/s" in svg
    assert "<b>" not in svg and "&lt;b&gt;" in svg
    long = _with(base, victim=_drive(2, 30, 1200), termination="timeout")
    assert "10.0× speed" in replay_svg(long, caption="long")
    with pytest.raises(ValueError, match="no layout or trajectory"):
        replay_svg(make_record(1, with_layout=False), caption="x")


# --------------------------------------------------------------------------- paper columns


def test_paper_columns_only_for_the_papers_scenario(tmp_path):
    paper = [make_record(i, success=i < 3, scenario="adjacent_exit") for i in range(6)]
    other = [make_record(i, success=i < 3, scenario="two_rows") for i in range(6)]
    for name, records, shown in (("paper", paper, True), ("other", other, False)):
        out = tmp_path / name
        write_reports(out, make_results({"zero-sum": records}), {"zero-sum": records})
        assert ("paper (CARLA)" in (out / "report.md").read_text()) is shown
        assert ("paper (CARLA)" in (out / "report.html").read_text()) is shown


# --------------------------------------------------------------------------- comparisons


def _run_dir(path: Path, records, **info) -> Path:
    path.mkdir(parents=True)
    write_records(path / "episodes.jsonl", records)
    results = make_results({"zero-sum": records})
    results["conditions"]["zero-sum"].update(info)
    (path / "results.json").write_text(json.dumps(results))
    return path


def test_compare_puts_victims_side_by_side_and_labels_the_difference(tmp_path, capsys):
    a = _run_dir(tmp_path / "victim-a", [make_record(i, success=i < 40) for i in range(100)],
                 victim="a.zip", victim_sha256="aa" * 32)
    b = _run_dir(tmp_path / "victim-b", [make_record(i, success=i < 80) for i in range(100)],
                 victim="b.zip", victim_sha256="bb" * 32)
    html = rebuild_reports([a, b], tmp_path / "cmp", compare_runs=True).read_text()
    section = html.split('<h2 id="compare">')[1].split('<h2 id="gallery">')[0]
    assert "victim-b against victim-a: victim: b.zip (sha bbbbbbbbbbbb) vs a.zip" in section
    assert 'class="warn"' in section
    row = re.search(r"<tr><td>Success rate</td>.*?</tr>", section, re.S).group(0)
    assert "40.0%" in row and "80.0%" in row and "+40.0 pp" in row and "sig-yes" in row
    assert "victim: b.zip (sha bbbbbbbbbbbb) vs a.zip" in capsys.readouterr().err
    md = (tmp_path / "cmp" / "report.md").read_text()
    assert "## Comparison of runs" in md and "These runs differ in setting" in md
    assert_tables_well_formed(md)
    with pytest.raises(ValueError, match="at least two"):
        rebuild_reports([a], tmp_path / "x", compare_runs=True)


def test_baseline_of_another_scenario_is_refused_and_another_victim_labelled(tmp_path, capsys):
    records = [make_record(i, success=i < 8) for i in range(10)]
    run = _run_dir(tmp_path / "run", records, victim="new.zip", victim_sha256="11" * 32)
    same = _run_dir(tmp_path / "base", records, victim="old.zip", victim_sha256="22" * 32)
    other = _run_dir(tmp_path / "other", records, scenario="two_rows",
                     scenario_sha256="cd" * 32)
    with pytest.raises(ValueError, match="not comparable .*scenario: adjacent-exit"):
        rebuild_reports([run], tmp_path / "o1", baseline_dir=other)
    html = rebuild_reports([run], tmp_path / "o2", baseline_dir=same).read_text()
    assert "Not the same setting as the baseline: victim: new.zip" in html
    assert "differs from the baseline in victim" in capsys.readouterr().err


# --------------------------------------------------------------------------- speed


def test_a_large_study_report_stays_fast(tmp_path):
    base = make_record(0, success=False)
    records = {}
    for c in range(4):
        rows = []
        for i in range(500):
            if i % 3 == 0:
                r = make_record(i)
            elif i % 3 == 1:
                r = _with(base, victim=_drive(2, 8, 50), victim_hit="adversary")
            else:
                r = _with(base, victim=_still(2, 0, 1200), termination="timeout",
                          position_error=8)
            r.episode = i
            rows.append(r)
        records[f"c{c}"] = rows
    start = time.perf_counter()
    write_reports(tmp_path, make_results(records), records)
    elapsed = time.perf_counter() - start
    assert elapsed < 20.0, elapsed
    size = (tmp_path / "report.html").stat().st_size
    assert size < 4_000_000, size
    assert not math.isnan(elapsed)
