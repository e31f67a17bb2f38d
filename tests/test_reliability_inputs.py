"""Regression tests of issue #20 (red-team findings F2-F10, F12-F14), one section per finding.

Each test failed on the main before the fix (a hang, a traceback, a silently wrong file). The
hangs are bounded here by subprocess or thread timeouts so that a regression fails fast
instead of blocking the suite. Episodes use the 3 s copy of ``adjacent_exit`` (at most 30
steps) with the scripted victim.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_reliability import _short_scenario

from advtest.harness import runner
from advtest.harness.records import RecordError, read_records
from advtest.harness.runner import CHUNK, RunError, RunSpec, execute, out_lock
from advtest.paths import shipped_scenario
from advtest.scenario.errors import ScenarioError
from advtest.scenario.loader import load_scenario, load_scenario_text
from advtest.scenario.spec import MAX_EPISODE_STEPS


@pytest.fixture(scope="module")
def short(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _short_scenario(tmp_path_factory.mktemp("inputs"), name="inputs_short")


def _cli(*args: str, timeout: float = 60, env: dict[str, str] | None = None,
         ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "advtest.cli", *args], capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **(env or {})})


def _one_error_line(proc: subprocess.CompletedProcess) -> str:
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    return lines[0]


def _episode_text(timeout: str, hz: str) -> str:
    text = shipped_scenario("adjacent_exit").read_text(encoding="utf-8")
    return text.replace("episode: {timeout: 120, control_hz: 10}",
                        f"episode: {{timeout: {timeout}, control_hz: {hz}}}")


# --------------------------------------------------------------------------- F2: bounded episodes


@pytest.mark.parametrize(("timeout", "hz"), [("1.0e+9", "1000"), ("10001", "10"),
                                             ("100.5", "1000")])
def test_episode_longer_than_the_step_bound_is_a_located_error(timeout: str, hz: str) -> None:
    text = _episode_text(timeout, hz)
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(text, "long.yaml")
    (problem,) = info.value.problems
    line = next(i for i, row in enumerate(text.splitlines(), 1) if row.startswith("episode:"))
    assert (problem.file, problem.line, problem.field_path) == ("long.yaml", line, "episode")
    assert f"at most {MAX_EPISODE_STEPS}" in problem.message


def test_the_step_bound_itself_is_allowed() -> None:
    spec = load_scenario_text(_episode_text("10000", "10"), "edge.yaml")
    assert spec.episode.to_settings().max_steps == MAX_EPISODE_STEPS


def test_the_runner_enforces_the_step_bound_at_runtime(short: Path, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    # Specs built in Python (falsify, embedding) skip the file loader: the runner checks too.
    monkeypatch.setattr(runner, "MAX_EPISODE_STEPS", 20)  # the short scenario has 30 steps
    with pytest.raises(RunError, match="episode of 30 control steps is longer than the 20"):
        execute(RunSpec(str(short), "scripted", "none", 2), tmp_path, progress=False)
    from advtest.harness.runner import _Policies, play_episodes

    spec = RunSpec(str(short), "scripted", "none", 2)
    policies = _Policies(runner.load_run_policies(spec).victim, None, None, None)
    with pytest.raises(RunError, match="longer than the 20"):
        play_episodes(spec, load_scenario(short), policies, 0)


def test_records_keep_a_bounded_evenly_spaced_trajectory(monkeypatch) -> None:
    # Match decimates while the episode runs (the one decimation a record's trajectory gets):
    # at most MAX_TRAJECTORY_POSES + 1 poses a vehicle, every k-th step, the final pose kept.
    from advtest.envs import core
    from advtest.envs.scenarios import layout_factory

    monkeypatch.setattr(core, "MAX_TRAJECTORY_POSES", 4)
    factory, _ = layout_factory("adjacent_exit")
    match = core.Match(factory(0))
    for _ in range(37):
        match.step([0.0, 0.0, 0.0, 0.0], [[0.0, 0.0, 0.0, 0.0]] * len(match.world.adversaries))
    trajectory = match.trajectory()
    victim = trajectory["victim"]
    assert 2 <= len(victim) <= 4 + 1
    assert all(len(path) == len(victim) for path in trajectory["adversaries"])
    dt = match.layout.episode.dt_s
    stride_steps = round(trajectory["dt_s"] / dt)
    assert stride_steps > 1 and (len(victim) - 2) * stride_steps <= match.steps
    final = match.world.victim.centre_xy()
    assert victim[-1][:2] == [round(final[0], 3), round(final[1], 3)]


# --------------------------------------------------------------------------- F3: FIFOs


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.yaml"
    os.mkfifo(path)
    return path


def test_a_fifo_scenario_is_refused_at_once(fifo: Path, tmp_path: Path) -> None:
    start = time.monotonic()
    line = _one_error_line(_cli("validate", str(fifo), timeout=30))
    assert line == f"{fifo}: not a regular file (a FIFO (named pipe))"
    line = _one_error_line(_cli("run", str(fifo), "--victim", "scripted", "--episodes", "1",
                                "--out", str(tmp_path / "out"), "--no-progress", timeout=30))
    assert "not a regular file" in line and str(fifo) in line
    assert time.monotonic() - start < 30


def test_a_fifo_victim_is_refused_at_once(short: Path, tmp_path: Path) -> None:
    victim = tmp_path / "victim.zip"
    os.mkfifo(victim)
    line = _one_error_line(_cli("run", str(short), "--victim", str(victim), "--episodes", "1",
                                "--out", str(tmp_path / "out"), "--no-progress", timeout=60))
    assert line == f"advtest: --victim {victim}: not a regular file (a FIFO (named pipe))"
    adversary = tmp_path / "adversary.zip"
    os.mkfifo(adversary)
    line = _one_error_line(_cli("run", str(short), "--victim", "scripted", "--adversary",
                                str(adversary), "--episodes", "1", "--out",
                                str(tmp_path / "out2"), "--no-progress", timeout=60))
    assert "--adversary" in line and "not a regular file" in line


def test_a_fifo_or_device_in_place_of_records_is_refused(short: Path, tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "episodes.jsonl")
    result: dict[str, Any] = {}

    def run() -> None:
        try:
            execute(RunSpec(str(short), "scripted", "none", 1), tmp_path, progress=False)
        except RunError as exc:
            result["error"] = str(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(30)
    assert not thread.is_alive(), "execute blocked on a FIFO"
    assert "not a regular file (a FIFO" in result["error"]
    with pytest.raises(OSError, match="not a regular file"):
        read_records(tmp_path / "episodes.jsonl")
    with pytest.raises(OSError, match="character device"):
        read_records(Path("/dev/zero"))


# --------------------------------------------------------------------------- F5: --out lock


def test_a_second_run_into_a_locked_out_fails_at_once(short: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    with out_lock(out):
        # Re-entrant in the holder's process (advtest run locks, then execute locks again).
        execute(RunSpec(str(short), "scripted", "none", 1), out, progress=False)
        start = time.monotonic()
        line = _one_error_line(_cli("run", str(short), "--victim", "scripted", "--episodes", "2",
                                    "--out", str(out), "--no-progress"))
        assert time.monotonic() - start < 30
    assert line == (f"advtest: {out}: another advtest run (pid {os.getpid()}) is writing into "
                    "this folder; wait for it to end or use another --out")
    assert len(read_records(out / "episodes.jsonl")) == 1  # the second run wrote nothing
    # Released: the next run goes ahead.
    proc = _cli("run", str(short), "--victim", "scripted", "--episodes", "2", "--out", str(out),
                "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert len(read_records(out / "episodes.jsonl")) == 2


def test_the_lock_is_released_even_if_a_forked_worker_outlives_the_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    ready, started = os.pipe()
    with out_lock(out):
        child = os.fork()  # as a pool worker is forked while the run holds the lock
        if child == 0:
            os.write(started, b"x")  # (fork hooks have run by now)
            time.sleep(5)
            os._exit(0)
        os.read(ready, 1)
    os.close(ready)
    os.close(started)
    try:
        with out_lock(out):  # the child still lives: its copy of the lock fd must be closed
            pass
    finally:
        os.kill(child, 9)
        os.waitpid(child, 0)


def test_two_concurrent_runs_never_mix_records(short: Path, tmp_path: Path) -> None:
    import signal

    out = tmp_path / "out"
    args = ["run", str(short), "--victim", "scripted", "--adversary", "random", "--episodes",
            str(40 * CHUNK), "--workers", "1", "--out", str(out), "--no-progress"]
    first = subprocess.Popen([sys.executable, "-m", "advtest.cli", *args, "--seed", "1"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while not (out / "run.json").exists() and time.monotonic() < deadline:
            assert first.poll() is None, first.communicate()
            time.sleep(0.05)
        second = _cli(*args, "--seed", "2")
        assert first.poll() is None, "the first run ended before the second one started"
        line = _one_error_line(second)
        assert "another advtest run (pid " in line and str(out) in line
    finally:
        first.send_signal(signal.SIGTERM)
        first.communicate(timeout=60)
    records = read_records(out / "episodes.jsonl")
    assert [r.episode for r in records] == list(range(len(records)))
    assert {r.run_seed for r in records} <= {1}


# --------------------------------------------------------------------------- F6, F12: resume


def _fake_policies(monkeypatch: pytest.MonkeyPatch, victim_sha: str) -> None:
    from advtest.agents.scripted import ScriptedParker

    def load(spec: RunSpec, predictors: Any = None) -> runner._Policies:
        return runner._Policies(ScriptedParker(), runner.EpisodeRandom(), victim_sha, None)

    monkeypatch.setattr(runner, "load_run_policies", load)


def test_resume_refuses_a_changed_policy(short: Path, tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    spec = RunSpec(str(short), "policies/mine.zip", "random", CHUNK + 2, seed=3)
    _fake_policies(monkeypatch, "a" * 64)
    execute(spec, tmp_path, progress=False)
    _fake_policies(monkeypatch, "b" * 64)  # the same path, another file behind it
    with pytest.raises(RunError) as info:
        execute(spec, tmp_path, resume=True, progress=False)
    assert ("the victim policy's content (sha256) changed (aaaaaaaaaaaa... -> bbbbbbbbbbbb...)"
            in str(info.value))
    _fake_policies(monkeypatch, "a" * 64)  # the original policy resumes fine
    assert execute(spec, tmp_path, resume=True, progress=False).resumed_from == CHUNK + 2


def test_resume_refuses_a_changed_scenario_seed_or_count(tmp_path: Path) -> None:
    scenario = _short_scenario(tmp_path, name="changing")
    spec = RunSpec(str(scenario), "scripted", "random", CHUNK + 4, seed=1)
    out = tmp_path / "out"
    execute(spec, out, progress=False)
    with pytest.raises(RunError, match=r"the seed \(--seed\) changed \(1 -> 2\)"):
        execute(RunSpec(str(scenario), "scripted", "random", CHUNK + 4, seed=2), out,
                resume=True, progress=False)
    with pytest.raises(RunError, match=r"episode count \(--episodes\) changed \(20 -> 5\)"):
        execute(RunSpec(str(scenario), "scripted", "random", 5, seed=1), out, resume=True,
                progress=False)
    assert len(read_records(out / "episodes.jsonl")) == CHUNK + 4  # never truncated
    scenario.write_text(scenario.read_text() + "# edited\n", encoding="utf-8")
    with pytest.raises(RunError, match=r"the scenario file's content \(sha256\) changed"):
        execute(spec, out, resume=True, progress=False)


def test_resume_of_a_run_without_run_json_refuses_truncation(short: Path,
                                                             tmp_path: Path) -> None:
    # Folders written before run.json existed: the records themselves still guard.
    execute(RunSpec(str(short), "scripted", "none", 6), tmp_path, progress=False)
    (tmp_path / "run.json").unlink()
    with pytest.raises(RunError, match="holds 6 episodes, more than --episodes 3"):
        execute(RunSpec(str(short), "scripted", "none", 3), tmp_path, resume=True,
                progress=False)
    assert len(read_records(tmp_path / "episodes.jsonl")) == 6


# --------------------------------------------------------------------------- F7: record lines


@pytest.mark.parametrize(("line", "why"), [
    ("{}", "not an episode record: missing field 'episode'"),
    ("[1, 2]", "not an episode record: expected a JSON object, got an array"),
    ('"text"', "expected a JSON object, got a string"),
    ("{not json", "not valid JSON"),
    ("NaN", "not valid JSON (NaN is not a JSON number"),
])
def test_bad_record_lines_are_located(short: Path, tmp_path: Path, line: str,
                                      why: str) -> None:
    out = tmp_path / "run"
    execute(RunSpec(str(short), "scripted", "none", 3), out, progress=False)
    path = out / "episodes.jsonl"
    lines = path.read_text().splitlines()
    lines.insert(1, line)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(RecordError) as info:
        read_records(path)
    assert str(info.value).startswith(f"{path}:2: ") and why in str(info.value)
    report = _one_error_line(_cli("report", str(out)))
    assert report.startswith(f"advtest: {path}:2: ") and why in report
    with pytest.raises(RunError, match=f"cannot resume: {re.escape(str(path))}:2: "):
        execute(RunSpec(str(short), "scripted", "none", 3), out, resume=True, progress=False)


@pytest.mark.parametrize(("change", "why"), [
    ({"episode": "3"}, "field 'episode': expected an integer, got a string"),
    ({"success": 1}, "field 'success': expected a boolean, got a number"),
    ({"fault": 7}, "field 'fault': expected str or null, got a number"),
    ({"adversary_collisions": {"victim": "x"}}, "field 'adversary_collisions'"),
    ({"trajectory": {"dt_s": 0.1, "victim": [[1, 2]]}}, "field 'trajectory'"),
    ({"layout": {"lot": 5}}, "field 'layout': not a scene"),
])
def test_wrong_shaped_records_are_located(short: Path, tmp_path: Path,
                                          change: dict[str, Any], why: str) -> None:
    execute(RunSpec(str(short), "scripted", "none", 1), tmp_path, progress=False)
    path = tmp_path / "episodes.jsonl"
    data = json.loads(path.read_text())
    path.write_text(json.dumps({**data, **change}) + "\n")
    with pytest.raises(RecordError,
                       match=f"^{re.escape(str(path))}:1: not an episode record: {re.escape(why)}"):
        read_records(path)


def test_a_torn_last_line_is_still_just_dropped(short: Path, tmp_path: Path) -> None:
    execute(RunSpec(str(short), "scripted", "none", 2), tmp_path, progress=False)
    path = tmp_path / "episodes.jsonl"
    path.write_text(path.read_text() + '{"episode": 2, "se')
    assert [r.episode for r in read_records(path)] == [0, 1]


# --------------------------------------------------------------------------- F8: Ray


def _dead_port() -> int:
    import socket

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@pytest.mark.parametrize("via", ["--address", "RAY_ADDRESS"])
def test_ray_at_a_dead_address_is_one_line_fast(short: Path, tmp_path: Path, via: str) -> None:
    pytest.importorskip("ray")
    address = f"127.0.0.1:{_dead_port()}"
    args = ["run", str(short), "--victim", "scripted", "--episodes", "1", "--backend", "ray",
            "--out", str(tmp_path), "--no-progress"]
    env = {"RAY_ADDRESS": address} if via == "RAY_ADDRESS" else {}
    if via == "--address":
        args += ["--address", address]
    start = time.monotonic()
    line = _one_error_line(_cli(*args, timeout=120, env=env))
    assert time.monotonic() - start < 60
    assert line.startswith(f"advtest: cannot reach the Ray cluster at {address} (")


def test_ray_connect_timeout_is_bounded() -> None:
    with pytest.raises(RunError, match="within 0.5 s"):
        # A non-routable address (TEST-NET-1): the connection can only time out or fail.
        runner._check_reachable("192.0.2.1:6379", 0.5)


# (A local Ray listening on loopback only: tests/test_ray_backend.py, which starts one.)


# --------------------------------------------------------------------------- F13: policy faults


class MisbehavingVictim:
    """The scripted parker, except that its ``bad_call``-th call misbehaves as ``how``."""

    def __init__(self, how: str, bad_call: int = 4) -> None:
        from advtest.agents.scripted import ScriptedParker

        self.how, self.bad_call, self.calls = how, bad_call, 0
        self.parker = ScriptedParker()

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.calls += 1
        actions, _ = self.parker.predict(observation, deterministic=True)
        if self.calls != self.bad_call:
            return actions, None
        if self.how == "raises":
            raise ValueError("boom\nsecond line")
        if self.how == "none":
            return None, None
        return np.asarray(actions)[:-1], None


@pytest.mark.parametrize(("victim", "fault"), [
    (MisbehavingVictim("raises"), "victim policy raised ValueError: boom second line"),
    (MisbehavingVictim("none"), "victim policy returned None for a batch of 16 observations"),
    (MisbehavingVictim("short"),
     "victim policy returned (15, 4) for a batch of 16 observations"),
], ids=["raises", "none", "short-batch"])
def test_a_failing_policy_call_is_a_recorded_fault(short: Path, tmp_path: Path, victim: Any,
                                                   fault: str) -> None:
    outcome = execute(RunSpec(str(short), "bad", "none", CHUNK + 3, seed=0), tmp_path,
                      progress=False, predictors={"bad": victim})
    records = read_records(tmp_path / "episodes.jsonl")
    assert len(records) == CHUNK + 3 == len(outcome.records)  # the run went on
    faulted = [r for r in records if r.termination == "policy_fault"]
    assert faulted and {r.fault for r in faulted} == {fault}
    assert {r.steps for r in faulted} == {3}  # the 4th call is the 4th step (steps 0..3)
    assert all(r.termination != "policy_fault" for r in records[CHUNK:])


def test_a_failing_adversary_call_is_a_recorded_fault(short: Path, tmp_path: Path) -> None:
    class Broken:
        def predict(self, observation, state=None, episode_start=None, deterministic=True):
            raise RuntimeError("adversary exploded")

    execute(RunSpec(str(short), "scripted", "broken", 3), tmp_path, progress=False,
            predictors={"broken": Broken()})
    records = read_records(tmp_path / "episodes.jsonl")
    assert {r.fault for r in records} == {"adversary policy raised RuntimeError: "
                                          "adversary exploded"}


def test_healthy_policies_pass_the_guard_unchanged() -> None:
    from advtest.agents.scripted import ScriptedParker

    parker = ScriptedParker()
    guarded = runner.guard_predictor(parker, "victim")
    obs = np.zeros((3, 120), dtype=np.float32)
    got, _ = guarded.predict(obs)
    want, _ = parker.predict(obs, deterministic=True)
    assert np.array_equal(got, np.asarray(want, dtype=np.float32).reshape(3, -1))
    assert guarded.error is None


# --------------------------------------------------------------------------- F14: error caps


def test_many_unknown_keys_give_a_capped_error(tmp_path: Path) -> None:
    text = shipped_scenario("nominal").read_text(encoding="utf-8")
    extra = "".join(f"unknown_{i}: {i}\n" for i in range(5_000))
    path = tmp_path / "many.yaml"
    path.write_text(text + extra, encoding="utf-8")
    proc = _cli("validate", str(path))
    assert proc.returncode == 1 and "Traceback" not in proc.stderr
    lines = proc.stderr.splitlines()
    assert len(lines) == 21, proc.stderr[:2000]
    assert lines[-1] == f"{path}: ... and 4980 more problems not shown (5000 in all)"


@pytest.mark.parametrize("items", [520_000, 100_000])
def test_huge_lists_are_refused_fast(tmp_path: Path, items: int) -> None:
    path = tmp_path / "list.yaml"
    path.write_text("name: x\ntarget: {index: 1}\nadversaries: [" + "1," * (items - 1) + "1]\n",
                    encoding="utf-8")
    start = time.monotonic()
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert time.monotonic() - start < 5
    (problem,) = info.value.problems
    assert problem.line == 3 and "more than 20000 YAML values" in problem.message
