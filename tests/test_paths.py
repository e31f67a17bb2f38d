"""Shipped defaults (scenarios, configs) resolve from the package, not from the current folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from advtest.cli import main
from advtest.paths import configs_dir, resolve_config, resolve_scenario, shipped_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_a_folder_named_like_a_shipped_scenario_does_not_shadow_it(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "nominal").mkdir()
    assert resolve_scenario("nominal") == shipped_scenario("nominal")
    (tmp_path / "mine").write_text("name: mine\n")
    assert resolve_scenario("mine") == Path("mine")  # a file of that name is used as given
    assert resolve_scenario("./nominal") == Path("./nominal")  # a path stays a path


def test_run_nominal_out_nominal(tmp_path, monkeypatch, capsys):
    # Was: "is a folder", and an empty episodes.jsonl (the worker re-resolved "nominal" after
    # the output folder of that name existed).
    monkeypatch.chdir(tmp_path)
    code = main(["run", "nominal", "--victim", "scripted", "--episodes", "2", "--workers", "1",
                 "--out", "./nominal", "--no-progress"])
    assert code == 0, capsys.readouterr().err
    lines = (tmp_path / "nominal" / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2
    assert json.loads(lines[0])["scenario_path"] == "nominal"  # what the user typed
    results = json.loads((tmp_path / "nominal" / "results.json").read_text())
    assert results["conditions"]["no adversary"]["episodes"] == 2


def test_configs_resolve_from_the_package(tmp_path, monkeypatch):
    assert configs_dir() == ROOT / "configs"
    assert (ROOT / "advtest" / "_shipped" / "configs").resolve() == (ROOT / "configs").resolve()
    monkeypatch.chdir(ROOT)
    # In a checkout the CLI's relative defaults stay as they were (manifests record them).
    assert resolve_config("configs/victim.yaml") == Path("configs/victim.yaml")
    monkeypatch.chdir(tmp_path)
    assert resolve_config("configs/victim.yaml") == ROOT / "configs" / "victim.yaml"
    assert resolve_config("hardening_rounds") == ROOT / "configs" / "hardening_rounds.yaml"
    # A path that is neither is left as typed, so that the error names it.
    assert resolve_config("elsewhere/victim.yaml") == Path("elsewhere/victim.yaml")
    assert resolve_config("configs/nope.yaml") == Path("configs/nope.yaml")
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "victim.yaml").write_text("a: 1\n")
    assert resolve_config("configs/victim.yaml") == Path("configs/victim.yaml")  # the user's


@pytest.mark.parametrize("name", sorted(p.stem for p in (ROOT / "configs").glob("*.yaml")))
def test_every_shipped_config_resolves_by_stem(name):
    assert resolve_config(name).read_bytes() == (ROOT / "configs" / f"{name}.yaml").read_bytes()
