"""The command line's error contract: 0 success, 1 invalid input (one clean line, no
traceback), 2 usage errors; exercised in process (fast) and once per kind in a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from advtest.cli import main


def _run(argv: list[str], capsys: pytest.CaptureFixture) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse usage errors
        code = int(exit_.code or 0)
    return code, capsys.readouterr().err


@pytest.fixture
def blocker(tmp_path: Path) -> Path:
    path = tmp_path / "a_file"
    path.write_text("x", encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["no-such-command"],
        ["run"],
        ["run", "nominal", "--episodes", "0"],
        ["run", "nominal", "--seed", "-1"],
        ["run", "nominal", "--workers", "x"],
        ["run", "nominal", "--backend", "dask"],
        ["validate"],
        ["train", "adversary", "--reward", "cooperative", "--out", "x.zip"],
    ],
    ids=lambda argv: " ".join(argv) or "nothing",
)
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture) -> None:
    code, err = _run(argv, capsys)
    assert code == 2
    assert "usage:" in err and "Traceback" not in err


def _invalid_inputs(tmp: Path, blocker: Path) -> list[tuple[list[str], str]]:
    bad = tmp / "bad.yaml"
    bad.write_text("name: t\ntarget: {index: [1,\n", encoding="utf-8")
    return [
        (["validate", str(tmp / "missing.yaml")], "no such file"),
        (["validate", str(bad)], "bad.yaml:3:"),
        (["run", str(tmp / "missing.yaml"), "--victim", "scripted"], "no such file"),
        (["run", "no_such_stem", "--victim", "scripted"], "no such file"),
        (["run", str(bad), "--victim", "scripted"], "bad.yaml:3:"),
        (["run", "nominal", "--victim", "no-such-kind", "--out", str(tmp / "o")],
         "unknown shipped policy"),
        (["run", "nominal", "--victim", str(tmp / "missing.zip"), "--out", str(tmp / "o")],
         "no such policy file"),
        (["run", "nominal", "--victim", "scripted", "--adversary", str(tmp / "nope.zip"),
          "--out", str(tmp / "o")], "no such policy file"),
        (["run", "nominal", "--victim", "scripted", "--episodes", "1", "--workers", "1",
          "--out", str(blocker / "out"), "--no-progress"], "cannot write"),
        (["run", "nominal", "--victim", "scripted", "--episodes", "1", "--workers", "1",
          "--out", str(blocker), "--no-progress"], "cannot write"),
        (["show", "nominal", "--out", str(tmp / "x.pdf")], "must end in .svg or .png"),
        (["show", "nominal", "--out", str(blocker / "x.svg")], str(blocker)),
        (["show", str(bad), "--out", str(tmp / "x.svg")], "bad.yaml:3:"),
        (["report", str(tmp / "no_such_dir")], "no such run directory"),
        (["report", str(tmp)], "not a run or study directory"),
    ]


def test_invalid_input_exits_1_with_one_clean_line(tmp_path: Path, blocker: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    for argv, expected in _invalid_inputs(tmp_path, blocker):
        code, err = _run(argv, capsys)
        assert code == 1, (argv, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1, (argv, err)
        assert expected in lines[0], (argv, err)
        assert "Traceback" not in err


def test_report_on_broken_results_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.json").write_text("{not json", encoding="utf-8")
    code, err = _run(["report", str(run)], capsys)
    assert code == 1 and "not valid JSON" in err and len(err.strip().splitlines()) == 1
    (run / "results.json").write_text('{"conditions": {"x": {}}}', encoding="utf-8")
    code, err = _run(["report", str(run)], capsys)
    assert code == 1 and "Traceback" not in err


def test_report_with_unwritable_out_exits_1(tmp_path: Path, blocker: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    run = tmp_path / "run"
    assert main(["run", "nominal", "--victim", "scripted", "--episodes", "2", "--workers", "1",
                 "--out", str(run), "--no-progress"]) == 0
    capsys.readouterr()
    code, err = _run(["report", str(run), "--out", str(blocker / "report")], capsys)
    assert code == 1, err
    assert len(err.strip().splitlines()) == 1 and str(blocker) in err


def test_validate_ok_exits_0(capsys: pytest.CaptureFixture) -> None:
    root = Path(__file__).resolve().parents[1]
    code, err = _run(["validate", str(root / "scenarios")], capsys)
    assert code == 0, err


def test_validate_takes_a_shipped_stem_as_run_does(capsys: pytest.CaptureFixture) -> None:
    code, err = _run(["validate", "nominal"], capsys)
    assert code == 0, err
    code, err = _run(["validate", "no_such_scenario"], capsys)
    assert code == 1 and "no_such_scenario: no such file" in err


def test_subprocess_exit_codes_and_no_traceback(tmp_path: Path, blocker: Path) -> None:
    """The console entry point end to end: one usage error, two invalid inputs."""
    cases = [
        (["run", "nominal", "--episodes", "0"], 2),
        (["show", "nominal", "--out", str(blocker / "x.svg")], 1),
        (["run", str(tmp_path / "missing.yaml"), "--victim", "scripted"], 1),
    ]
    for argv, expected in cases:
        proc = subprocess.run([sys.executable, "-m", "advtest.cli", *argv],
                              capture_output=True, text=True, timeout=120)
        assert proc.returncode == expected, (argv, proc.stderr)
        assert "Traceback" not in proc.stderr, proc.stderr
