"""Shipped defaults resolve from a checkout and from an installed wheel."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_checkout_resolves_the_top_level_folders() -> None:
    from advtest.paths import policies_dir, scenarios_dir

    assert scenarios_dir() == ROOT / "scenarios"
    assert policies_dir() == ROOT / "policies"
    # The wheel's _shipped links point at the same folders.
    for kind in ("scenarios", "policies", "configs"):
        assert (ROOT / "advtest" / "_shipped" / kind).resolve() == (ROOT / kind).resolve()


@pytest.mark.slow
def test_wheel_ships_scenarios_policies_and_templates(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "-w", str(tmp_path), str(ROOT)], check=True,
                   capture_output=True, timeout=300)
    (wheel,) = tmp_path.glob("advtest-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for scenario in (ROOT / "scenarios").glob("*.yaml"):
        assert f"advtest/_shipped/scenarios/{scenario.name}" in names
    for policy in (ROOT / "policies").glob("*.zip"):
        assert f"advtest/_shipped/policies/{policy.name}" in names
    assert "advtest/_shipped/policies/MANIFEST.yaml" in names
    for config in (ROOT / "configs").glob("*.yaml"):
        assert f"advtest/_shipped/configs/{config.name}" in names
    assert "advtest/report/templates/report.html.j2" in names
    # Unpacked elsewhere, the package finds its shipped scenarios.
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    out = subprocess.run(
        [sys.executable, "-c", "import advtest.paths as p; print(p.scenarios_dir()); "
         "from advtest.scenario import load_scenario; "
         "print(load_scenario(p.shipped_scenario('nominal')).name)"],
        cwd=tmp_path, env={"PYTHONPATH": str(target), "PATH": "/usr/bin:/bin"},
        capture_output=True, text=True, timeout=120, check=True).stdout.split()
    assert out == [str(target / "advtest" / "_shipped" / "scenarios"), "nominal"]
