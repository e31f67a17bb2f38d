"""The Ray backend gives the same records as local workers (CI installs the ``ray`` extra)."""

from __future__ import annotations

from pathlib import Path

import pytest

from advtest.harness.runner import RunSpec, execute
from advtest.paths import shipped_scenario

ray = pytest.importorskip("ray")


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False,
             ignore_reinit_error=True)
    yield
    ray.shutdown()


def test_ray_and_local_records_are_identical(local_ray, tmp_path: Path) -> None:
    spec = RunSpec(str(shipped_scenario("adjacent_exit")), "scripted", "random", episodes=40,
                   seed=11)
    execute(spec, tmp_path / "ray", backend="ray", workers=2, progress=False)
    execute(spec, tmp_path / "local", backend="local", workers=2, progress=False)
    ray_lines = (tmp_path / "ray" / "episodes.jsonl").read_text().splitlines()
    local_lines = (tmp_path / "local" / "episodes.jsonl").read_text().splitlines()
    assert len(ray_lines) == 40
    assert ray_lines == local_lines
