"""The Ray backend gives the same records as local workers (CI installs the ``ray`` extra)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from advtest.harness.runner import RunError, RunSpec, execute, ray_init
from advtest.paths import shipped_scenario

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    # The runner's own start: pinned to loopback, never the machine's external interface.
    ray_init(None, 2)
    yield
    ray.shutdown()


def test_local_ray_listens_on_loopback_only(local_ray) -> None:
    addresses = {node["NodeManagerAddress"] for node in ray.nodes() if node["Alive"]}
    assert addresses == {"127.0.0.1"}
    assert ray.get_runtime_context().gcs_address.startswith("127.0.0.1:")
    psutil = pytest.importorskip("psutil")
    listening = set()
    for process in psutil.Process().children(recursive=True):
        try:
            connections = process.net_connections(kind="inet")
        except (psutil.NoSuchProcess, psutil.AccessDenied):
            continue
        listening |= {c.laddr.ip for c in connections if c.status == psutil.CONN_LISTEN}
    assert listening, "no listening Ray sockets found"
    assert listening <= {"127.0.0.1", "::ffff:127.0.0.1"}, listening


class CrashingVictim:
    """Kills the Ray worker process that plays it (never the test process)."""

    def __init__(self, parent_pid: int) -> None:
        self.parent_pid = parent_pid

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        if os.getpid() != self.parent_pid:
            os._exit(1)
        raise AssertionError("played in the test process")


def test_a_crashing_ray_worker_is_one_line(local_ray, tmp_path: Path) -> None:
    spec = RunSpec(str(shipped_scenario("adjacent_exit")), "crash", "none", episodes=2)
    with pytest.raises(RunError) as info:
        execute(spec, tmp_path, backend="ray", workers=2, progress=False,
                predictors={"crash": CrashingVictim(os.getpid())})
    message = str(info.value)
    assert "\n" not in message and len(message) < 400, message
    assert message.startswith("Ray failed while playing episodes 0..1 (")
    assert "rerun with --resume" in message


def test_ray_and_local_records_are_identical(local_ray, tmp_path: Path) -> None:
    spec = RunSpec(str(shipped_scenario("adjacent_exit")), "scripted", "random", episodes=40,
                   seed=11)
    execute(spec, tmp_path / "ray", backend="ray", workers=2, progress=False)
    execute(spec, tmp_path / "local", backend="local", workers=2, progress=False)
    ray_lines = (tmp_path / "ray" / "episodes.jsonl").read_text().splitlines()
    local_lines = (tmp_path / "local" / "episodes.jsonl").read_text().splitlines()
    assert len(ray_lines) == 40
    assert ray_lines == local_lines


def test_attack_trains_two_adversaries_as_ray_tasks_and_keeps_the_strongest(local_ray, tmp_path):
    import yaml

    from advtest.attack import attack_campaign

    tiny = {"seed": 3, "vec_env": "batched", "n_envs": 4, "net_arch": [16, 16],
            "ppo": {"total_timesteps": 64, "learning_rate": 0.0003, "n_steps": 16,
                    "batch_size": 32, "n_epochs": 1, "gamma": 0.99, "gae_lambda": 0.95,
                    "clip_range": 0.2, "ent_coef": 0.0, "log_std_init": -0.5,
                    "checkpoint_every": 64},
            "eval": {"episodes": 2, "every": 64, "final_episodes": 2}}
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(tiny))
    campaign = attack_campaign("adjacent_exit", "scripted", "zero-sum", seeds=2, config=config,
                               cache=tmp_path / "cache", backend="ray", workers=2,
                               held_out_episodes=4, log=lambda *_: None)
    assert len(campaign.attacks) == 2
    assert len({a.key for a in campaign.attacks}) == 2  # one cache entry per seed
    assert all(a.path.is_file() for a in campaign.attacks)
    i = campaign.attacks.index(campaign.best)
    assert campaign.held_out_success[i] == min(campaign.held_out_success)
