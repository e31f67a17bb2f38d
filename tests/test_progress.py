"""CI-friendly progress: plain lines off a terminal, no carriage-return floods."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from advtest.progress import PlainProgress, progress_bar


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_non_tty_200_episodes_write_about_ten_plain_lines():
    stream = io.StringIO()  # not a terminal
    clock = FakeClock()
    bar = PlainProgress(200, desc="zero-sum", unit="ep", stream=stream, clock=clock)
    for _ in range(200):
        clock.t += 0.5  # 100 s in all: the 30 s rule adds nothing beyond the 10% lines
        bar.update(1)
        bar.set_postfix(success="50.0%")
    bar.close()
    text = stream.getvalue()
    lines = text.splitlines()
    assert "\r" not in text
    assert 10 <= len(lines) <= 12, lines
    assert len(text) < 1500
    assert lines[0].startswith("zero-sum: 20/200 ep (10%)")
    assert "2.00 ep/s" in lines[0] and "ETA 1m30s" in lines[0] and "success=50.0%" in lines[0]
    assert lines[-1].startswith("zero-sum: 200/200 ep (100%)") and "ETA" not in lines[-1]


def test_overshooting_the_total_writes_one_more_line_at_close_not_one_per_update():
    # PPO ends on a whole rollout, past total_timesteps: 300k steps in rollouts of 4096 ended
    # at 303,104 and wrote a line for each of the last 1,500 updates.
    stream = io.StringIO()
    clock = FakeClock()
    bar = PlainProgress(100, stream=stream, clock=clock)
    for _ in range(150):
        clock.t += 0.01
        bar.update(2)
    assert len(stream.getvalue().splitlines()) == 10  # 10%, 20%, ..., 100%
    bar.close()
    lines = stream.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].startswith("300/100 it")


def test_slow_runs_get_a_line_every_30_seconds():
    stream = io.StringIO()
    clock = FakeClock()
    bar = PlainProgress(1000, stream=stream, clock=clock)
    for _ in range(20):  # 2% of the total over 200 s: only the time rule fires
        clock.t += 10.0
        bar.update(1)
    assert len(stream.getvalue().splitlines()) == 6  # at 30, 60, ..., 180 s


def test_resumed_run_counts_its_rate_from_new_episodes_only():
    stream = io.StringIO()
    clock = FakeClock()
    bar = PlainProgress(100, initial=50, stream=stream, clock=clock)
    for _ in range(10):
        clock.t += 1.0
        bar.update(1)
    first = stream.getvalue().splitlines()[0]
    assert first.startswith("60/100 it (60%)") and "1.00 it/s" in first and "ETA 40s" in first


def test_progress_bar_picks_plain_lines_off_a_terminal(monkeypatch):
    monkeypatch.delenv("ADVTEST_PROGRESS", raising=False)
    assert isinstance(progress_bar(10, stream=io.StringIO()), PlainProgress)
    silent = progress_bar(10, disable=True, stream=io.StringIO())
    silent.update(3)
    silent.close()
    monkeypatch.setenv("ADVTEST_PROGRESS", "off")
    stream = io.StringIO()
    quiet = progress_bar(10, stream=stream)
    quiet.update(10)
    quiet.close()
    assert stream.getvalue() == ""


@pytest.mark.slow
def test_a_run_piped_to_a_file_logs_few_plain_lines(tmp_path):
    """A real ``advtest run`` whose stderr is a file (as in CI): a few lines, no ``\\r``."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    env.pop("ADVTEST_PROGRESS", None)
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "nominal", "--victim", "scripted",
         "--episodes", "32", "--workers", "1", "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr
    progress_lines = [line for line in result.stderr.splitlines() if " ep (" in line]
    assert 2 <= len(progress_lines) <= 12, result.stderr
    assert progress_lines[-1].startswith("none: 32/32 ep (100%)")


@pytest.mark.slow
def test_a_runs_last_progress_line_shows_the_runs_success_rate(tmp_path):
    """The last line's ``success=`` counts every episode (it once showed all but the last)."""
    import json

    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]),
               ADVTEST_PROGRESS="plain")
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", "adjacent_exit", "--adversary",
         "scripted-exit", "--episodes", "31", "--workers", "1", "--out", str(out)],
        capture_output=True, text=True, env=env, timeout=600, check=False)
    assert result.returncode == 0, result.stderr
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    successes = sum(r["success"] for r in records)
    # Against the scripted neighbour some episodes succeed and some fail, so the rate over 31
    # episodes differs from every rate over 30 (31 and 30 share no factor).
    assert 0 < successes < 31
    last = [line for line in result.stderr.splitlines() if " ep (" in line][-1]
    assert last.startswith("scripted-exit: 31/31 ep (100%)")
    assert f"success={successes / 31:.1%}" in last, (last, successes)
