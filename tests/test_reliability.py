"""Reliability of runs: policy faults, killed workers, Ctrl-C, unwritable output, timeouts, soak.

Episodes here use a short copy of ``adjacent_exit`` (3 s timeout, at most 30 steps) with the
scripted victim, so the whole module stays within a few tens of seconds on two cores.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from advtest.agents.scripted import ScriptedParker
from advtest.harness.records import TERMINATIONS, read_records
from advtest.harness.runner import CHUNK, RunError, RunSpec, execute
from advtest.paths import shipped_scenario

ROOT = Path(__file__).resolve().parents[1]


def _short_scenario(folder: Path, *, timeout_s: float = 3, name: str = "short_exit",
                    description: str | None = None) -> Path:
    text = shipped_scenario("adjacent_exit").read_text(encoding="utf-8")
    text = text.replace("episode: {timeout: 120, control_hz: 10}",
                        f"episode: {{timeout: {timeout_s}, control_hz: 10}}")
    text = text.replace("name: adjacent_exit", f"name: {name}")
    if description is not None:
        start = text.index("description:")
        end = text.index("lot:")
        text = text[:start] + f"description: {json.dumps(description)}\n" + text[end:]
    path = folder / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def short(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _short_scenario(tmp_path_factory.mktemp("scenarios"))


FAULT_EPISODES = CHUNK + 4


@pytest.fixture(scope="module")
def scripted_reference(short: Path, tmp_path_factory: pytest.TempPathFactory) -> list[Any]:
    out = tmp_path_factory.mktemp("reference")
    execute(RunSpec(str(short), "scripted", "random", FAULT_EPISODES, seed=5), out,
            workers=1, progress=False)
    # From disk: in memory, the runner keeps trajectories of only the first few records.
    return read_records(out / "episodes.jsonl")


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


# --------------------------------------------------------------------------- predictors


class FaultyVictim:
    """The scripted parker, except that on given policy calls row 0 gets ``bad`` actions."""

    def __init__(self, bad: Any, on_calls: set[int]) -> None:
        self.bad, self.on_calls, self.calls = bad, on_calls, 0
        self.parker = ScriptedParker()

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        actions, _ = self.parker.predict(observation, deterministic=deterministic)
        actions = np.array(actions, dtype=np.float32)
        if self.calls in self.on_calls:
            actions[0] = self.bad
        self.calls += 1
        return actions, None


class BadAdversary:
    """An adversary whose every action is ``bad``."""

    def __init__(self, bad: Any) -> None:
        self.bad = np.asarray(bad, dtype=np.float32)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        return np.tile(self.bad, (len(observation), 1)), None


class KillingAdversary:
    """A still adversary whose worker process kills itself on ``kill_episode``, once.

    It uses the lockstep runner's ``predict_for(keys)`` protocol (the one of the per-episode
    random adversary) to know which episodes a batch holds. The kill happens only in a worker
    process (never in the test process) and only while ``marker`` exists; the first worker to
    remove it dies, so exactly one worker is killed.
    """

    def __init__(self, kill_episode: int, marker: Path, parent_pid: int) -> None:
        self.kill_episode, self.marker, self.parent_pid = kill_episode, marker, parent_pid

    def predict_for(self, keys: list[tuple[int, int]], observations: np.ndarray,
                    dt_s: float = 0.1) -> np.ndarray:
        if self.kill_episode in [episode for episode, _ in keys] and \
                os.getpid() != self.parent_pid:
            try:
                self.marker.unlink()
            except FileNotFoundError:
                pass
            else:
                os.kill(os.getpid(), signal.SIGKILL)
        return np.zeros((len(keys), 4), dtype=np.float32)


# --------------------------------------------------------------------------- policy faults


@pytest.mark.parametrize(
    ("bad", "fault_text"),
    [
        ([np.nan, 0.0, 0.0, 0.0], "victim action is not finite"),
        ([0.5, 0.0, np.inf, 0.0], "victim action is not finite"),
        ([0.5, 0.0, -np.inf, 0.0], "victim action is not finite"),
    ],
    ids=["nan", "inf", "-inf"],
)
def test_victim_faults_end_only_their_episode(short: Path, tmp_path: Path, bad: list[float],
                                              fault_text: str,
                                              scripted_reference: list[Any]) -> None:
    episodes = FAULT_EPISODES
    faulty = FaultyVictim(bad, on_calls={3, 7})
    outcome = execute(RunSpec(str(short), "faulty", "random", episodes, seed=5),
                      tmp_path / "faulty", workers=1, progress=False,
                      predictors={"faulty": faulty})
    records = read_records(tmp_path / "faulty" / "episodes.jsonl")
    assert [r.episode for r in records] == list(range(episodes))  # the run went on
    faulted = [r for r in records if r.termination == "policy_fault"]
    assert [r.episode for r in faulted] == [0, 1]
    for record in faulted:
        assert record.fault and fault_text in record.fault
        assert not record.success
    assert [r.steps for r in faulted] == [3, 7]
    # Every other episode is exactly the scripted one: a fault does not leak into the batch.
    for got, want in zip(records[2:], scripted_reference[2:], strict=True):
        assert (got.termination, got.steps, got.trajectory) == (
            want.termination, want.steps, want.trajectory)
        assert got.fault is None
    assert outcome.victim_sha256 is None
    # The records survive a round trip through the reports (metrics count the fault).
    from advtest.metrics import summarize

    assert summarize(records)["policy_fault_rate"] == pytest.approx(2 / episodes)


def test_malformed_action_rows_are_policy_faults(short: Path, tmp_path: Path) -> None:
    class ThreeControls(FaultyVictim):
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            actions, _ = super().predict(observation)
            return actions[:, :3], None

    execute(RunSpec(str(short), "three", "none", 4, seed=0), tmp_path, workers=1,
            progress=False, predictors={"three": ThreeControls(0, set())})
    records = read_records(tmp_path / "episodes.jsonl")
    assert {r.termination for r in records} == {"policy_fault"}
    assert all("shape (3,)" in (r.fault or "") for r in records)


def test_malformed_adversary_rows_are_policy_faults(short: Path, tmp_path: Path) -> None:
    # An adversary returning 3 controls a row: each episode ends as a fault, the run goes on.
    execute(RunSpec(str(short), "scripted", "three", 4, seed=0), tmp_path, workers=1,
            progress=False, predictors={"three": BadAdversary([0.0, 0.0, 0.0])})
    records = read_records(tmp_path / "episodes.jsonl")
    assert [r.episode for r in records] == list(range(4))
    assert {r.termination for r in records} == {"policy_fault"}
    assert all("adversary action has shape (3,)" in (r.fault or "") for r in records)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0, 0], [0, 0, np.inf, 0]], ids=["nan", "steer_inf"])
def test_adversary_faults_are_recorded_and_the_run_goes_on(short: Path, tmp_path: Path,
                                                           bad: list[float]) -> None:
    execute(RunSpec(str(short), "scripted", "bad-adversary", 6, seed=1), tmp_path,
            workers=1, progress=False, predictors={"bad-adversary": BadAdversary(bad)})
    records = read_records(tmp_path / "episodes.jsonl")
    assert [r.episode for r in records] == list(range(6))
    for record in records:
        assert record.termination == "policy_fault"
        assert record.fault and record.fault.startswith("adversary action")
        assert record.steps == 0


# --------------------------------------------------------------------------- killed worker


def test_killed_worker_is_a_run_error_and_resume_completes_it(short: Path,
                                                              tmp_path: Path) -> None:
    episodes, kill_episode = 4 * CHUNK, 2 * CHUNK + 5
    marker = tmp_path / "kill-once"
    killer = {"killer": KillingAdversary(kill_episode, marker, os.getpid())}
    spec = RunSpec(str(short), "scripted", "killer", episodes, seed=2)
    # The uninterrupted run (no marker: nobody dies), with the same worker count.
    execute(spec, tmp_path / "ref", workers=2, progress=False, predictors=killer)

    marker.touch()
    out = tmp_path / "run"
    with pytest.raises(RunError) as info:
        execute(spec, out, workers=2, progress=False, predictors=killer)
    message = str(info.value)
    assert not marker.exists(), "the worker was not killed"
    assert "worker failed while playing episodes" in message and "--resume" in message
    assert "\n" not in message
    first, last = (int(x) for x in message.split("episodes ", 1)[1].split(" ", 1)[0].split(".."))
    assert first <= kill_episode <= last
    saved = _lines(out / "episodes.jsonl")
    assert len(saved) <= first and len(saved) % CHUNK == 0
    assert [json.loads(line)["episode"] for line in saved] == list(range(len(saved)))

    outcome = execute(spec, out, workers=2, resume=True, progress=False, predictors=killer)
    assert outcome.resumed_from == len(saved)
    assert _lines(out / "episodes.jsonl") == _lines(tmp_path / "ref" / "episodes.jsonl")
    assert [r.episode for r in outcome.records] == list(range(episodes))


# --------------------------------------------------------------------------- Ctrl-C
# Ctrl-C, SIGTERM and SIGKILL at several kill points, each resumed to identical records:
# tests/test_reliability_faults.py (the fault-injection matrix).


# --------------------------------------------------------------------------- unwritable --out


def test_out_under_a_regular_file_exits_1_with_a_clear_message(short: Path,
                                                               tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, "-m", "advtest.cli", "run", str(short), "--victim", "scripted",
         "--episodes", "2", "--workers", "1", "--out", str(blocker / "out"), "--no-progress"],
        capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stderr
    assert "Traceback" not in proc.stderr
    (line,) = [line for line in proc.stderr.splitlines() if line.strip()]
    assert line.startswith("advtest: ") and str(blocker / "out") in line
    assert "cannot write" in line


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores directory permissions")
def test_read_only_out_is_a_run_error(short: Path, tmp_path: Path) -> None:
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(RunError, match="cannot write"):
            execute(RunSpec(str(short), "scripted", "none", 2), folder / "out", progress=False)
    finally:
        folder.chmod(0o755)


def test_existing_episodes_file_that_is_read_only(short: Path, tmp_path: Path) -> None:
    if os.geteuid() == 0:
        pytest.skip("root ignores file permissions")
    (tmp_path / "episodes.jsonl").write_text("", encoding="utf-8")
    (tmp_path / "episodes.jsonl").chmod(0o444)
    with pytest.raises(RunError, match="cannot write"):
        execute(RunSpec(str(short), "scripted", "none", 2), tmp_path, progress=False)


# --------------------------------------------------------------------------- timeouts


def test_timeout_ends_every_episode_after_exactly_timeout_times_hz_steps(tmp_path: Path) -> None:
    scenario = _short_scenario(tmp_path, timeout_s=1, name="one_second")
    outcome = execute(RunSpec(str(scenario), "scripted", "random", CHUNK + 2, seed=0),
                      tmp_path / "run", workers=1, progress=False)
    assert {r.termination for r in outcome.records} == {"timeout"}
    assert {r.steps for r in outcome.records} == {10}
    assert all(r.duration_s == pytest.approx(1.0) for r in outcome.records)


# --------------------------------------------------------------------------- determinism


def test_cli_records_identical_for_one_and_two_workers(short: Path, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture) -> None:
    from advtest.cli import main

    # (Across backends: tests/test_ray_backend.py, which needs Ray and a local Ray instance.)
    outputs = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        assert main(["run", str(short), "--victim", "scripted", "--adversary", "random",
                     "--episodes", str(2 * CHUNK + 1), "--seed", "11", "--workers",
                     str(workers), "--out", str(out), "--no-progress"]) == 0
        outputs.append((out / "episodes.jsonl").read_bytes())
    assert outputs[0] == outputs[1]
    assert len(outputs[0].splitlines()) == 2 * CHUNK + 1
    assert "Traceback" not in capsys.readouterr().err


# --------------------------------------------------------------------------- output safety


def test_yaml_text_is_escaped_in_the_html_report(tmp_path: Path) -> None:
    from advtest.commands.study import run_command

    hostile = "<script>alert('x')</script> & <img src=x onerror=alert(1)>"
    scenario = _short_scenario(tmp_path, name="escape_me", description=hostile)
    out = tmp_path / "run"
    run_command(str(scenario), victim="scripted", adversary="random", episodes=3, seed=0,
                workers=1, backend="local", out=out, resume=False, address=None,
                progress=False)
    html = (out / "report.html").read_text(encoding="utf-8")
    # The report's own inline script (sorting, filtering) is the only script on the page.
    assert "<script>alert" not in html.lower() and html.lower().count("<script") == 1
    assert "<img" not in html.lower()
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "<script" not in md.lower()


def test_report_figure_file_names_are_sanitised(tmp_path: Path) -> None:
    from advtest.report.build import write_reports

    scenario = _short_scenario(tmp_path)
    outcome = execute(RunSpec(str(scenario), "scripted", "random", 2, seed=0),
                      tmp_path / "run", workers=1, progress=False)
    hostile_names = ["../../escape", "a/b\\c", "<script>", "con:nul", "  ", "é" * 80]
    results = {"conditions": {name: {"adversary": "random", "episodes": 2}
                              for name in hostile_names}, "provenance": {}}
    out = tmp_path / "report"
    write_reports(out, results, {name: outcome.records for name in hostile_names})
    written = sorted(p for p in tmp_path.rglob("*.svg"))
    assert written, "no figures written"
    for path in written:
        assert path.parent == out / "figures", path
        assert all(c.isalnum() or c in "-_." for c in path.name), path.name
        assert len(path.name) < 80
    html = (out / "report.html").read_text(encoding="utf-8")
    # The condition named <script> is escaped; the one raw tag is the report's own script.
    assert html.count("<script>") == 1 and "&lt;script&gt;" in html


# --------------------------------------------------------------------------- soak (bounded)


def test_bounded_soak_memory_is_flat(tmp_path: Path) -> None:
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import soak
    finally:
        sys.path.pop(0)
    scenario = _short_scenario(tmp_path)
    windows = soak.soak(episodes=240, window=80, scenario=str(scenario), out=tmp_path / "soak")
    assert [w.episodes for w in windows] == [80, 80, 80]
    growth_mb = windows[-1].peak_rss_mb - windows[0].peak_rss_mb
    assert growth_mb < 50, soak.format_table(windows)
    # A loose sanity bound only (shared CI machines are noisy): no collapse in throughput.
    assert windows[-1].episodes_per_s >= 0.25 * windows[0].episodes_per_s, (
        soak.format_table(windows))
    records = read_records(tmp_path / "soak" / "episodes.jsonl")
    assert [r.episode for r in records] == list(range(240))
    assert {r.termination for r in records} <= set(TERMINATIONS)
