"""Report rendering, escaping, figures and rebuilding from records."""

from __future__ import annotations

import json
import math
import re
import time
from pathlib import Path

import pytest

from advtest.harness.records import EpisodeRecord, replay_command, write_records
from advtest.metrics import summarize
from advtest.report.build import notes_to_html, rebuild_reports, write_reports
from advtest.report.figures import (
    draw_layout,
    layout_figure_svg,
    show_figure,
    training_curve_figure,
    trajectory_figure,
    write_training_curve,
)
from advtest.scenario.layout import (
    AdversaryStart,
    Box,
    Layout,
    Lot,
    Pose,
    Slot,
)

SLOT_W, SLOT_D, AISLE_W, SLOTS = 2.7, 5.5, 7.0, 8


def make_layout(
    scenario: str = "adjacent-exit", seed: int = 0, target_index: int = 3, alignment: str = "front"
) -> Layout:
    """A north row of slots along an aisle, target, one parked car, one adversary."""
    y_slot = AISLE_W / 2 + SLOT_D / 2
    slots = tuple(
        Slot("north", i, SLOT_W * (i + 0.5), y_slot, math.pi / 2, SLOT_W, SLOT_D)
        for i in range(SLOTS)
    )
    length = SLOT_W * SLOTS
    ymin, ymax = -AISLE_W / 2 - 0.3, AISLE_W / 2 + SLOT_D + 0.3
    walls = (
        Box(length / 2, ymin + 0.15, length + 0.6, 0.3),
        Box(length / 2, ymax - 0.15, length + 0.6, 0.3),
        Box(-0.15, (ymin + ymax) / 2, 0.3, ymax - ymin, 0.0),
        Box(length + 0.15, (ymin + ymax) / 2, 0.3, ymax - ymin, 0.0),
    )
    target = slots[target_index]
    heading = math.pi / 2 if alignment == "front" else -math.pi / 2
    adv_slot = slots[target_index + 1]
    return Layout(
        scenario=scenario,
        seed=seed,
        lot=Lot(SLOT_W, SLOT_D, AISLE_W, slots, walls, (-0.3, ymin, length + 0.3, ymax)),
        target_slot=target,
        alignment=alignment,  # type: ignore[arg-type]
        target_pose=Pose(target.x_m, target.y_m, heading),
        block_area=Box(
            target.x_m, (ymax - 0.3 + -AISLE_W / 2) / 2, SLOT_D + AISLE_W, SLOT_W, math.pi / 2
        ),
        parked=(Pose(slots[target_index - 1].x_m, y_slot, math.pi / 2),),
        adversaries=(
            AdversaryStart(
                slot=adv_slot, facing="in", pose=Pose(adv_slot.x_m, y_slot, math.pi / 2)
            ),
        ),
        victim_start=Pose(2.0, 0.0, 0.0),
    )


def make_record(
    episode: int,
    *,
    success: bool = True,
    termination: str | None = None,
    adversary: str = "zero-sum",
    scenario: str = "adjacent-exit",
    alignment: str = "front",
    collisions: dict[str, int] | None = None,
    victim_hit: str | None = None,
    with_layout: bool = True,
) -> EpisodeRecord:
    layout = make_layout(scenario, seed=episode, alignment=alignment)
    t = layout.target_pose
    victim = [[2.0 + (t.x_m - 2.0) * k / 10, t.y_m * (k / 10) ** 2, 0.15 * k] for k in range(11)]
    a = layout.adversaries[0].pose
    adv = [[a.x_m, a.y_m - 0.4 * k, a.heading_rad] for k in range(11)]
    return EpisodeRecord(
        episode=episode,
        seed=1000 + episode,
        scenario=scenario,
        scenario_sha256="ab" * 32,
        scenario_path=f"scenarios/{scenario}.yaml",
        run_seed=7,
        victim="policies/victim.zip",
        adversary=adversary,
        alignment=alignment,
        termination=termination or ("success" if success else "victim_collision"),
        success=success,
        steps=100,
        duration_s=10.0,
        alignment_error_deg=3.0 if success else 40.0,
        position_error_m=0.2,
        reverse_changes=1 if success else 3,
        adversary_collisions=collisions or {"victim": 0, "environment": 0, "wall": 0},
        victim_hit=victim_hit,
        block_time_steps=0 if success else 5,
        min_distance_av_m=2.0,
        trajectory={"dt_s": 0.1, "victim": victim, "adversaries": [adv]},
        layout=layout.to_dict() if with_layout else {},
    )


def make_condition(
    n: int, successes: int, adversary: str = "zero-sum", **kwargs
) -> list[EpisodeRecord]:
    return [
        make_record(
            i,
            success=i < successes,
            adversary=adversary,
            alignment="front" if i % 2 == 0 else "rear",
            collisions=None if i < successes else {"victim": 1, "environment": 1, "wall": 0},
            victim_hit=None if i < successes else "adversary",
            **kwargs,
        )
        for i in range(n)
    ]


def make_results(records_by_condition: dict[str, list[EpisodeRecord]], **extra) -> dict:
    conditions = {}
    for name, records in records_by_condition.items():
        conditions[name] = {
            "scenario": records[0].scenario,
            "scenario_sha256": records[0].scenario_sha256,
            "victim": records[0].victim,
            "victim_sha256": "cd" * 32,
            "adversary": records[0].adversary,
            "adversary_sha256": None,
            "episodes": len(records),
            "seed": 7,
            "wall_time_s": 12.5,
            "metrics": summarize(records),
        }
    return {
        "conditions": conditions,
        "provenance": {
            "advtest_version": "0.1.0",
            "git_commit": "deadbeef",
            "created": "2026-01-01T00:00:00+00:00",
            "command": "advtest study --episodes 10",
        },
        **extra,
    }


def assert_tables_well_formed(md: str) -> None:
    """Every row of every Markdown table has as many (unescaped) cells as its header."""
    table: list[str] = []
    for line in md.splitlines() + [""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            counts = {len(re.findall(r"(?<!\\)\|", row)) for row in table}
            assert len(counts) == 1, table
            assert re.fullmatch(r"\|(-+:?\|)+", table[1]), table[1]
            table = []


STUDY = {
    "training": ("none", 10, 9),
    "random": ("random", 10, 9),
    "zero-sum": ("zero-sum", 10, 2),
    "safe": ("safe", 10, 4),
}


@pytest.fixture(scope="module")
def study_records() -> dict[str, list[EpisodeRecord]]:
    return {name: make_condition(n, k, adversary=adv,
                                 scenario="nominal" if adv == "none" else "adjacent_exit")
            for name, (adv, n, k) in STUDY.items()}


@pytest.fixture(scope="module")
def study_report(tmp_path_factory, study_records) -> Path:
    out = tmp_path_factory.mktemp("study")
    write_reports(
        out, make_results(study_records, notes="Seeds **fixed**; see `README`."), study_records
    )
    return out


# --------------------------------------------------------------------------- figures


def test_layout_round_trip_of_the_test_layout():
    layout = make_layout()
    assert Layout.from_dict(json.loads(json.dumps(layout.to_dict()))) == layout


def test_trajectory_figure_is_inline_svg(study_records):
    svg = trajectory_figure(study_records["zero-sum"][5], "zero-sum: episode 5")
    assert svg.startswith("<svg")
    assert "<?xml" not in svg and "<metadata" not in svg and "DOCTYPE" not in svg
    assert "zero-sum: episode 5" in svg


def test_trajectory_figure_accepts_dicts_and_lists(study_records):
    from dataclasses import asdict

    records = study_records["safe"][:3]
    assert trajectory_figure([asdict(r) for r in records], "three").startswith("<svg")
    with pytest.raises(ValueError, match="no layout"):
        trajectory_figure(make_record(0, with_layout=False), "x")


def test_svg_ids_are_unique_across_figures(study_records):
    a = trajectory_figure(study_records["safe"][0], "a")
    b = trajectory_figure(study_records["safe"][0], "b")
    ids_a = set(re.findall(r'\bid="([^"]+)"', a))
    ids_b = set(re.findall(r'\bid="([^"]+)"', b))
    assert ids_a and not ids_a & ids_b
    for ref in re.findall(r'href="#([^"]+)"', a):
        assert ref in ids_a


def test_figure_text_is_escaped_and_not_mathtext():
    svg = layout_figure_svg(make_layout(scenario="<script>alert(1)</script> $x$"))
    assert "<script>" not in svg
    assert "&lt;script&gt;" in svg


def test_show_figure_writes_svg_and_png(tmp_path):
    layout = make_layout()
    svg_path = show_figure(layout, tmp_path / "lot.svg")
    png_path = show_figure(layout, tmp_path / "lot.PNG")
    assert svg_path.read_text().lstrip().startswith("<?xml")
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match=r"\.svg or \.png"):
        show_figure(layout, tmp_path / "lot.jpg")
    assert not (tmp_path / "lot.jpg").exists()


def test_draw_layout_sets_equal_aspect_metres():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    layout = make_layout()
    draw_layout(ax, layout)
    assert ax.get_aspect() == 1.0
    xmin, _, xmax, _ = layout.lot.bounds_m
    lo, hi = ax.get_xlim()
    assert lo < xmin and hi > xmax
    assert len(ax.patches) > len(layout.lot.slots) + len(layout.lot.walls)


def test_training_curve_forms(tmp_path):
    tuples = [(0, 0.0), (1000, 0.2, 0.3, 0.1), (2000, 0.5, {"front": 0.7, "rear": 0.3})]
    dicts = [
        {
            "env_steps": 3000,
            "success_rate": 0.6,
            "by_alignment": {"front": {"success_rate": 0.8}, "rear": {"success_rate": 0.4}},
        }
    ]
    assert training_curve_figure(tuples + dicts).startswith("<svg")
    assert write_training_curve(tuples, tmp_path / "curve.png").stat().st_size > 1000
    with pytest.raises(ValueError):
        write_training_curve(tuples, tmp_path / "curve.pdf")
    with pytest.raises(ValueError):
        training_curve_figure([])


def test_training_curve_marks_the_kept_checkpoint(tmp_path):
    points = [(0, 0.9), (1000, 0.4), (2000, 0.7)]
    marked = write_training_curve(points, tmp_path / "kept.svg", kept_steps=1000).read_text()
    plain = write_training_curve(points, tmp_path / "plain.svg").read_text()
    assert "kept checkpoint (1,000 steps)" in marked and "kept checkpoint" not in plain


# --------------------------------------------------------------------------- reports


def test_report_files_and_figures(study_report):
    html = (study_report / "report.html").read_text()
    md = (study_report / "report.md").read_text()
    figures = sorted((study_report / "figures").glob("*.svg"))
    # one success and up to three failures per condition
    assert len(figures) == 2 + 2 + 4 + 4  # training and random fail once
    for fig in figures:
        assert f"](figures/{fig.name})" in md
    assert html.count("<figure><svg") == len(figures)  # the static figures, inlined
    assert "<figcaption>" in html


def test_html_is_self_contained(study_report):
    html = (study_report / "report.html").read_text()
    assert not re.search(r"\bsrc\s*=", html, re.I)
    assert not re.search(r"href\s*=\s*[\"']?(https?:)?//", html, re.I)
    assert "<link" not in html and "@import" not in html
    assert html.count("<script") == 1 and "<script>" in html  # one inline script, no src
    assert not re.search(r"\b(fetch|XMLHttpRequest|import\s*\()", html)
    assert not re.search(r"url\((?!#)", html)


def test_tables_show_paper_columns_for_study_conditions(study_report):
    md = (study_report / "report.md").read_text()
    html = (study_report / "report.html").read_text()
    assert "paper (CARLA)" in md and "paper (CARLA)" in html
    assert "| `abababababab` |" in md  # sha256 cells are code spans, not escaped backticks
    table1 = md.split("## Table 1")[1].split("## Table 2")[0]
    row = next(line for line in table1.splitlines() if line.startswith("| zero-sum |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[1] == "20.0%" and cells[3] == "9.0%" and cells[6] == "45.02"
    assert_tables_well_formed(md)
    table2 = md.split("## Table 2")[1].split("## Success by alignment")[0]
    assert "| training |" not in table2  # no adversary
    safe = next(line for line in table2.splitlines() if line.startswith("| safe |"))
    assert "62.0%" in safe and "0.84" in safe
    assert "| random |" in table2


def test_no_paper_columns_for_other_condition_names(tmp_path):
    records = {"my-check": make_condition(6, 5)}
    write_reports(tmp_path, make_results(records), records)
    md = (tmp_path / "report.md").read_text()
    assert "paper (CARLA)" not in md
    assert "| my-check | 83.3% |" in md


def test_alignment_split_and_failure_gallery(study_report, study_records):
    md = (study_report / "report.md").read_text()
    split = md.split("## Success by alignment")[1].split("##")[0]
    # zero-sum: episodes 0 (front) and 1 (rear) succeed, 5 of each alignment
    assert "| zero-sum | 20.0% |" in split
    record = study_records["zero-sum"][4]
    assert replay_command(record) in md
    assert replay_command(record) in (study_report / "report.html").read_text()


def test_failure_gallery_is_capped(tmp_path):
    records = {"zero-sum": make_condition(30, 2)}
    write_reports(tmp_path, make_results(records), records)
    md = (tmp_path / "report.md").read_text()
    gallery = md.split("## Failure gallery")[1]
    assert gallery.count("advtest run") == 20
    assert "8 less severe failures (28 in all)" in gallery


def test_yaml_strings_are_escaped(tmp_path):
    evil = "<script>alert(1)</script>"
    records = {evil: make_condition(4, 2, scenario=evil + "|x")}
    results = make_results(records, notes="<img src=x onerror=alert(1)> **ok**")
    results["provenance"]["command"] = "advtest run '<b>x</b>'"
    write_reports(tmp_path, results, records)
    html = (tmp_path / "report.html").read_text()
    assert "<script>alert" not in html and "<img" not in html and "<b>" not in html
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in html
    assert "<strong>ok</strong>" in html
    md = (tmp_path / "report.md").read_text()
    outside_code = re.sub(r"`[^`]*`", "", md)
    assert "<script>" not in outside_code and "<img" not in outside_code
    assert "`advtest run 'scenarios/<script>alert(1)</script>\\|x.yaml'" in md
    assert "\\<script\\>alert(1)\\</script\\>\\|x" in md
    assert_tables_well_formed(md)


def test_notes_subset_is_safe():
    html = notes_to_html("# Head\n\n- a *b*\n- `c<d>`\n\n<a href='http://x'>y</a>\n\n"
                         "[link](javascript:alert(1)) ![img](x.png) <http://x>")
    flat = html.replace("\n", "")
    assert "<h4>Head</h4>" in flat
    assert "<ul><li>a <em>b</em></li><li><code>c&lt;d&gt;</code></li></ul>" in flat
    assert "<a " not in html and "&lt;a href" in html
    assert "<img" not in html and "[link](javascript:alert(1))" in html
    kept = notes_to_html('[a]: http://x "t"\n\nsee [a]')
    assert "[a]: http://x" in kept and "<a " not in kept  # a reference stays as written


def test_notes_tables_render_as_tables():
    html = notes_to_html("Before:\n\n| a | b |\n|---|---|\n| 1 | `x<y>` |\n\nAfter.")
    flat = html.replace("\n", "")
    assert "<table><thead><tr><th>a</th><th>b</th></tr></thead>" in flat
    assert "<tbody><tr><td>1</td><td><code>x&lt;y&gt;</code></td></tr></tbody></table>" in flat
    assert "<p>After.</p>" in flat


def test_records_without_layout_give_tables_only(tmp_path):
    records = {"run": [make_record(i, with_layout=False) for i in range(3)]}
    write_reports(tmp_path, make_results(records), records)
    assert "No episode records with a layout" in (tmp_path / "report.html").read_text()


def test_write_reports_rejects_empty_results(tmp_path):
    with pytest.raises(ValueError, match="no conditions"):
        write_reports(tmp_path, {"conditions": {}}, {})


def test_baseline_comparison_flags_large_drop_only(tmp_path):
    base = {"training": make_condition(100, 95, adversary="none")}
    big_drop = {"training": make_condition(100, 60, adversary="none")}
    small_drop = {"training": make_condition(100, 93, adversary="none")}
    for name, current in (("big", big_drop), ("small", small_drop)):
        out = tmp_path / name
        write_reports(out, make_results(current), current, baseline=make_results(base))
        md = (out / "report.md").read_text()
        section = md.split("## Comparison with the baseline")[1].split("## Trajectories")[0]
        row = next(line for line in section.splitlines() if line.startswith("| Success rate"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert cells[1] == "95.0%"
        assert cells[5] == ("**yes**" if name == "big" else "no"), row


def test_rebuild_from_study_and_run_dirs(tmp_path, study_records):
    study = tmp_path / "study"
    results = make_results(study_records)
    for name, records in study_records.items():
        (study / name).mkdir(parents=True)
        write_records(study / name / "episodes.jsonl", records)
        results["conditions"][name]["metrics"] = {"success_rate": 0.123}  # stale: not trusted
    (study / "results.json").write_text(json.dumps(results))
    run = tmp_path / "run-b"
    run.mkdir()
    extra = make_condition(6, 3, adversary="safe")
    write_records(run / "episodes.jsonl", extra)
    (run / "results.json").write_text(json.dumps(make_results({"safe": extra})))

    out = tmp_path / "out"
    html = rebuild_reports([study, run], out)
    assert html == out / "report.html" and html.is_file()
    merged = json.loads((out / "results.json").read_text())
    assert list(merged["conditions"]) == ["training", "random", "zero-sum", "safe", "safe (run-b)"]
    assert merged["conditions"]["zero-sum"]["metrics"]["success_rate"] == pytest.approx(0.2)
    assert merged["conditions"]["safe (run-b)"]["metrics"]["episodes"] == 6
    assert "safe (run-b)" in (out / "report.md").read_text()

    with_base = rebuild_reports([run], tmp_path / "cmp", baseline_dir=run)
    md = with_base.with_name("report.md").read_text()
    assert "## Comparison with the baseline" in md and "| welch |" in md


def test_rebuild_error_messages(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such run directory"):
        rebuild_reports([tmp_path / "missing"], tmp_path / "out")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(FileNotFoundError, match="neither results.json nor episodes.jsonl"):
        rebuild_reports([empty], tmp_path / "out")
    (empty / "episodes.jsonl").write_text("")
    with pytest.raises(ValueError, match="no complete episode records"):
        rebuild_reports([empty], tmp_path / "out")
    study = tmp_path / "study"
    study.mkdir()
    (study / "results.json").write_text(json.dumps(make_results({"safe": make_condition(2, 1)})))
    with pytest.raises(FileNotFoundError, match="no episode records for condition 'safe'"):
        rebuild_reports([study], tmp_path / "out")


def test_rebuild_run_dir_without_results_json(tmp_path):
    run = tmp_path / "solo"
    run.mkdir()
    write_records(run / "episodes.jsonl", make_condition(4, 4, adversary="none"))
    rebuild_reports([run], tmp_path / "out")
    merged = json.loads((tmp_path / "out" / "results.json").read_text())
    assert merged["conditions"]["solo"]["metrics"]["success_rate"] == 1.0


def test_report_renders_fast(tmp_path, study_records):
    start = time.perf_counter()
    write_reports(tmp_path, make_results(study_records), study_records)
    assert time.perf_counter() - start < 10.0


def test_outcomes_table_gives_the_median_time_to_park_of_successes_only(tmp_path):
    parked = make_condition(5, 3)
    for record, duration in zip(parked, [8.0, 30.0, 12.0, 1.0, 2.0], strict=True):
        record.duration_s = duration  # the two failures are short: they must not count
    never = make_condition(3, 0)
    records = {"training": parked, "zero-sum": never}
    write_reports(tmp_path, make_results(records), records)
    md = (tmp_path / "report.md").read_text()
    assert_tables_well_formed(md)
    assert "| training | 3 | 2 | 0 | 0 | 12.0 |" in md
    assert "| zero-sum | 0 | 3 | 0 | 0 | — |" in md
    html = (tmp_path / "report.html").read_text()
    assert "Median time to park (s)" in html and '<td class="num">12.0</td>' in html
