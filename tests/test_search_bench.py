"""``advtest search-bench``: every method on one budget, its figures, the table and the guards."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from advtest.cli import main
from advtest.commands.search_bench import search_bench_command
from advtest.scenario.free import free_parameters, spec_search_data
from advtest.scenario.loader import load_scenario
from advtest.search_bench import (
    DEFAULT_METHODS,
    METHODS,
    SUMMARISED,
    VERIFAI_SAMPLERS,
    benchmark,
    ce_stages,
    search_ce,
    search_cma,
    search_falsify,
    search_verifai,
    training_cost,
    unit_rows,
    verifai_robustness,
    verifai_space,
)

ROOT = Path(__file__).resolve().parents[1]
# The scripted parker hits the wall in every episode of the narrow aisle: every method finds
# failures there.
NARROW = ROOT / "scenarios" / "family" / "narrow_aisle.yaml"


def test_every_method_spends_the_budget_and_counts_its_failures(tmp_path):
    results = search_bench_command(scenario=str(NARROW), victim="scripted", budget=8, seeds=1,
                                   out=tmp_path / "out", progress=False)
    saved = json.loads((tmp_path / "out" / "results.json").read_text())
    assert saved["setup"]["budget"] == 8 and saved["setup"]["victim"] == "scripted"
    assert "process_time" in saved["provenance"]["cpu_time"]
    methods = saved["methods"]
    assert set(methods) | set(saved["skipped"]) == set(DEFAULT_METHODS)
    assert "verifai-bo" not in DEFAULT_METHODS and "verifai-bo" in METHODS
    assert "random" in methods and "falsify" in methods and "cross-entropy" in methods
    for name, entry in methods.items():
        (seed0,) = entry["per_seed"]
        assert seed0["episodes_played"] == 8, name  # the same budget for every method
        assert seed0["failures"] == 8, name
        assert seed0["modes"] and all(m.startswith("victim_collision-wall") for m in seed0["modes"])
        assert seed0["causes"] == ["hit_wall"]
        assert seed0["first_failure_episode"] == 0
        assert seed0["impact_speed_mean_m_s"] > 0
        summary = entry["summary"]
        for key, _ in SUMMARISED:
            assert key in summary
        assert summary["failures_per_1000_episodes"]["mean"] == pytest.approx(
            1000 * 8 / seed0["cost_episodes"], rel=1e-3)
    assert methods["random"]["summary"]["failures_per_1000_episodes"]["mean"] == 1000.0
    for kind in ("zero-sum", "safe"):  # training counted: far more than 8 episodes of cost
        seed0 = methods[kind]["per_seed"][0]
        assert seed0["training_episodes"] > 1000
        assert seed0["notes"]["training_env_steps"] == training_cost(kind)["env_steps"]
    report = (tmp_path / "out" / "report.md").read_text()
    header = next(line for line in report.splitlines() if line.startswith("| method"))
    assert all(label in header for _, label in SUMMARISED)
    assert all(f"| {name} |" in report for name in methods)
    assert (tmp_path / "out" / "failure_rates.svg").read_text().startswith("<svg")
    assert results["out"] == str(tmp_path / "out")


def test_the_searches_are_deterministic_by_seed():
    spec = load_scenario(NARROW)
    searches = [search_falsify, search_ce]
    try:
        import cma  # noqa: F401
        searches.append(search_cma)
    except ImportError:
        pass
    for search in searches:
        runs = [search(spec, victim="scripted", adversary="none", budget=6, seed=1)[0]
                for _ in range(2)]
        assert len(runs[0]) == 6
        assert [(r.layout, r.position_error_m) for r in runs[0]] == [
            (r.layout, r.position_error_m) for r in runs[1]], search.__name__


def test_training_cost_follows_the_init_chain():
    zero_sum, safe = training_cost("zero-sum"), training_cost("safe")
    assert safe["policies"] == ["adversary_safe.zip", "adversary_zero_sum.zip"]
    assert safe["env_steps"] > zero_sum["env_steps"] > 0


def test_unit_rows_map_the_cube_onto_each_parameter():
    parameters = free_parameters(spec_search_data(load_scenario(NARROW)))
    rows = unit_rows(parameters, np.array([[0.0] * len(parameters), [1.0] * len(parameters)]))
    for j, parameter in enumerate(parameters):
        if parameter.kind == "uniform":
            assert rows[:, j].tolist() == [float(parameter.args[0]), float(parameter.args[1])]
        else:
            assert rows[:, j].tolist() == [0, len(parameter.values) - 1]
    assert ce_stages(8) == 1 and ce_stages(300) == 5


def test_guards(tmp_path, capsys):
    with pytest.raises(ValueError, match="does not write over files git tracks"):
        search_bench_command(scenario=str(NARROW), victim="scripted", budget=1, seeds=1,
                             out=ROOT / "reports" / "study", progress=False)
    with pytest.raises(ValueError, match="unknown method"):
        search_bench_command(scenario=str(NARROW), methods=["annealing"], out=tmp_path)
    assert main(["search-bench", "--publish", "--out", str(tmp_path / "o")]) != 0
    assert "drop --out" in capsys.readouterr().err


def test_verifai_methods_are_skipped_with_a_note_without_the_package(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "verifai", None)  # import verifai raises ImportError
    out = benchmark(load_scenario(NARROW), str(NARROW), victim="scripted", adversary="none",
                    budget=2, seeds=1, methods=["random", "verifai-ce"])
    assert list(out["methods"]) == ["random"]
    assert "verifai" in out["skipped"]["verifai-ce"]
    assert "advtest[verifai]" in out["skipped"]["verifai-ce"]


def test_verifai_robustness_is_negative_exactly_for_failures():
    assert verifai_robustness(1.0, True) == -1.0
    assert verifai_robustness(0.999, False) == pytest.approx(0.001)
    assert verifai_robustness(0.0, False) == 1.0


def test_verifai_samplers_search_the_free_parameters_deterministically():
    pytest.importorskip("verifai")
    spec = load_scenario(NARROW)
    parameters = free_parameters(spec_search_data(spec))
    space = verifai_space(parameters)
    assert len(space.namedFeatures) == len(parameters)
    played = {}
    for method in ("verifai-halton", "verifai-ce", "verifai-sa"):
        runs = [search_verifai(spec, victim="scripted", adversary="none", budget=5, seed=2,
                               method=method) for _ in range(2)]
        records, notes = runs[0]
        assert len(records) == 5 and notes["sampler"] == VERIFAI_SAMPLERS[method]
        assert all(not r.success for r in records), method  # the scripted parker always fails
        assert [(r.layout, r.position_error_m) for r in records] == [
            (r.layout, r.position_error_m) for r in runs[1][0]], method
        played[method] = records
    # Halton: a different stretch of the sequence per seed.
    other = search_verifai(spec, victim="scripted", adversary="none", budget=5, seed=3,
                           method="verifai-halton")[0]
    assert [r.layout for r in other] != [r.layout for r in played["verifai-halton"]]
