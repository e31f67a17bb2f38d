"""Clean commits for committed results; studies in scratch folders; publish from a clean tree."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from advtest import provenance
from advtest.cli import main
from advtest.commands import study as study_commands
from advtest.paths import DEFAULT_VICTIM
from advtest.provenance import DirtyTreeError

ROOT = Path(__file__).resolve().parents[1]


def _git(root: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=root, check=True, capture_output=True,
                          text=True).stdout.strip()


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    root = tmp_path / "repo"
    root.mkdir()
    _git(root, "init", "-q")
    _git(root, "config", "user.email", "t@example.com")
    _git(root, "config", "user.name", "t")
    (root / "docs").mkdir()
    (root / "docs" / "study_notes.md").write_text("notes\n")
    (root / "a.txt").write_text("a\n")
    _git(root, "add", ".")
    _git(root, "commit", "-qm", "init")
    return root


def test_commits_of_a_clean_and_a_dirty_tree(repo: Path) -> None:
    head = _git(repo, "rev-parse", "HEAD")
    assert provenance.git_commit(repo) == head
    assert provenance.clean_commit("x", repo) == head
    (repo / "untracked.txt").write_text("not part of any commit\n")
    assert provenance.clean_commit("x", repo) == head  # untracked files do not count
    (repo / "a.txt").write_text("changed\n")
    assert provenance.git_commit(repo) == head + "-dirty"  # scratch label, honest
    with pytest.raises(DirtyTreeError, match=r"publishing needs a clean git tree.*a\.txt"):
        provenance.clean_commit("publishing", repo)
    with pytest.raises(DirtyTreeError):
        provenance.require_clean_tree("training", repo)


def test_outside_a_checkout_the_commit_is_unknown(tmp_path: Path) -> None:
    assert provenance.git_commit(tmp_path) == "unknown"
    assert provenance.clean_commit("x", tmp_path) == "unknown"
    assert provenance.tracked_files_under(tmp_path) == []
    assert provenance.head_commit(tmp_path) is None


def test_study_defaults_to_a_scratch_folder() -> None:
    from advtest.cli import build_parser

    args = build_parser().parse_args(["study"])
    assert args.out == Path("runs/study")
    assert "runs/" in (ROOT / ".gitignore").read_text().splitlines()


def test_study_refuses_to_write_over_the_committed_report(capsys) -> None:
    published = ROOT / "reports" / "study" / "results.json"
    before = published.read_bytes()
    code = main(["study", "--out", str(ROOT / "reports" / "study"), "--episodes", "1",
                 "--victim", "scripted", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1
    assert len(err.strip().splitlines()) == 1
    assert "does not write over files git tracks" in err and "advtest publish" in err
    assert published.read_bytes() == before


def test_publish_refuses_a_dirty_tree_before_playing(repo: Path, monkeypatch) -> None:
    played = []
    monkeypatch.setattr(study_commands, "study_command", lambda **kw: played.append(kw))
    (repo / "a.txt").write_text("changed\n")
    with pytest.raises(DirtyTreeError, match="advtest publish needs a clean git tree"):
        study_commands.publish_command(episodes=1, seed=0, workers=1, backend="local",
                                       address=None, root=repo)
    assert played == []


def test_publish_writes_the_committed_report_with_notes_and_the_clean_commit(
        repo: Path, monkeypatch) -> None:
    played: list[dict] = []
    monkeypatch.setattr(study_commands, "study_command",
                        lambda **kw: played.append(kw) or {"conditions": {}})
    study_commands.publish_command(episodes=7, seed=3, workers=1, backend="local",
                                   address=None, root=repo)
    (kw,) = played
    assert kw["out"] == repo / "reports" / "study"
    assert kw["notes"] == repo / "docs" / "study_notes.md"
    assert kw["publish"] is True and kw["victim"] == DEFAULT_VICTIM == "victim_rl"
    assert kw["extra_provenance"] == {"git_commit": _git(repo, "rev-parse", "HEAD")}
    assert (kw["episodes"], kw["seed"]) == (7, 3)
    (repo / "docs" / "study_notes.md").unlink()
    _git(repo, "commit", "-qam", "no notes")
    with pytest.raises(ValueError, match="study_notes.md"):
        study_commands.publish_command(episodes=1, seed=0, workers=1, backend="local",
                                       address=None, root=repo)


def test_publish_outside_a_checkout_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="not one"):
        study_commands.publish_command(episodes=1, seed=0, workers=1, backend="local",
                                       address=None, root=tmp_path)


def test_study_records_the_provenance_override(tmp_path: Path) -> None:
    results = study_commands.study_command(
        victim="scripted", episodes=2, seed=0, workers=1, backend="local", out=tmp_path / "s",
        resume=False, address=None, progress=False, extra_provenance={"git_commit": "abc"})
    assert results["provenance"]["git_commit"] == "abc"
    assert "training" in results["conditions"]


def test_a_folder_inside_another_checkout_has_no_commit_of_its_own(repo: Path) -> None:
    inner = repo / "venv" / "site-packages"
    inner.mkdir(parents=True)
    assert provenance.head_commit(inner) is None
    assert provenance.git_commit(inner) == "unknown"


def test_tracked_files_are_found_in_the_checkout_that_holds_the_folder(repo: Path) -> None:
    assert provenance.tracked_files_under(repo / "docs") == ["docs/study_notes.md"]
    assert provenance.tracked_files_under(repo / "docs" / "new" / "deeper") == []
    assert provenance.tracked_files_under(repo / "nothing") == []
