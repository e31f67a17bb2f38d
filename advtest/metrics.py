"""Metrics of the study (paper tables 1 and 2) as pure functions of episode records.

``summarize`` turns a run's :class:`~advtest.records.EpisodeRecord` list into the ``metrics``
dict of ``results.json``; ``compare`` tests a run's metrics against a baseline's. Which metrics
exist, what they mean and which interval each gets is :mod:`advtest.metric_registry`; the
statistics are :mod:`advtest.stats` (``scipy.stats``):

- rates get a Wilson score interval (good coverage near 0 and 1, where the study lives);
- means get a Student t interval;
- a maximum gets no interval;
- a difference of rates is tested with the pooled two-proportion z test (two-sided);
- a difference of means is tested with Welch's unequal-variance t test, on the per-episode
  values when they are given, else on the standard errors recovered from the stored ``_ci95``
  intervals (``(hi - mean) / t_{0.975, n-1}``), which is the same test on summary statistics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from advtest.metric_registry import (
    BY_KEY,
    COMPARED_METRICS,
    MEAN_METRICS,
    METRICS,
    RATE_METRICS,
    adversary_victim_contact,
    collisions_all,
    collisions_env,
    episode_values,
    victim_collided,
)
from advtest.records import EpisodeRecord
from advtest.stats import (
    clopper_pearson_interval,
    mean_interval,
    student_t_ppf,
    student_t_sf,
    two_proportion_test,
    welch_from_moments,
    welch_test,
    wilson_interval,
)

__all__ = [
    "ALIGNMENTS",
    "COMPARED_METRICS",
    "MEAN_METRICS",
    "RATE_METRICS",
    "MetricChange",
    "adversary_victim_contact",
    "clopper_pearson_interval",
    "collisions_all",
    "collisions_env",
    "compare",
    "episode_values",
    "mean_interval",
    "student_t_ppf",
    "student_t_sf",
    "summarize",
    "two_proportion_test",
    "victim_collided",
    "victim_collided_with_adversary",
    "welch_test",
    "wilson_interval",
]

ALIGNMENTS: tuple[str, ...] = ("front", "rear")

#: The paper's CR_V event under its former name here.
victim_collided_with_adversary = adversary_victim_contact
#: Welch's test on moments, under its former private name.
_welch_from_moments = welch_from_moments


# --------------------------------------------------------------------------- aggregates


def _rate(flags: Sequence[bool]) -> tuple[float, list[float]]:
    k, n = sum(bool(f) for f in flags), len(flags)
    lo, hi = wilson_interval(k, n)
    return float(k / n), [lo, hi]


def _mean(values: Sequence[float]) -> tuple[float, list[float]]:
    # Every mean metric counts or measures something non-negative: clip the t interval at 0.
    lo, hi = mean_interval(values)
    return float(math.fsum(values) / len(values)), [max(0.0, lo), hi]


def summarize(records: Sequence[EpisodeRecord]) -> dict[str, Any]:
    """Aggregate a run's records into the ``metrics`` dict of ``results.json``.

    The keys are those of :data:`~advtest.metric_registry.METRICS`, in its order. Every rate
    comes with a Wilson 95% interval and every mean with a Student t 95% interval, under the
    key suffixed ``_ci95`` as ``[lo, hi]`` (mean intervals clipped at 0, every mean metric being
    non-negative); a maximum's ``_ci95`` is None. A metric over a subset of the episodes also
    has ``<key>_episodes``; with no episode in it, its value and interval are None.
    ``by_alignment`` splits the success rate by target alignment; an alignment with no episodes
    has ``success_rate`` None.

    Args:
        records: The episodes of one condition.

    Returns:
        A JSON-ready dict of plain floats and ints.

    Raises:
        ValueError: If ``records`` is empty.
    """
    if not records:
        raise ValueError("summarize needs at least one episode record, got none")
    values = episode_values(records)
    out: dict[str, Any] = {"episodes": len(records)}
    for m in METRICS:
        sample = values[m.key]
        value: float | None
        ci: list[float] | None
        if not sample:
            value, ci = None, None
        elif m.kind == "rate":
            value, ci = _rate([v > 0.5 for v in sample])
        elif m.kind == "mean":
            value, ci = _mean(sample)
        else:
            value, ci = float(max(sample)), None
        out[m.key] = value
        out[f"{m.key}_ci95"] = ci
        if m.subset:
            out[f"{m.key}_episodes"] = len(sample)
    alignments = list(ALIGNMENTS) + sorted({r.alignment for r in records} - set(ALIGNMENTS))
    by_alignment: dict[str, dict[str, Any]] = {}
    for alignment in alignments:
        subset = [r.success for r in records if r.alignment == alignment]
        if subset:
            rate, ci = _rate(subset)
            by_alignment[alignment] = {
                "success_rate": rate,
                "success_rate_ci95": ci,
                "episodes": len(subset),
            }
        else:
            by_alignment[alignment] = {
                "success_rate": None,
                "success_rate_ci95": None,
                "episodes": 0,
            }
    out["by_alignment"] = by_alignment
    return out


# --------------------------------------------------------------------------- comparison


@dataclass(frozen=True)
class MetricChange:
    """One metric of a run against its baseline.

    Attributes:
        metric: Metric key, e.g. ``success_rate``.
        baseline: The baseline's value.
        current: The current run's value.
        delta: ``current - baseline``.
        p_value: Two-sided p-value of "no change".
        significant: ``p_value < alpha``.
        test: The test used (``two-proportion z``, ``welch``, ``welch (from ci95)``).
    """

    metric: str
    baseline: float
    current: float
    delta: float
    p_value: float
    significant: bool
    test: str = ""


def _standard_error_from_ci(metrics: Mapping[str, Any], key: str, n: int) -> float:
    """Standard error of a mean recovered from its stored Student t 95% interval.

    The upper half-width is used: ``summarize`` clips the lower bound at 0.
    """
    n = int(metrics.get(f"{key}_episodes", n))
    ci = metrics.get(f"{key}_ci95")
    if not ci or n < 2 or metrics.get(key) is None:
        return 0.0
    half = max(0.0, float(ci[1]) - float(metrics[key]))
    return half / student_t_ppf(0.975, n - 1)


def compare(
    current: Mapping[str, Any],
    baseline: Mapping[str, Any],
    n_cur: int | None = None,
    n_base: int | None = None,
    *,
    current_values: Mapping[str, Sequence[float]] | None = None,
    baseline_values: Mapping[str, Sequence[float]] | None = None,
    alpha: float = 0.05,
    metrics: Sequence[str] = COMPARED_METRICS,
) -> list[MetricChange]:
    """Compare two ``summarize`` dicts metric by metric.

    Rates use the pooled two-proportion z test on ``round(rate * n)`` counts. Means use
    Welch's t test: on the per-episode values when both ``current_values`` and
    ``baseline_values`` hold the metric (see :func:`episode_values`), else on the standard
    errors recovered from the ``_ci95`` intervals. No multiple-comparison correction is applied;
    callers gating on many metrics may pass a smaller ``alpha``.

    Args:
        current: The current run's metrics.
        baseline: The baseline's metrics.
        n_cur: Episodes of the current run; defaults to ``current["episodes"]``.
        n_base: Episodes of the baseline; defaults to ``baseline["episodes"]``.
        current_values: Optional per-episode values of the current run.
        baseline_values: Optional per-episode values of the baseline.
        alpha: Significance level.
        metrics: Which metrics to compare; ones missing from either dict are skipped.

    Returns:
        One :class:`MetricChange` per compared metric, in ``metrics`` order.
    """
    n_c = int(n_cur if n_cur is not None else current["episodes"])
    n_b = int(n_base if n_base is not None else baseline["episodes"])
    if n_c < 1 or n_b < 1:
        raise ValueError(f"compare needs episodes on both sides, got {n_c} and {n_b}")
    changes: list[MetricChange] = []
    for key in metrics:
        cur, base = current.get(key), baseline.get(key)
        if cur is None or base is None:
            continue
        cur, base = float(cur), float(base)
        m = BY_KEY.get(key)
        if m is not None and m.kind == "max":
            continue  # a maximum has no test
        # A metric over a subset of the episodes is tested on that subset's size.
        sub_c = int(current.get(f"{key}_episodes", n_c))
        sub_b = int(baseline.get(f"{key}_episodes", n_b))
        if sub_c < 1 or sub_b < 1:
            continue
        if key in RATE_METRICS:
            k_c = min(sub_c, max(0, round(cur * sub_c)))
            k_b = min(sub_b, max(0, round(base * sub_b)))
            p = two_proportion_test(k_c, sub_c, k_b, sub_b)
            test = "two-proportion z"
        elif (
            current_values is not None
            and baseline_values is not None
            and len(current_values.get(key, ())) >= 2
            and len(baseline_values.get(key, ())) >= 2
        ):
            p = welch_test(current_values[key], baseline_values[key])
            test = "welch"
        else:
            se_c = _standard_error_from_ci(current, key, n_c)
            se_b = _standard_error_from_ci(baseline, key, n_b)
            p = welch_from_moments(cur, se_c * se_c, sub_c, base, se_b * se_b, sub_b)
            test = "welch (from ci95)"
        changes.append(
            MetricChange(
                metric=key,
                baseline=base,
                current=cur,
                delta=cur - base,
                p_value=float(p),
                significant=bool(p < alpha),
                test=test,
            )
        )
    return changes
