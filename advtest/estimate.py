"""``advtest estimate``: the victim's failure probability under a scenario's own distributions.

A *failure* is an episode that does not end in ``success`` (a collision, a timeout, a policy
fault). Two methods:

- ``--method mc``: plain Monte Carlo, exactly the episodes of ``advtest run SCENARIO --episodes N
  --seed S``; the failure fraction with its Wilson and Clopper-Pearson intervals
  (:mod:`advtest.stats`).
- ``--method is`` (default): importance sampling with a proposal adapted by the cross-entropy
  (CE) method. The search space is the scenario's free parameters
  (:mod:`advtest.scenario.free`): each ``uniform`` gets a Beta proposal on its range, each
  ``randint``/``choice`` a categorical one; the placement of randomly placed cars, their facings
  and the run seed (the adversary's random stream) are always drawn from the nominal law, so
  they cancel from the likelihood ratio. A share of the episodes (``ce_share``) is spent over
  ``stages`` CE stages: each plays a batch from the current proposal, then, over all the CE
  episodes so far, takes as elite the failures once there is one (:data:`MIN_FAILURES`; before
  that the proposal stays nominal, or, with ``near_miss``, the elite are those scoring at least
  the ``1 - rho`` quantile of a near-miss score, :func:`failure_score`), and refits the proposal
  to the elite weighted by their likelihood ratios (Beta by weighted moments, categorical by
  weighted frequencies, smoothed with the previous fit). The CE update is bounded: a Beta fit's
  ``a + b`` is at most :data:`MAX_CONCENTRATION`, and every factor is itself a mixture ``floor *
  nominal + (1 - floor) * fit`` (:data:`FLOOR`), so that a fit to the few failures of the first
  stages cannot drop part of the support (a parked-car count, a slot) where failures it has not
  seen yet would weigh up to ``1 / lambda``. The remaining episodes, fresh, are drawn from the
  *defensive mixture* ``q = lambda p + (1 - lambda) g`` of the nominal law ``p`` and the final
  proposal ``g``, so that every likelihood ratio ``w = p / q`` is at most ``1 / lambda``; the
  estimate is the mean of ``w * failed`` over these episodes only, unbiased for the nominal law,
  with a normal interval from its sample standard deviation, Kish's effective sample size ``(sum
  w)^2 / sum w^2`` and the failures' own (:func:`weight_diagnostics`: a failure ESS of a few
  means the estimate rests on a few heavy failures and its interval is not to be trusted).

The *variance-reduction figure* compares the episodes needed for a 10% relative error
(standard error a tenth of ``p``): ``p (1 - p) / (0.01 p^2)`` for plain Monte Carlo and
``s^2 / (0.01 p^2)`` for importance sampling (``s^2`` the sample variance of ``w * failed``),
the CE stages' episodes reported beside it as the price of the proposal.

The numerics (:func:`sample_proposal`, :func:`likelihood_ratios`, :func:`ce_update`,
:func:`importance_estimate`, :func:`cross_entropy_estimate`) are pure functions of arrays and a
callable, testable without simulation. Everything is deterministic for a ``--seed``: the
proposal draws of stage ``k`` come from ``numpy.random.default_rng([seed, k])``. The summary goes
to ``OUT/estimate.json`` and the episodes, with their weights, to ``OUT/episodes.jsonl``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from advtest.scenario.free import FreeParameter

#: Largest run seed drawn for an episode (its adversary stream), as ``advtest falsify``.
MAX_RUN_SEED = 1_000_000
#: Beta proposals never concentrate beyond this ``a + b``. A CE fit to a few dozen failures
#: underestimates their spread and leaves the edges of the failure region nearly unsampled,
#: where the rare weights are large (docs/search.md, "Rare-event estimation", has the runs that
#: chose this cap, the floor and the stages).
MAX_CONCENTRATION = 10.0
#: Every factor's own nominal share (:attr:`Factor.floor`): no CE fit to a handful of failures
#: thins a parameter value below this share of its nominal probability.
FLOOR = 0.3
#: CE stages before the final one, and the share of the episodes they spend.
STAGES, CE_SHARE = 4, 0.5
#: The elite are the failures alone from this many failures among the CE episodes on.
MIN_FAILURES = 1
#: Whether the CE stages follow the near-miss score before they have found a failure. Off: on
#: family/narrow_aisle the near misses (slow or sloppy parks) lie away from the collisions,
#: and a run whose first CE stages found no failure followed them out of the failure region
#: (docs/search.md). Without it a stage with no failure yet leaves the proposal nominal.
NEAR_MISS = False


# --------------------------------------------------------------------------- proposal


@dataclass(frozen=True)
class Factor:
    """One free parameter's proposal; its nominal law is uniform on the same support.

    Attributes:
        kind: ``beta`` (a ``uniform`` parameter: Beta(a, b) on ``[lo, hi]``) or ``categorical``
            (``randint``/``choice``: value ``k`` with probability ``probs[k]``).
        lo: Lower end of a ``beta`` factor's range.
        hi: Upper end.
        a: Beta shape a (1 with b = 1: the nominal uniform).
        b: Beta shape b.
        probs: A ``categorical`` factor's probabilities (nominal: all equal).
        floor: The nominal law's share in this factor's own mixture
            ``floor * nominal + (1 - floor) * fit``: the factor's density ratio to the nominal
            law is at least ``floor`` everywhere, so no CE fit drops part of the support.
    """

    kind: Literal["beta", "categorical"]
    lo: float = 0.0
    hi: float = 1.0
    a: float = 1.0
    b: float = 1.0
    probs: tuple[float, ...] = ()
    floor: float = 0.0


@dataclass(frozen=True)
class Proposal:
    """A product of factors, mixed with the nominal law: ``lambda p + (1 - lambda) g``.

    Attributes:
        factors: One per free parameter, in order (the columns of a sample).
        defensive: ``lambda``, the nominal share; weights are at most ``1 / lambda``.
    """

    factors: tuple[Factor, ...]
    defensive: float = 0.1


def nominal_factors(parameters: Sequence[FreeParameter]) -> tuple[Factor, ...]:
    """The proposal factors that equal the nominal law of each free parameter."""
    factors = []
    for parameter in parameters:
        if parameter.kind == "uniform" and float(parameter.args[0]) < float(parameter.args[1]):
            factors.append(Factor("beta", float(parameter.args[0]), float(parameter.args[1])))
        else:
            k = 1 if parameter.kind == "uniform" else len(parameter.values)
            factors.append(Factor("categorical", probs=(1.0 / k,) * k))
    return tuple(factors)


def decode(parameters: Sequence[FreeParameter], row: np.ndarray) -> list[Any]:
    """The parameter values of one sample row (a categorical column holds the value's index)."""
    values: list[Any] = []
    for parameter, x in zip(parameters, row.tolist(), strict=True):
        if parameter.kind == "uniform":
            lo, hi = float(parameter.args[0]), float(parameter.args[1])
            values.append(float(min(max(x, lo), hi)) if lo < hi else lo)
        else:
            values.append(parameter.values[int(x)])
    return values


def sample_proposal(proposal: Proposal, rng: np.random.Generator, n: int) -> np.ndarray:
    """``n`` rows drawn from the defensive mixture, one column per factor."""
    nominal = rng.random(n) < proposal.defensive
    columns = []
    for factor in proposal.factors:
        # A factor's own floor: this column alone drawn from the nominal law.
        plain = nominal | (rng.random(n) < factor.floor) if factor.floor > 0 else nominal
        if factor.kind == "beta":
            unit = np.where(plain, rng.random(n), rng.beta(factor.a, factor.b, n))
            columns.append(factor.lo + unit * (factor.hi - factor.lo))
        else:
            k = len(factor.probs)
            uniform = rng.integers(k, size=n)
            adapted = rng.choice(k, size=n, p=np.asarray(factor.probs) / sum(factor.probs))
            columns.append(np.where(plain, uniform, adapted).astype(float))
    return np.column_stack(columns) if columns else np.zeros((n, 0))


def log_density_ratio(factors: Sequence[Factor], x: np.ndarray) -> np.ndarray:
    """``log g(x) / p(x)`` per row: the adapted product (floors included) against the nominal."""
    from scipy.stats import beta

    total = np.zeros(len(x))
    for j, factor in enumerate(factors):
        if factor.kind == "beta":
            unit = (x[:, j] - factor.lo) / (factor.hi - factor.lo)
            log_fit = beta.logpdf(np.clip(unit, 0.0, 1.0), factor.a, factor.b)
        else:
            probs = np.asarray(factor.probs) / sum(factor.probs)
            with np.errstate(divide="ignore"):
                log_fit = np.log(probs[x[:, j].astype(int)] * len(probs))
        if factor.floor > 0:
            with np.errstate(divide="ignore"):
                log_fit = np.logaddexp(math.log(factor.floor),
                                       math.log1p(-factor.floor) + log_fit)
        total += log_fit
    return total


def likelihood_ratios(proposal: Proposal, x: np.ndarray) -> np.ndarray:
    """``w = p(x) / q(x)`` per row, ``q`` the defensive mixture; in ``[0, 1 / lambda]``."""
    with np.errstate(over="ignore"):
        ratio = np.exp(log_density_ratio(proposal.factors, x))
    lam = proposal.defensive
    return 1.0 / (lam + (1.0 - lam) * ratio)


def ce_level(scores: np.ndarray, rho: float, threshold: float = 1.0,
             min_failures: int = MIN_FAILURES) -> float:
    """The CE level: the ``1 - rho`` quantile of the scores, at most the failure threshold.

    Once at least ``min_failures`` scores reach the threshold the level is the threshold: the
    elite are the failures alone (a near-miss score only guides the search until then).
    """
    if int(np.sum(scores >= threshold)) >= min_failures:
        return float(threshold)
    return float(min(np.quantile(scores, 1.0 - rho, method="higher"), threshold))


def ce_update(proposal: Proposal, x: np.ndarray, weights: np.ndarray, elite: np.ndarray, *,
              smoothing: float = 0.7,
              max_concentration: float = MAX_CONCENTRATION) -> Proposal:
    """Refit the proposal's factors to the elite rows weighted by their likelihood ratios.

    Beta factors by weighted moments (mean ``m``, variance ``v``: ``a + b = m (1 - m) / v - 1``,
    kept within [2, ``max_concentration``] and each shape at least 1), categorical ones by
    weighted frequencies; each new value is ``smoothing * fit + (1 - smoothing) * previous``.
    Each factor keeps its ``floor``. With no elite weight the proposal is returned unchanged.
    """
    w = np.where(elite, weights, 0.0)
    if not np.any(w > 0):
        return proposal
    w = w / w.sum()
    factors = []
    for j, factor in enumerate(proposal.factors):
        if factor.kind == "beta":
            unit = np.clip((x[:, j] - factor.lo) / (factor.hi - factor.lo), 0.0, 1.0)
            m = float(np.sum(w * unit))
            v = float(np.sum(w * (unit - m) ** 2))
            m = min(max(m, 1e-3), 1.0 - 1e-3)
            c = max_concentration if v <= 0 else m * (1.0 - m) / v - 1.0
            c = min(max(c, 2.0), max_concentration)
            a, b = max(1.0, m * c), max(1.0, (1.0 - m) * c)
            factors.append(replace(factor, a=smoothing * a + (1 - smoothing) * factor.a,
                                   b=smoothing * b + (1 - smoothing) * factor.b))
        else:
            k = len(factor.probs)
            freq = np.bincount(x[:, j].astype(int), weights=w, minlength=k)
            probs = smoothing * freq + (1 - smoothing) * np.asarray(factor.probs)
            factors.append(replace(factor, probs=tuple(float(p) for p in probs / probs.sum())))
    return replace(proposal, factors=tuple(factors))


# --------------------------------------------------------------------------- estimates


@dataclass(frozen=True)
class Estimate:
    """A failure-probability estimate.

    Attributes:
        method: ``importance_sampling`` or ``monte_carlo``.
        probability: The estimate of P(failure).
        interval: Two-sided interval at ``confidence``.
        interval_method: ``normal`` (IS), ``wilson`` (MC); MC also has ``clopper_pearson``.
        confidence: Two-sided confidence level.
        episodes: Episodes the estimate averages over.
        failures: How many of them failed.
        standard_error: Of the estimate.
        effective_sample_size: Kish's ``(sum w)^2 / sum w^2`` (``episodes`` for MC).
        episodes_for_10pct: Episodes this method needs for a 10% relative error at this
            estimate (``inf`` when no episode failed).
        mc_episodes_for_10pct: The same for plain Monte Carlo, ``(1 - p) / (0.01 p)``.
        clopper_pearson: The exact interval (MC only).
    """

    method: str
    probability: float
    interval: tuple[float, float]
    interval_method: str
    confidence: float
    episodes: int
    failures: int
    standard_error: float
    effective_sample_size: float
    episodes_for_10pct: float
    mc_episodes_for_10pct: float
    clopper_pearson: tuple[float, float] | None = None

    @property
    def variance_reduction(self) -> float:
        """Plain MC's episodes for 10% relative error over this method's (1 for MC)."""
        if not math.isfinite(self.episodes_for_10pct) or self.episodes_for_10pct <= 0:
            return float("nan")
        return self.mc_episodes_for_10pct / self.episodes_for_10pct


def _mc_needed(p: float) -> float:
    return (1.0 - p) / (0.01 * p) if p > 0 else float("inf")


def importance_estimate(failed: np.ndarray, weights: np.ndarray,
                        confidence: float = 0.95) -> Estimate:
    """The IS estimate ``mean(w * failed)`` with its normal interval (lower end at least 0)."""
    from scipy.stats import norm

    failed = np.asarray(failed, dtype=bool)
    weights = np.asarray(weights, dtype=float)
    n = len(weights)
    if n < 2:
        raise ValueError(f"importance_estimate needs two episodes, got {n}")
    y = weights * failed
    p = float(y.mean())
    sd = float(y.std(ddof=1))
    se = sd / math.sqrt(n)
    half = float(norm.ppf(0.5 + confidence / 2.0)) * se
    ess = float(weights.sum() ** 2 / np.sum(weights ** 2))
    needed = sd * sd / (0.01 * p * p) if p > 0 else float("inf")
    return Estimate("importance_sampling", p, (max(0.0, p - half), p + half), "normal",
                    confidence, n, int(failed.sum()), se, ess, needed, _mc_needed(p))


def mc_estimate(failures: int, episodes: int, confidence: float = 0.95) -> Estimate:
    """Plain Monte Carlo: the failure fraction with Wilson and Clopper-Pearson intervals."""
    from advtest.stats import clopper_pearson_interval, wilson_interval

    p = failures / episodes
    se = math.sqrt(p * (1.0 - p) / episodes)
    return Estimate("monte_carlo", p, wilson_interval(failures, episodes, confidence), "wilson",
                    confidence, episodes, failures, se, float(episodes), _mc_needed(p),
                    _mc_needed(p), clopper_pearson_interval(failures, episodes, confidence))


@dataclass
class Stage:
    """One CE stage (or the final IS stage): what was drawn and what came of it."""

    proposal: Proposal
    x: np.ndarray
    weights: np.ndarray
    scores: np.ndarray
    failed: np.ndarray
    level: float | None = None


@dataclass
class CrossEntropyResult:
    """The CE stages and the final importance-sampling estimate."""

    estimate: Estimate
    stages: list[Stage] = field(default_factory=list)

    @property
    def final(self) -> Stage:
        """The stage the estimate averages over."""
        return self.stages[-1]

    @property
    def ce_episodes(self) -> int:
        """Episodes spent adapting the proposal."""
        return sum(len(s.x) for s in self.stages[:-1])


#: ``evaluate(x, stage) -> (scores, failed)``: plays the rows of ``x`` (stage ``stage``).
Evaluate = Callable[[np.ndarray, int], tuple[np.ndarray, np.ndarray]]


def cross_entropy_estimate(evaluate: Evaluate, factors: Sequence[Factor], *, episodes: int,
                           seed: int, stages: int = STAGES, ce_share: float = CE_SHARE,
                           rho: float = 0.1, defensive: float = 0.1, smoothing: float = 0.7,
                           floor: float = FLOOR, min_failures: int = MIN_FAILURES,
                           max_concentration: float = MAX_CONCENTRATION,
                           near_miss: bool = NEAR_MISS,
                           confidence: float = 0.95) -> CrossEntropyResult:
    """Adapt a proposal over ``stages`` CE stages, then estimate P(failure) by IS.

    Args:
        evaluate: Plays sample rows; a failure scores at least 1 (the failure threshold).
        factors: The nominal factors (:func:`nominal_factors`).
        episodes: Total budget, CE stages included.
        seed: Stage ``k`` draws from ``numpy.random.default_rng([seed, k])``.
        stages: CE stages before the final one (0: the final stage samples the nominal law
            mixed with itself, i.e. plain Monte Carlo weighted 1).
        ce_share: Share of ``episodes`` spent on the CE stages.
        rho: Elite fraction.
        defensive: Nominal share of every proposal.
        smoothing: Weight of a new CE fit against the previous proposal.
        floor: Every factor's own nominal share (:attr:`Factor.floor`).
        min_failures: Failures among the CE episodes from which the elite are the failures
            alone (:func:`ce_level`).
        max_concentration: Largest ``a + b`` of a Beta factor's fit.
        near_miss: Before the first failures, fit to the episodes with the highest near-miss
            scores (the ``1 - rho`` quantile); without it the proposal stays as it is until
            the CE stages have found ``min_failures`` failures.
        confidence: Of the interval.

    Raises:
        ValueError: On a budget too small to leave two episodes per stage.
    """
    per_stage = int(episodes * ce_share) // stages if stages else 0
    final_n = episodes - per_stage * stages
    if (stages and per_stage < 2) or final_n < 2:
        raise ValueError(f"{episodes} episodes are too few for {stages} CE stages")
    proposal = Proposal(tuple(replace(f, floor=floor) for f in factors), defensive)
    history: list[Stage] = []
    for k in range(stages + 1):
        n = per_stage if k < stages else final_n
        rng = np.random.default_rng([seed, k])
        x = sample_proposal(proposal, rng, n)
        weights = likelihood_ratios(proposal, x)
        scores, failed = evaluate(x, k)
        stage = Stage(proposal, x, weights, np.asarray(scores, float), np.asarray(failed, bool))
        history.append(stage)
        if k < stages:
            # Every CE episode so far, each weighted against the proposal it was drawn from:
            # the few failures of one stage are too few to fit to.
            pooled_x = np.concatenate([s.x for s in history])
            pooled_w = np.concatenate([s.weights for s in history])
            pooled_scores = np.concatenate([s.scores for s in history])
            stage.level = (ce_level(pooled_scores, rho, min_failures=min_failures) if near_miss
                           else 1.0)
            proposal = ce_update(proposal, pooled_x, pooled_w, pooled_scores >= stage.level,
                                 smoothing=smoothing, max_concentration=max_concentration)
    final = history[-1]
    return CrossEntropyResult(importance_estimate(final.failed, final.weights, confidence),
                              history)


# --------------------------------------------------------------------------- simulation


def failure_score(record: Any, *, position_tol_m: float, heading_tol_deg: float,
                  max_steps: int) -> float:
    """1 for a failure; for a success how nearly it failed, in [0, 1).

    The largest of the episode's share of its step budget and its final position and alignment
    errors as shares of the success tolerances (a slow or sloppy park is closer to a timeout
    or a miss).
    """
    if not record.success:
        return 1.0
    near = max(record.steps / max(max_steps, 1),
               record.position_error_m / position_tol_m if position_tol_m > 0 else 0.0,
               record.alignment_error_deg / heading_tol_deg if heading_tol_deg > 0 else 0.0)
    return float(min(max(near, 0.0), 0.999))


class ScenarioEvaluator:
    """Turns sample rows into fixed scenarios of one spec and plays them (``Evaluate``).

    Attributes:
        episodes: Every played episode's row of ``episodes.jsonl`` (without its weight).
        records: Every played episode's record, in play order (``advtest search-bench`` reads
            their realism fields).
    """

    def __init__(self, spec: Any, parameters: Sequence[FreeParameter], *, victim: str,
                 adversary: str, seed: int) -> None:
        from advtest.harness.fixed import FixedEpisodes
        from advtest.scenario.free import spec_search_data

        self.spec = spec
        self.base = spec_search_data(spec)
        self.parameters = list(parameters)
        self.seed = seed
        self.player = FixedEpisodes(victim=victim, adversary=adversary, label="<estimate>")
        self.episodes: list[dict[str, Any]] = []
        self.records: list[Any] = []

    def __call__(self, x: np.ndarray, stage: int) -> tuple[np.ndarray, np.ndarray]:
        """Play the rows of ``x``: failure scores and failures."""
        from advtest.harness.runner import RunError
        from advtest.scenario.errors import ScenarioError
        from advtest.scenario.free import (
            Infeasible,
            NominalDrawer,
            assign,
            fixed_spec,
            place_environment,
        )

        # Placement, facings and run seeds: nominal, from their own stream (not adapted).
        rng = np.random.default_rng([self.seed, stage, 1])
        cases = []
        rows = []
        for row in x:
            values = decode(self.parameters, row)
            data = assign(self.base, self.parameters, values)
            try:
                place_environment(data, NominalDrawer(rng))
                fixed = fixed_spec(data)
            except (ScenarioError, Infeasible) as exc:
                raise RunError(f"a draw of {self.spec.name} is not a valid scenario "
                               f"({' '.join(str(exc).split())}); `advtest run` would fail on "
                               f"it too") from None
            run_seed = int(rng.integers(MAX_RUN_SEED + 1))
            cases.append((fixed, run_seed))
            rows.append({p.name: v for p, v in zip(self.parameters, values, strict=True)})
        records = self.player.play_many(cases)
        self.records.extend(records)
        scores, failed = [], []
        for (fixed, run_seed), values, record in zip(cases, rows, records, strict=True):
            score = failure_score(record, position_tol_m=fixed.success.position,
                                  heading_tol_deg=fixed.success.heading,
                                  max_steps=int(round(fixed.episode.timeout
                                                      * fixed.episode.control_hz)))
            scores.append(score)
            failed.append(not record.success)
            self.episodes.append({"stage": stage, "run_seed": run_seed, "values": values,
                                  "termination": record.termination, "failed": not record.success,
                                  "score": round(score, 6)})
        return np.asarray(scores), np.asarray(failed)


def _proposal_summary(parameters: Sequence[FreeParameter], proposal: Proposal) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for parameter, factor in zip(parameters, proposal.factors, strict=True):
        if factor.kind == "beta":
            out[parameter.name] = {"beta": [round(factor.a, 4), round(factor.b, 4)],
                                   "range": [factor.lo, factor.hi]}
        else:
            values = parameter.values if parameter.kind != "uniform" else (parameter.args[0],)
            out[parameter.name] = {"categorical": {str(v): round(p, 4) for v, p in
                                                   zip(values, factor.probs, strict=True)}}
    return out


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _estimate_summary(estimate: Estimate) -> dict[str, Any]:
    data = asdict(estimate)
    data["interval"] = list(estimate.interval)
    if estimate.clopper_pearson is not None:
        data["clopper_pearson"] = list(estimate.clopper_pearson)
    for key in ("episodes_for_10pct", "mc_episodes_for_10pct"):
        data[key] = _finite(data[key])
    data["variance_reduction"] = _finite(estimate.variance_reduction)
    return data


def weight_diagnostics(failed: np.ndarray, weights: np.ndarray) -> dict[str, Any]:
    """How heavy-tailed the failures' likelihood ratios are (the reliability checks).

    Returns:
        ``failure_ess``: Kish's effective sample size of the failures' weights, ``(sum_F
        w)^2 / sum_F w^2`` (the estimate rests on about this many equally weighted failures);
        ``max_failure_weight``; ``max_share``: the largest single failure's share of the
        estimate.
    """
    wf = np.asarray(weights, float)[np.asarray(failed, bool)]
    if not len(wf) or wf.sum() <= 0:
        return {"failure_ess": 0.0, "max_failure_weight": None, "max_share": None}
    return {"failure_ess": float(wf.sum() ** 2 / np.sum(wf ** 2)),
            "max_failure_weight": float(wf.max()), "max_share": float(wf.max() / wf.sum())}


@dataclass(frozen=True)
class Settings:
    """The importance-sampling knobs of ``advtest estimate`` (see :func:`cross_entropy_estimate`).

    Attributes:
        stages: CE stages before the final one.
        ce_share: Share of the episodes spent on the CE stages.
        defensive: Nominal share of the whole proposal (weights at most ``1 / defensive``).
        floor: Every factor's own nominal share.
        min_failures: CE failures from which the elite are the failures alone.
        max_concentration: Largest ``a + b`` of a Beta fit.
        near_miss: Follow the near-miss score until the first failures.
    """

    stages: int = STAGES
    ce_share: float = CE_SHARE
    defensive: float = 0.1
    floor: float = FLOOR
    min_failures: int = MIN_FAILURES
    max_concentration: float = MAX_CONCENTRATION
    near_miss: bool = NEAR_MISS


def importance_run(spec: Any, *, victim: str, adversary: str, episodes: int, seed: int,
                   settings: Settings = Settings(), confidence: float = 0.95,
                   ) -> tuple[dict[str, Any], Estimate, list[dict[str, Any]]]:
    """Importance sampling on one scenario and seed: the summary, the estimate, the episodes.

    The summary holds the settings, the CE stages and their proposals, and the final stage's
    weight diagnostics (:func:`weight_diagnostics`); each episode row its likelihood ratio.
    """
    from advtest.scenario.free import free_parameters, spec_search_data

    parameters = free_parameters(spec_search_data(spec))
    evaluator = ScenarioEvaluator(spec, parameters, victim=victim, adversary=adversary,
                                  seed=seed)
    result = cross_entropy_estimate(
        evaluator, nominal_factors(parameters), episodes=episodes, seed=seed,
        stages=settings.stages, ce_share=settings.ce_share, defensive=settings.defensive,
        floor=settings.floor, min_failures=settings.min_failures,
        max_concentration=settings.max_concentration, near_miss=settings.near_miss,
        confidence=confidence)
    rows = evaluator.episodes
    weights = np.concatenate([s.weights for s in result.stages])
    for row, weight in zip(rows, weights.tolist(), strict=True):
        row["weight"] = weight
    summary = dict(
        method="is", estimate=_estimate_summary(result.estimate),
        ce_episodes=result.ce_episodes, final_episodes=len(result.final.x),
        settings=asdict(settings), max_weight=float(result.final.weights.max()),
        **weight_diagnostics(result.final.failed, result.final.weights),
        weights_finite=bool(np.all(np.isfinite(weights))),
        parameters=[p.name for p in parameters],
        stages=[{"episodes": len(s.x), "failures": int(s.failed.sum()),
                 "level": s.level, "proposal": _proposal_summary(parameters, s.proposal)}
                for s in result.stages])
    return summary, result.estimate, rows


def estimate_command(scenario: str, *, victim: str, adversary: str, episodes: int, seed: int,
                     method: str, out: Path, settings: Settings = Settings(),
                     confidence: float = 0.95) -> int:
    """``advtest estimate``: estimate P(failure), write ``estimate.json`` and print a summary."""
    from advtest.paths import resolve_scenario
    from advtest.scenario.loader import load_scenario

    path = resolve_scenario(scenario)
    spec = load_scenario(path)
    summary: dict[str, Any] = {"scenario": str(path), "scenario_sha256": spec.sha256,
                               "victim": victim, "adversary": adversary, "seed": seed,
                               "episodes": episodes}
    rows: list[dict[str, Any]]
    if method == "mc":
        rows = _monte_carlo(str(path), spec, victim=victim, adversary=adversary,
                            episodes=episodes, seed=seed)
        estimate = mc_estimate(sum(r["failed"] for r in rows), episodes, confidence)
        summary.update(method="mc", estimate=_estimate_summary(estimate))
    else:
        found, estimate, rows = importance_run(spec, victim=victim, adversary=adversary,
                                               episodes=episodes, seed=seed,
                                               settings=settings, confidence=confidence)
        summary.update(found)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "estimate.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    with (out / "episodes.jsonl").open("w", encoding="utf-8") as fh:
        for row in rows:
            fh.write(json.dumps(row) + "\n")
    print(_describe(summary, estimate))
    print(f"wrote {out / 'estimate.json'} and {out / 'episodes.jsonl'}")
    return 0


def _monte_carlo(scenario_path: str, spec: Any, *, victim: str, adversary: str, episodes: int,
                 seed: int) -> list[dict[str, Any]]:
    """The episodes of ``advtest run SCENARIO --episodes N --seed S``, chunk by chunk."""
    from advtest.harness.runner import RunSpec, load_run_policies, play_episodes

    run = RunSpec(scenario_path, victim, adversary, episodes, seed)
    policies = load_run_policies(run)
    rows = []
    for start in run.chunks():
        for record in play_episodes(run, spec, policies, start):
            rows.append({"episode": record["episode"], "termination": record["termination"],
                         "failed": not record["success"]})
    return rows


def _describe(summary: dict[str, Any], estimate: Estimate) -> str:
    lo, hi = estimate.interval
    pct = f"{100 * estimate.confidence:g}%"
    lines = [f"advtest estimate ({summary['method']}): {summary['scenario']} (victim "
             f"{summary['victim']}, adversary {summary['adversary']}, {summary['episodes']} "
             f"episodes, seed {summary['seed']})",
             f"  P(failure) = {estimate.probability:.4g}  {pct} {estimate.interval_method} "
             f"interval [{lo:.4g}, {hi:.4g}]  ({estimate.failures} failing of "
             f"{estimate.episodes} episodes averaged)"]
    if estimate.clopper_pearson is not None:
        cp_lo, cp_hi = estimate.clopper_pearson
        lines.append(f"  Clopper-Pearson [{cp_lo:.4g}, {cp_hi:.4g}]")
    if summary["method"] == "is":
        lines.append(f"  effective sample size {estimate.effective_sample_size:.1f}; "
                     f"{summary['ce_episodes']} CE episodes, max weight "
                     f"{summary['max_weight']:.3g}")
    n_is, n_mc = estimate.episodes_for_10pct, estimate.mc_episodes_for_10pct
    if math.isfinite(n_mc):
        if summary["method"] == "is":
            lines.append(f"  episodes for 10% relative error: {n_is:.0f} by IS (+ "
                         f"{summary['ce_episodes']} CE) vs {n_mc:.0f} by plain MC "
                         f"(x{estimate.variance_reduction:.2g})")
        else:
            lines.append(f"  episodes for 10% relative error: {n_mc:.0f}")
    else:
        lines.append("  no failure observed: no relative-error figure")
    return "\n".join(lines)
