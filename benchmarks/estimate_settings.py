"""Choosing ``advtest estimate``'s importance-sampling settings without simulating each seed.

An experiment script, not part of the package (it needs scikit-learn). Two analyses of the
episodes that ``advtest estimate`` runs wrote (``OUT/episodes.jsonl``: each episode's parameter
values and outcome):

1. **Ceiling**: from the failures of *nominal* episodes (``advtest estimate SCENARIO --stages 0``
   plays the scenario's own law through the IS path, every weight 1), the variance reduction a
   product proposal fitted to them reaches. For small ``p``, ``Var_q(w f) = p E_p[w | F] - p^2``,
   so the reduction is about ``1 / E_p[w | F]``, the mean likelihood ratio over nominal
   failures; it is computed in-sample and on held-out halves (2-fold, 10 repeats).
2. **Surrogate**: a gradient-boosted classifier of P(failure | parameters) (and a regressor of
   the near-miss score) fitted to all the episodes given, then the whole CE + IS estimate run on
   it for many seeds per setting: the mean estimate over the surrogate's true P (by 400,000
   nominal draws), the coverage of the normal interval, the median per-seed variance reduction
   (final stage; CE stages counted) and the *empirical* one from the spread of the estimates.

Usage (the settings as JSON, the keywords of ``advtest.estimate.cross_entropy_estimate``)::

    python benchmarks/estimate_settings.py scenarios/family/narrow_aisle.yaml \\
        --nominal runs/val/nom0 --episodes-from runs/val/nom0 runs/val/base_* \\
        --settings '{"defaults": {}, "no floor": {"floor": 0.0}}' \\
        --seeds 120 --budget 1000
"""

from __future__ import annotations

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from advtest.estimate import (
    Proposal,
    ce_update,
    cross_entropy_estimate,
    likelihood_ratios,
    nominal_factors,
    sample_proposal,
)
from advtest.scenario.free import free_parameters, spec_search_data
from advtest.scenario.loader import load_scenario


def load_rows(folders: list[Path], parameters: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample rows, failures and scores of the episodes.jsonl files in ``folders``."""
    xs, failed, scores = [], [], []
    for folder in folders:
        for line in (Path(folder) / "episodes.jsonl").read_text().splitlines():
            row = json.loads(line)
            xs.append([float(row["values"][p.name]) if p.kind == "uniform"
                       else float(list(p.values).index(row["values"][p.name]))
                       for p in parameters])
            failed.append(bool(row["failed"]))
            scores.append(float(row["score"]))
    return np.array(xs), np.array(failed), np.array(scores)


def ceiling(parameters: list, x_failed: np.ndarray, rng: np.random.Generator) -> None:
    """Print the variance reduction of product proposals fitted to nominal failures."""
    for floor in (0.0, 0.1, 0.2, 0.3, 0.5):
        for cap in (10.0, 20.0, 50.0):
            base = Proposal(tuple(replace(f, floor=floor) for f in nominal_factors(parameters)),
                            0.1)

            def fit(rows: np.ndarray, base: Proposal = base, cap: float = cap) -> Proposal:
                return ce_update(base, rows, np.ones(len(rows)), np.ones(len(rows), bool),
                                 smoothing=1.0, max_concentration=cap)

            inside = 1.0 / likelihood_ratios(fit(x_failed), x_failed).mean()
            held = []
            for _ in range(10):
                order = rng.permutation(len(x_failed))
                halves = order[: len(order) // 2], order[len(order) // 2:]
                for a, b in (halves, halves[::-1]):
                    held.append(likelihood_ratios(fit(x_failed[a]), x_failed[b]).mean())
            print(f"ceiling floor {floor} cap {cap:g} (lambda 0.1): x{inside:.1f} in-sample, "
                  f"x{1.0 / np.mean(held):.1f} held-out ({len(x_failed) // 2} failures fitted)")


def main() -> None:
    """Run both analyses."""
    from sklearn.ensemble import HistGradientBoostingClassifier, HistGradientBoostingRegressor

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--nominal", type=Path, required=True)
    parser.add_argument("--episodes-from", type=Path, nargs="+", required=True)
    parser.add_argument("--settings", required=True)
    parser.add_argument("--seeds", type=int, default=120)
    parser.add_argument("--budget", type=int, default=1000)
    args = parser.parse_args()
    parameters = free_parameters(spec_search_data(load_scenario(args.scenario)))
    factors = nominal_factors(parameters)
    rng = np.random.default_rng(0)
    x_nom, f_nom, _ = load_rows([args.nominal], parameters)
    print(f"nominal: {f_nom.sum()} failures of {len(f_nom)}")
    ceiling(parameters, x_nom[f_nom], rng)

    x, failed, scores = load_rows(args.episodes_from, parameters)
    categorical = [p.kind != "uniform" for p in parameters]
    classifier = HistGradientBoostingClassifier(
        categorical_features=categorical, max_iter=200, learning_rate=0.05,
        min_samples_leaf=40, random_state=0).fit(x, failed)
    regressor = HistGradientBoostingRegressor(
        categorical_features=categorical, max_iter=100, random_state=0).fit(x[~failed],
                                                                            scores[~failed])
    draws = sample_proposal(Proposal(factors, 0.0), np.random.default_rng(99), 400_000)
    p_true = float(classifier.predict_proba(draws)[:, 1].mean())
    mc_needed = (1 - p_true) / (0.01 * p_true)
    print(f"surrogate: {len(x)} episodes, {failed.sum()} failures; P(failure) {p_true:.4%}")
    for name, settings in json.loads(args.settings).items():
        estimates, covered, final_vr, total_vr = [], 0, [], []
        for seed in range(args.seeds):
            stream = np.random.default_rng([seed, 777])

            def evaluate(rows: np.ndarray, stage: int,
                         stream: np.random.Generator = stream) -> tuple[np.ndarray, np.ndarray]:
                fails = stream.random(len(rows)) < classifier.predict_proba(rows)[:, 1]
                near = np.clip(regressor.predict(rows), 0.0, 0.999)
                return np.where(fails, 1.0, near), fails

            result = cross_entropy_estimate(evaluate, factors, episodes=args.budget, seed=seed,
                                            **settings)
            estimate = result.estimate
            estimates.append(estimate.probability)
            covered += estimate.interval[0] <= p_true <= estimate.interval[1]
            final_vr.append(mc_needed / estimate.episodes_for_10pct)
            total_vr.append(mc_needed / (estimate.episodes_for_10pct + result.ce_episodes))
        spread = np.var(estimates, ddof=1)
        print(f"{name}: mean/P {np.mean(estimates) / p_true:.3f}, coverage "
              f"{covered / args.seeds:.3f}, median VR final x{np.median(final_vr):.2f}, with CE "
              f"x{np.median(total_vr):.2f}, empirical VR (CE counted) "
              f"x{p_true * (1 - p_true) / args.budget / spread:.2f} over {args.seeds} seeds")


if __name__ == "__main__":
    main()
