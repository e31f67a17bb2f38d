"""``advtest family``: victims over a family folder, results named per member and victim."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from advtest.cli import main
from advtest.commands.family import family_command
from advtest.report.readme import FAMILY_BEGIN, FAMILY_END, family_table

ROOT = Path(__file__).resolve().parents[1]


def test_family_plays_every_member_for_every_victim(tmp_path):
    family = tmp_path / "family"
    family.mkdir()
    for name in ("north_standard", "narrow_aisle"):
        shutil.copy(ROOT / "scenarios" / "family" / f"{name}.yaml", family)
    results = family_command(victims=["scripted", "random"], family=family, episodes=2, seed=3,
                             workers=1, backend="local", out=tmp_path / "out", resume=False,
                             address=None, progress=False)
    # Several victims: every condition names its victim (the first one too).
    assert list(results["conditions"]) == ["narrow_aisle [scripted]", "north_standard [scripted]",
                                           "narrow_aisle [random]", "north_standard [random]"]
    assert all(c["episodes"] == 2 and c["adversary"] == "none"
               for c in results["conditions"].values())
    assert (tmp_path / "out" / "random" / "north_standard" / "episodes.jsonl").is_file()
    saved = json.loads((tmp_path / "out" / "results.json").read_text())
    table = family_table(saved)
    assert table.startswith(FAMILY_BEGIN) and table.endswith(FAMILY_END)
    rows = [line for line in table.splitlines() if line.startswith("| narrow_aisle")
            or line.startswith("| north_standard")]
    assert len(rows) == 2 and all(row.count("|") == 4 for row in rows)  # member + 2 victims


def test_family_refuses_an_empty_folder_and_publish_with_out(tmp_path, capsys):
    with pytest.raises(ValueError, match="holds no scenario"):
        family_command(victims=["scripted"], family=tmp_path, episodes=1, seed=0, workers=1,
                       backend="local", out=tmp_path / "o", resume=False, address=None)
    assert main(["family", "--publish", "--out", str(tmp_path / "o"), "--episodes", "1"]) != 0
    assert "drop --out" in capsys.readouterr().err


def test_family_does_not_write_over_tracked_files():
    with pytest.raises(ValueError, match="does not write over files git tracks"):
        family_command(victims=["scripted"], episodes=1, seed=0, workers=1, backend="local",
                       out=ROOT / "reports" / "study", resume=False, address=None)


def test_family_plays_only_the_named_members(tmp_path):
    results = family_command(victims=["scripted"], episodes=1, seed=0, workers=1,
                             backend="local", out=tmp_path / "out", resume=False, address=None,
                             progress=False, members=["wide_slots", "narrow_slots"])
    assert list(results["conditions"]) == ["narrow_slots", "wide_slots"]
    assert results["provenance"]["members"] == ["narrow_slots", "wide_slots"]
    with pytest.raises(ValueError, match="has no member 'nope'; its members: east_start"):
        family_command(victims=["scripted"], episodes=1, seed=0, workers=1, backend="local",
                       out=tmp_path / "o2", resume=False, address=None, members=["nope"])


def test_an_import_path_victim_gets_a_folder_of_its_own_name():
    from advtest.commands.family import victim_folder

    assert victim_folder("advtest.bridges.highway:make_policy") == \
        "advtest.bridges.highway.make_policy"
    assert victim_folder("policies/victim_rl.zip") == "victim_rl"
    assert victim_folder("scripted") == "scripted"


def test_publish_to_names_a_folder_under_reports_and_not_another_commands(tmp_path, capsys):
    from advtest.commands.family import publish_target

    assert publish_target(ROOT / "reports" / "highway" / "family") == \
        Path("reports/highway/family")
    for bad in (tmp_path / "elsewhere", ROOT / "reports", ROOT / "reports" / ".." / "docs"):
        with pytest.raises(ValueError, match="must name a folder under"):
            publish_target(bad)
    with pytest.raises(ValueError, match="reports/study is written by another command"):
        publish_target(ROOT / "reports" / "study" / "x", reserved=(Path("reports/study"),))
    # Both commands refuse it before any episode, with one line.
    assert main(["study", "--publish-to", str(ROOT / "reports" / "study"), "--episodes",
                 "1"]) != 0
    assert "written by another command" in capsys.readouterr().err
    assert main(["family", "--publish-to", str(tmp_path), "--episodes", "1"]) != 0
    assert "must name a folder under" in capsys.readouterr().err
    assert main(["family", "--publish", "--publish-to", str(ROOT / "reports" / "x"),
                 "--episodes", "1"]) != 0
    assert "drop --out and --publish" in capsys.readouterr().err
