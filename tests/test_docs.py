"""Reference pages generated from code stay current."""

from __future__ import annotations

from pathlib import Path

from advtest.scenario.reference import BEGIN, reference_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_scenario_key_reference_is_current():
    page = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    assert BEGIN in page
    generated = page[page.index(BEGIN):]
    assert generated == reference_markdown(), (
        "docs/scenarios.md is stale: regenerate its table with "
        "`python -m advtest.scenario.reference`")


def test_every_scenario_key_is_documented():
    from advtest.scenario.reference import rows

    keys = {key for key, _, _ in rows()}
    for expected in ("victim.side", "blocking.area", "blocking.rule", "lot.rows[].side",
                     "adversaries[].facing", "vehicle.max_brake"):
        assert expected in keys
    assert all(description for key, _, description in rows()), "a field has no description"


def test_readme_is_short_and_links_the_reference_pages():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(readme.splitlines()) <= 250
    for page in ("docs/scenarios.md", "docs/physics.md", "docs/metrics.md",
                 "docs/victim_contract.md", "docs/bring_your_own_policy.md"):
        assert page in readme, page
        assert (ROOT / page).is_file(), page


def test_readme_study_table_is_generated_from_the_published_results():
    import json

    from advtest.report.readme import FAMILY_BEGIN, readme_with_table

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    results = json.loads((ROOT / "reports" / "study" / "results.json").read_text())
    family_path = ROOT / "reports" / "family" / "results.json"
    family = json.loads(family_path.read_text()) if family_path.is_file() else None
    if family is not None:
        assert FAMILY_BEGIN in readme, "README lacks the lot-family table of reports/family"
    assert readme == readme_with_table(readme, results, family), (
        "README's study or family table is stale: run `python -m advtest.report.readme`")
