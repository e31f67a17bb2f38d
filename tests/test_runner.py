"""Runner: determinism across workers, resume, replay, results.json, study orchestration."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from advtest.commands.study import run_command, study_command
from advtest.harness.records import read_records, replay_command
from advtest.harness.runner import CHUNK, RunError, RunSpec, execute
from advtest.metrics import summarize
from advtest.paths import shipped_scenario

ADJ = str(shipped_scenario("adjacent_exit"))
NOM = str(shipped_scenario("nominal"))


def _lines(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("ref")
    execute(RunSpec(ADJ, "scripted", "random", episodes=40, seed=3), out, workers=1,
            progress=False)
    return out / "episodes.jsonl"


def test_records_are_complete_and_ordered(reference: Path) -> None:
    records = read_records(reference)
    assert [r.episode for r in records] == list(range(40))
    assert len({r.seed for r in records}) == 40
    for r in records:
        assert r.termination in ("success", "victim_collision", "timeout", "policy_fault")
        assert r.success == (r.termination == "success")
        assert r.steps > 0 and r.duration_s == pytest.approx(r.steps * 0.1)
        assert r.min_distance_av_m is not None and r.min_distance_av_m > 0
        assert len(r.trajectory["victim"]) >= 2 and len(r.trajectory["adversaries"]) == 1
        assert r.layout["scenario"] == "adjacent_exit"
    # The random car (held random actions) leaves its slot and often hits the scripted parker,
    # which yields only to what is dead ahead: some episodes succeed, many do not.
    rate = summarize(records)["success_rate"]
    assert 0.2 <= rate < 1.0


def test_same_records_for_any_worker_count(reference: Path, tmp_path: Path) -> None:
    execute(RunSpec(ADJ, "scripted", "random", episodes=40, seed=3), tmp_path, workers=2,
            progress=False)
    assert _lines(tmp_path / "episodes.jsonl") == _lines(reference)


def test_another_seed_gives_other_episodes(reference: Path, tmp_path: Path) -> None:
    execute(RunSpec(ADJ, "scripted", "random", episodes=CHUNK, seed=4), tmp_path,
            progress=False)
    assert _lines(tmp_path / "episodes.jsonl")[0] != _lines(reference)[0]


def test_resume_after_interruption_gives_the_uninterrupted_records(
    reference: Path, tmp_path: Path
) -> None:
    lines = _lines(reference)
    # An interrupted run: 21 complete records (not a chunk boundary) and a torn line.
    (tmp_path / "episodes.jsonl").write_text("\n".join(lines[:21]) + "\n" + lines[21][:50],
                                             encoding="utf-8")
    outcome = execute(RunSpec(ADJ, "scripted", "random", episodes=40, seed=3), tmp_path,
                      resume=True, progress=False)
    assert outcome.resumed_from == 21
    assert _lines(tmp_path / "episodes.jsonl") == lines


def test_a_resume_that_replays_nothing_reports_the_runs_wall_time(tmp_path: Path) -> None:
    spec = RunSpec(ADJ, "scripted", "random", episodes=CHUNK, seed=3)
    first = execute(spec, tmp_path, workers=1, progress=False)
    run_file = json.loads((tmp_path / "run.json").read_text())
    assert run_file["wall_time_s"] == pytest.approx(first.wall_time_s, abs=1e-3)
    again = execute(spec, tmp_path, resume=True, progress=False)
    assert again.resumed_from == CHUNK
    # Exactly the recorded time (rounded as run.json keeps it), not plus the resume's own.
    assert again.wall_time_s == run_file["wall_time_s"]
    assert json.loads((tmp_path / "run.json").read_text()) == run_file
    # A complete run of a partial last chunk replays nothing either.
    odd = RunSpec(ADJ, "scripted", "random", episodes=CHUNK + 3, seed=3)
    execute(odd, tmp_path / "odd", workers=1, progress=False)
    odd_file = json.loads((tmp_path / "odd" / "run.json").read_text())
    assert execute(odd, tmp_path / "odd", resume=True, progress=False).wall_time_s == \
        odd_file["wall_time_s"]
    # A fresh (not resumed) run over the same folder times itself only.
    (tmp_path / "run.json").write_text(json.dumps({**run_file, "wall_time_s": 1e6}))
    fresh = execute(spec, tmp_path, workers=1, progress=False)
    assert fresh.wall_time_s < 1e5


def test_a_resume_without_a_recorded_time_records_none(tmp_path: Path) -> None:
    """Records of unknown time (run.json lost its wall time): no resume claims to know it."""
    spec = RunSpec(ADJ, "scripted", "random", episodes=CHUNK + 3, seed=3)
    execute(spec, tmp_path, workers=1, progress=False)
    run_file = json.loads((tmp_path / "run.json").read_text())
    del run_file["wall_time_s"]
    (tmp_path / "run.json").write_text(json.dumps(run_file))
    for _ in range(2):
        again = execute(spec, tmp_path, resume=True, progress=False)
        assert again.wall_time_s > 0.0  # what this resume measured itself
        assert "wall_time_s" not in json.loads((tmp_path / "run.json").read_text())


def test_an_interrupted_session_keeps_its_time_for_the_resume(tmp_path: Path, monkeypatch) -> None:
    import advtest.harness.runner as runner

    spec = RunSpec(ADJ, "scripted", "random", episodes=2 * CHUNK, seed=3)
    real = runner._chunk_results

    def first_chunk_then_interrupt(*args, **kwargs):
        for i, chunk in enumerate(real(*args, **kwargs)):
            if i == 1:
                raise KeyboardInterrupt
            yield chunk

    monkeypatch.setattr(runner, "_chunk_results", first_chunk_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        execute(spec, tmp_path, workers=1, progress=False)
    first_s = json.loads((tmp_path / "run.json").read_text())["wall_time_s"]
    assert first_s > 0.0
    monkeypatch.setattr(runner, "_chunk_results", real)
    outcome = execute(spec, tmp_path, resume=True, progress=False)
    assert outcome.resumed_from == CHUNK
    assert outcome.wall_time_s > first_s  # both sessions' time


def test_resume_refuses_records_of_another_run(reference: Path, tmp_path: Path) -> None:
    (tmp_path / "episodes.jsonl").write_text(reference.read_text(encoding="utf-8"))
    with pytest.raises(RunError, match="another run"):
        execute(RunSpec(ADJ, "scripted", "random", episodes=40, seed=99), tmp_path,
                resume=True, progress=False)


def test_unwritable_out_is_a_clear_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(RunError, match="cannot write"):
        execute(RunSpec(NOM, "scripted", "none", episodes=2), blocker / "out", progress=False)


def test_replay_command_reproduces_an_episode(reference: Path, tmp_path: Path) -> None:
    record = read_records(reference)[21]
    command = replay_command(record)
    assert "--seed 3 --episode 21" in command
    replayed = run_command(ADJ, victim="scripted", adversary="random", episodes=1, seed=3,
                           workers=1, backend="local", out=tmp_path, resume=False, address=None,
                           episode=21, progress=False)
    assert replayed["trajectory"] == record.trajectory
    assert replayed["termination"] == record.termination


def test_run_writes_results_and_reports(tmp_path: Path) -> None:
    results = run_command(NOM, victim="scripted", adversary="none", episodes=CHUNK, seed=0,
                          workers=1, backend="local", out=tmp_path, resume=False, address=None,
                          progress=False)
    on_disk = json.loads((tmp_path / "results.json").read_text())
    assert on_disk == json.loads(json.dumps(results))
    (condition,) = on_disk["conditions"].values()
    assert condition["episodes"] == CHUNK and condition["seed"] == 0
    for key in ("success_rate", "success_rate_ci95", "alignment_error_deg", "reverse_changes",
                "collisions_all", "collisions_env", "victim_collision_rate", "block_time_steps",
                "timeout_rate"):
        assert key in condition["metrics"]
    assert condition["metrics"]["collisions_all"] == 0  # no adversary in nominal
    assert (tmp_path / "report.md").stat().st_size > 0
    assert (tmp_path / "report.html").stat().st_size > 0
    assert on_disk["provenance"]["advtest_version"]


def test_study_runs_conditions_and_names_missing_policies(tmp_path: Path, capsys) -> None:
    results = study_command(victim="scripted", episodes=CHUNK, seed=0, workers=1,
                            backend="local", out=tmp_path, resume=False, address=None,
                            progress=False)
    assert results is not None
    assert {"training", "random"} <= set(results["conditions"])
    for name in results["conditions"]:
        assert len(read_records(tmp_path / name / "episodes.jsonl")) == CHUNK
    from advtest.agents.policies import shipped_policy_path

    err = capsys.readouterr().err
    for kind in ("zero-sum", "safe"):
        if not shipped_policy_path(kind).exists():
            assert shipped_policy_path(kind).name in err
            assert kind not in results["conditions"]


def test_study_without_victim_says_what_is_missing(tmp_path: Path, capsys) -> None:
    missing = tmp_path / "no_such_victim.zip"
    assert study_command(victim=str(missing), episodes=1, seed=0, workers=1,
                         backend="local", out=tmp_path / "study", resume=False, address=None,
                         progress=False) is None
    err = capsys.readouterr().err
    assert "victim policy is missing" in err and str(missing) in err
    assert "advtest train victim" in err
    assert not (tmp_path / "study" / "results.json").exists()


def test_memory_keeps_only_a_few_trajectories(tmp_path: Path) -> None:
    from advtest.harness.runner import KEEP_TRAJECTORIES

    outcome = execute(RunSpec(NOM, "scripted", "none", episodes=3 * CHUNK, seed=1), tmp_path,
                      progress=False)
    with_trajectory = [r for r in outcome.records if r.trajectory]
    assert len(with_trajectory) <= 2 * KEEP_TRAJECTORIES
    assert outcome.records[0].trajectory  # the first ones, which reports draw, are kept
    on_disk = read_records(tmp_path / "episodes.jsonl")
    assert all(r.trajectory and r.layout for r in on_disk)  # the file keeps everything
