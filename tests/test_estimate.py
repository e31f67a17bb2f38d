"""advtest estimate: cross-entropy importance sampling of the victim's failure probability."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from advtest.cli import main
from advtest.estimate import (
    Proposal,
    ce_update,
    cross_entropy_estimate,
    importance_estimate,
    likelihood_ratios,
    mc_estimate,
    nominal_factors,
    sample_proposal,
)
from advtest.scenario.free import FreeParameter, free_parameters, spec_search_data
from advtest.scenario.loader import load_scenario

REPO = Path(__file__).resolve().parents[1]
P_TRUE = 0.03
PARAMETERS = [FreeParameter(("x",), "uniform", (0.0, 1.0)),
              FreeParameter(("side",), "choice", ("west", "east", "north"))]


def _synthetic(x, stage):
    # Failure when x > 0.97 (true p = 0.03), whatever the choice; a success scores x.
    failed = x[:, 0] > 1.0 - P_TRUE
    return np.where(failed, 1.0, x[:, 0]), failed


def test_a_factor_floor_keeps_the_support_and_the_weights_unbiased():
    # A categorical fit that all but dropped a value: the floor keeps its share of the draws.
    factors = nominal_factors(PARAMETERS)
    dropped = (factors[0], replace(factors[1], probs=(0.998, 0.001, 0.001), floor=0.3))
    proposal = Proposal(dropped, 0.1)
    x = sample_proposal(proposal, np.random.default_rng(1), 30_000)
    share = float(np.mean(x[:, 1] == 2.0))
    expected = 0.1 / 3 + 0.9 * (0.3 / 3 + 0.7 * 0.001)
    assert abs(share - expected) < 0.006
    w = likelihood_ratios(proposal, x)
    assert w[x[:, 1] == 2.0].max() <= 1 / (0.1 + 0.9 * 0.3) + 1e-9  # bounded by the floor
    assert abs(w.mean() - 1.0) < 4 * w.std() / math.sqrt(len(w))
    no_floor = Proposal((factors[0], replace(dropped[1], floor=0.0)), 0.1)
    assert likelihood_ratios(no_floor, x)[x[:, 1] == 2.0].max() > 9  # near 1 / lambda


def test_nominal_proposal_weights_are_one_and_adapted_weights_bounded():
    factors = nominal_factors(PARAMETERS)
    rng = np.random.default_rng(0)
    x = sample_proposal(Proposal(factors, 0.1), rng, 500)
    assert np.allclose(likelihood_ratios(Proposal(factors, 0.1), x), 1.0)
    assert set(np.unique(x[:, 1])) == {0.0, 1.0, 2.0}
    elite = x[:, 0] > 0.9
    adapted = ce_update(Proposal(factors, 0.1), x, np.ones(len(x)), elite, smoothing=1.0)
    beta = adapted.factors[0]
    assert beta.a / (beta.a + beta.b) > 0.9  # moved toward the elite
    w = likelihood_ratios(adapted, sample_proposal(adapted, rng, 20_000))
    assert np.all(np.isfinite(w)) and w.max() <= 1 / 0.1 + 1e-9 and w.min() > 0
    # Unbiased: the weights average to 1 under the proposal (within 4 standard errors).
    assert abs(w.mean() - 1.0) < 4 * w.std() / math.sqrt(len(w))


def test_importance_sampling_covers_a_known_probability_with_fewer_episodes():
    mc_needed = (1 - P_TRUE) / (0.01 * P_TRUE)  # about 3233
    for seed in range(5):
        result = cross_entropy_estimate(_synthetic, nominal_factors(PARAMETERS), episodes=600,
                                        seed=seed)
        estimate = result.estimate
        lo, hi = estimate.interval
        assert lo <= P_TRUE <= hi, (seed, estimate)
        assert result.ce_episodes == 300 and estimate.episodes == 300
        # 10% relative error: the final stage at least 5x cheaper than plain MC, at least 3x
        # with the CE stages' episodes counted (the bounded CE update, floor and concentration
        # cap, gives up some of this one-corner toy's gain for robustness on real scenarios).
        assert 3 * (result.ce_episodes + estimate.episodes_for_10pct) <= mc_needed, estimate
        assert estimate.variance_reduction > 5
        final = result.stages[-1].proposal.factors[0]
        assert 5 < final.a <= 10  # toward x near 1, concentration capped
        assert final.floor == 0.3


def test_importance_sampling_is_unbiased_and_deterministic():
    factors = nominal_factors(PARAMETERS)
    runs = [cross_entropy_estimate(_synthetic, factors, episodes=300, seed=s).estimate
            for s in range(40)]
    mean = np.mean([r.probability for r in runs])
    spread = np.std([r.probability for r in runs]) / math.sqrt(len(runs))
    assert abs(mean - P_TRUE) < 3 * spread + 1e-4, (mean, spread)
    again = cross_entropy_estimate(_synthetic, factors, episodes=300, seed=3).estimate
    assert again == runs[3]


def test_plain_monte_carlo_and_the_10pct_figures():
    estimate = mc_estimate(3, 100)
    assert estimate.probability == 0.03
    assert estimate.interval[0] < 0.03 < estimate.interval[1]
    assert estimate.clopper_pearson[0] < estimate.interval[0]  # exact is the wider
    assert estimate.mc_episodes_for_10pct == pytest.approx(0.97 / 0.0003)
    # IS with every weight 1 is plain MC: the same needed episodes.
    failed = np.array([True] * 3 + [False] * 97)
    is_estimate = importance_estimate(failed, np.ones(100))
    assert is_estimate.probability == pytest.approx(0.03)
    assert is_estimate.episodes_for_10pct == pytest.approx(
        estimate.mc_episodes_for_10pct * 100 / 99)  # the sample variance's n - 1
    assert is_estimate.effective_sample_size == pytest.approx(100)


def test_free_parameters_of_a_shipped_scenario():
    spec = load_scenario(REPO / "scenarios" / "nominal.yaml")
    names = [p.name for p in free_parameters(spec_search_data(spec))]
    assert names == ["target.index", "target.alignment", "environment_vehicles.count",
                     "victim.distance", "victim.lateral", "victim.heading"]


def test_estimate_command_on_a_real_scenario(tmp_path, capsys):
    # adjacent_exit with the victim near the north edge of the aisle: the scripted parker fails
    # there against a random adversary now and then (see tests/test_falsify.py).
    text = (REPO / "scenarios" / "adjacent_exit.yaml").read_text().replace(
        "lateral: {uniform: [-1.0, 1.0]}", "lateral: {uniform: [0.7, 1.0]}").replace(
        "distance: {uniform: [10, 16]}", "distance: {uniform: [10, 12]}")
    path = tmp_path / "north.yaml"
    path.write_text(text)
    out = tmp_path / "is"
    common = [str(path), "--victim", "scripted", "--adversary", "random", "--seed", "2"]
    assert main(["estimate", *common, "--episodes", "40", "--stages", "2",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "P(failure) =" in printed and "effective sample size" in printed
    summary = json.loads((out / "estimate.json").read_text())
    assert summary["method"] == "is" and summary["episodes"] == 40
    assert summary["ce_episodes"] == 20 and summary["final_episodes"] == 20
    assert summary["weights_finite"] is True and summary["max_weight"] <= 10.0
    assert len(summary["stages"]) == 3
    assert "victim.lateral" in summary["stages"][-1]["proposal"]
    estimate = summary["estimate"]
    assert 0.0 <= estimate["interval"][0] <= estimate["probability"] <= estimate["interval"][1]
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 40
    assert all(math.isfinite(r["weight"]) and 0 < r["weight"] <= 10.0 for r in rows)
    assert all(0.7 <= r["values"]["victim.lateral"] <= 1.0 for r in rows)
    final = [r for r in rows if r["stage"] == 2]
    assert estimate["probability"] == pytest.approx(
        sum(r["weight"] * r["failed"] for r in final) / len(final))
    # Deterministic by seed.
    assert main(["estimate", *common, "--episodes", "40", "--stages", "2",
                 "--out", str(tmp_path / "again")]) == 0
    assert (tmp_path / "again" / "episodes.jsonl").read_text() == (
        out / "episodes.jsonl").read_text()
    # Plain MC: the episodes of `advtest run`, with Wilson and Clopper-Pearson intervals.
    assert main(["estimate", *common, "--episodes", "16", "--method", "mc",
                 "--out", str(tmp_path / "mc")]) == 0
    mc = json.loads((tmp_path / "mc" / "estimate.json").read_text())
    assert mc["method"] == "mc" and mc["estimate"]["interval_method"] == "wilson"
    assert len(mc["estimate"]["clopper_pearson"]) == 2
    assert mc["estimate"]["episodes"] == 16


def test_estimate_validate_compares_seeds_with_a_pooled_mc_reference(tmp_path, capsys):
    from advtest.commands.estimate_validate import validate_command

    text = (REPO / "scenarios" / "adjacent_exit.yaml").read_text().replace(
        "lateral: {uniform: [-1.0, 1.0]}", "lateral: {uniform: [0.7, 1.0]}").replace(
        "distance: {uniform: [10, 16]}", "distance: {uniform: [10, 12]}")
    path = tmp_path / "north.yaml"
    path.write_text(text)
    common = [str(path), "--victim", "scripted", "--adversary", "random"]
    refs = []
    for seed in (5, 6):
        assert main(["estimate", *common, "--method", "mc", "--episodes", "12", "--seed",
                     str(seed), "--out", str(tmp_path / f"mc{seed}")]) == 0
        refs.append(tmp_path / f"mc{seed}" / "estimate.json")
    capsys.readouterr()
    mc = [json.loads(r.read_text())["estimate"] for r in refs]
    out = tmp_path / "val"
    assert main(["estimate-validate", *common, "--episodes", "24", "--seeds", "2",
                 "--reference", *map(str, refs), "--out", str(out), "--no-progress"]) == 0
    assert "covers MC" in capsys.readouterr().out
    results = json.loads((out / "estimate.json").read_text())
    ref = results["reference"]
    assert ref["episodes"] == 24 and ref["failures"] == mc[0]["failures"] + mc[1]["failures"]
    assert ref["probability"] == pytest.approx(ref["failures"] / 24)
    assert [r["seed"] for r in ref["runs"]] == [5, 6]
    assert len(results["provenance"]["reference_commands"]) == 2
    assert [r["seed"] for r in results["per_seed"]] == [0, 1]
    for row in results["per_seed"]:
        lo, hi = row["interval"]
        assert row["covers_mc"] == (lo <= ref["probability"] <= hi)
        assert row["episodes"] == 24 and row["ce_episodes"] + row["final_episodes"] == 24
    summary = results["across_seeds"]
    assert summary["seeds"] == 2
    assert summary["covering"] == sum(r["covers_mc"] for r in results["per_seed"])
    assert "| seed |" in (out / "estimate.md").read_text()
    # Guards: a reference of another victim, the same seed twice, an IS summary, no --out over
    # tracked files.
    with pytest.raises(ValueError, match="victim"):
        validate_command(str(path), victim="victim", adversary="random", episodes=24, seeds=1,
                         references=refs, out=tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="appears twice"):
        validate_command(str(path), victim="scripted", adversary="random", episodes=24,
                         seeds=1, references=[refs[0], refs[0]], out=tmp_path / "x",
                         progress=False)
    assert main(["estimate", *common, "--episodes", "12", "--stages", "1",
                 "--out", str(tmp_path / "is")]) == 0
    with pytest.raises(ValueError, match="not a plain Monte Carlo"):
        validate_command(str(path), victim="scripted", adversary="random", episodes=24,
                         seeds=1, references=[tmp_path / "is" / "estimate.json"],
                         out=tmp_path / "x", progress=False)
    with pytest.raises(ValueError, match="does not write over files git tracks"):
        validate_command(str(path), victim="scripted", adversary="random", episodes=24,
                         seeds=1, references=refs, out=REPO / "reports" / "search",
                         progress=False)


def test_estimate_help_states_the_current_defaults():
    from advtest.cli import build_parser
    from advtest.estimate import FLOOR, STAGES

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    text = sub.choices["estimate"].format_help()
    assert f"(default {STAGES})" in text and f"(default {FLOOR})" in text


def test_without_near_miss_the_proposal_waits_for_a_failure():
    def never(x, stage):  # no failure; a success scores x
        return x[:, 0] * 0.9, np.zeros(len(x), bool)

    factors = nominal_factors(PARAMETERS)
    quiet = cross_entropy_estimate(never, factors, episodes=200, seed=0)
    assert all(s.proposal.factors[0].a == 1.0 and s.proposal.factors[0].b == 1.0
               for s in quiet.stages)
    assert quiet.estimate.probability == 0.0
    guided = cross_entropy_estimate(never, factors, episodes=200, seed=0, near_miss=True)
    assert guided.final.proposal.factors[0].a > 1.5  # toward the high near-miss scores
