"""Fault injection: kill points x signals x worker counts, each resumed to identical records.

Every case starts ``advtest run`` in its own process group, waits for a kill point, delivers a
signal the way a real operator or supervisor does, then checks that

- the process ends (and its exit code and message, when it can give one),
- no worker process outlives it (SIGTERM / SIGKILL reach the main pid only: without
  ``PR_SET_PDEATHSIG`` the pool workers were orphaned, deadlocked, for minutes),
- ``episodes.jsonl`` is a consistent prefix, and ``--resume`` completes it to the exact bytes
  of an uninterrupted run.

Kill points: ``startup`` (before any record exists) and ``first-records`` (the first chunk
written, the others in flight). Signals: SIGINT to the process group (Ctrl-C in a terminal),
SIGTERM to the main pid (``kill PID``, ``Popen.terminate()``, systemd) and SIGKILL to the main
pid (the OOM killer). A killed *worker* is covered in process by
``tests/test_reliability.py::test_killed_worker_is_a_run_error_and_resume_completes_it``; the
Ray backend by ``tests/test_ray_backend.py`` (a local Ray costs tens of seconds to start, so
it is not multiplied by this matrix).

Episodes use the 3 s copy of ``adjacent_exit`` with the scripted victim, so each case takes a
few seconds.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from test_reliability import _short_scenario

from advtest.harness.runner import CHUNK, RunError, RunSpec, execute

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="reads /proc to find worker processes")

EPISODES = 8 * CHUNK
SEED = 4


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _short_scenario(tmp_path_factory.mktemp("faults"), name="fault_matrix")


@pytest.fixture(scope="module")
def reference(scenario: Path, tmp_path_factory: pytest.TempPathFactory) -> bytes:
    out = tmp_path_factory.mktemp("reference")
    execute(RunSpec(str(scenario), "scripted", "random", EPISODES, seed=SEED), out,
            workers=1, progress=False)
    return (out / "episodes.jsonl").read_bytes()


def _default_sigint() -> None:
    # As in a terminal (a background test run has SIGINT ignored, and children inherit it).
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _children(pid: int) -> list[int]:
    """Live (non-zombie) processes whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat[stat.rindex(")") + 2:].split()[0] != "Z"


def _wait_for(predicate: Any, timeout_s: float, step_s: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(step_s)
    return predicate()


CASES = [
    # (kill point, signal, to the group?, workers)
    ("first-records", signal.SIGINT, True, 1),
    ("first-records", signal.SIGINT, True, 2),
    ("first-records", signal.SIGTERM, False, 1),
    ("first-records", signal.SIGTERM, False, 2),
    ("first-records", signal.SIGKILL, False, 2),
    ("startup", signal.SIGTERM, False, 2),
    ("startup", signal.SIGKILL, False, 2),
]


@pytest.mark.parametrize(("point", "sig", "group", "workers"), CASES,
                         ids=[f"{p}-{s.name}-{'group' if g else 'pid'}-w{w}"
                              for p, s, g, w in CASES])
def test_fault_matrix(scenario: Path, reference: bytes, tmp_path: Path, point: str,
                      sig: signal.Signals, group: bool, workers: int) -> None:
    out = tmp_path / "run"
    records = out / "episodes.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "advtest.cli", "run", str(scenario), "--victim", "scripted",
         "--adversary", "random", "--episodes", str(EPISODES), "--seed", str(SEED),
         "--workers", str(workers), "--out", str(out), "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_default_sigint)
    try:
        if point == "first-records":
            reached = _wait_for(lambda: proc.poll() is not None or (
                records.exists() and records.stat().st_size > 0), 90)
        else:  # startup: the run folder is locked, workers may or may not be up yet
            reached = _wait_for(lambda: proc.poll() is not None or (out / "run.json").exists(),
                                90, step_s=0.01)
        assert reached and proc.poll() is None, proc.communicate()
        workers_seen = _children(proc.pid)
        if group:
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    # No worker outlives the main process, whatever the signal.
    orphans_gone = _wait_for(lambda: not any(_alive(pid) for pid in workers_seen), 15)
    orphans = [pid for pid in workers_seen if _alive(pid)]
    for pid in orphans:  # do not leave them to the machine when this fails
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
    assert orphans_gone, f"orphaned workers: {orphans}"
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL
    else:
        assert proc.returncode == (130 if sig == signal.SIGINT else 143), stderr
        assert "Traceback" not in stderr + stdout, stderr
        assert ("interrupted" if sig == signal.SIGINT else "terminated") in stderr
        assert "--resume" in stderr

    # A consistent prefix (a SIGKILL may tear the last line; resume drops it).
    lines = records.read_bytes().split(b"\n") if records.exists() else [b""]
    complete = [line for line in lines[:-1]]
    assert [json.loads(line)["episode"] for line in complete] == list(range(len(complete)))
    assert len(complete) < EPISODES
    if point == "first-records":
        assert complete, "the kill point was after the first records"

    outcome = execute(RunSpec(str(scenario), "scripted", "random", EPISODES, seed=SEED), out,
                      resume=True, workers=1, progress=False)
    assert outcome.resumed_from == len(complete)
    assert records.read_bytes() == reference


def test_resume_after_a_kill_refuses_a_changed_episode_count(scenario: Path,
                                                            tmp_path: Path) -> None:
    spec = RunSpec(str(scenario), "scripted", "random", 2 * CHUNK, seed=SEED)
    execute(spec, tmp_path, workers=1, progress=False)
    with pytest.raises(RunError, match=r"episode count \(--episodes\) changed \(32 -> 20\)"):
        execute(RunSpec(str(scenario), "scripted", "random", 20, seed=SEED), tmp_path,
                resume=True, workers=1, progress=False)
    assert len((tmp_path / "episodes.jsonl").read_text().splitlines()) == 2 * CHUNK
