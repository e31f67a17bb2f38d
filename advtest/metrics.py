"""Metrics of the study (paper tables 1 and 2) as pure functions of episode records.

``summarize`` turns a run's :class:`~advtest.harness.records.EpisodeRecord` list into the
``metrics`` dict of ``results.json``; ``compare`` tests a run's metrics against a baseline's.

Statistics use the standard library only (no scipy at run time):

- rates get a Wilson score interval (good coverage near 0 and 1, where the study lives);
- means get a Student t interval, the t quantile from the regularised incomplete beta function;
- a difference of rates is tested with the pooled two-proportion z test (two-sided);
- a difference of means is tested with Welch's unequal-variance t test, on the per-episode
  values when they are given, else on the standard errors recovered from the stored ``_ci95``
  intervals (``(hi - mean) / t_{0.975, n-1}``), which is the same test on summary statistics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

from advtest.harness.records import EpisodeRecord

#: Rate metrics: fraction of episodes, Wilson interval, two-proportion test.
RATE_METRICS: tuple[str, ...] = (
    "success_rate",
    "victim_collision_rate",
    "timeout_rate",
    "policy_fault_rate",
)
#: Mean metrics: mean per episode, Student t interval, Welch test.
MEAN_METRICS: tuple[str, ...] = (
    "alignment_error_deg",
    "reverse_changes",
    "collisions_all",
    "collisions_env",
    "block_time_steps",
)
#: Metrics ``compare`` looks at, in report order.
COMPARED_METRICS: tuple[str, ...] = (
    "success_rate",
    "alignment_error_deg",
    "reverse_changes",
    "timeout_rate",
    "collisions_all",
    "collisions_env",
    "victim_collision_rate",
    "block_time_steps",
)
ALIGNMENTS: tuple[str, ...] = ("front", "rear")

_Z = NormalDist()


# --------------------------------------------------------------------------- distributions


def _betacf(a: float, b: float, x: float) -> float:
    """Continued fraction of the incomplete beta function (modified Lentz)."""
    tiny = 1e-300
    qab, qap, qam = a + b, a + 1.0, a - 1.0
    c, d = 1.0, 1.0 - qab * x / qap
    d = 1.0 / (d if abs(d) > tiny else tiny)
    h = d
    for m in range(1, 400):
        m2 = 2 * m
        aa = m * (b - m) * x / ((qam + m2) * (a + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        h *= d * c
        aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2))
        d = 1.0 + aa * d
        d = 1.0 / (d if abs(d) > tiny else tiny)
        c = 1.0 + aa / c
        c = c if abs(c) > tiny else tiny
        delta = d * c
        h *= delta
        if abs(delta - 1.0) < 1e-15:
            break
    return h


def _betainc(a: float, b: float, x: float) -> float:
    """Regularised incomplete beta function I_x(a, b)."""
    if x <= 0.0:
        return 0.0
    if x >= 1.0:
        return 1.0
    log_front = (
        math.lgamma(a + b) - math.lgamma(a) - math.lgamma(b) + a * math.log(x) + b * math.log1p(-x)
    )
    front = math.exp(log_front)
    if x < (a + 1.0) / (a + b + 2.0):
        return front * _betacf(a, b, x) / a
    return 1.0 - front * _betacf(b, a, 1.0 - x) / b


def student_t_sf(t: float, df: float) -> float:
    """Upper tail probability P(T > t) of Student's t with ``df`` degrees of freedom."""
    if df <= 0:
        raise ValueError(f"degrees of freedom must be positive, got {df}")
    if math.isinf(t):
        return 0.0 if t > 0 else 1.0
    tail = 0.5 * _betainc(df / 2.0, 0.5, df / (df + t * t))
    return tail if t >= 0 else 1.0 - tail


def student_t_ppf(q: float, df: float) -> float:
    """The ``q`` quantile of Student's t with ``df`` degrees of freedom (bisection, 1e-12)."""
    if not 0.0 < q < 1.0:
        raise ValueError(f"quantile must be in (0, 1), got {q}")
    if q == 0.5:
        return 0.0
    if q < 0.5:
        return -student_t_ppf(1.0 - q, df)
    lo, hi = 0.0, 1.0
    while student_t_sf(hi, df) > 1.0 - q:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if student_t_sf(mid, df) > 1.0 - q:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12 * max(1.0, hi):
            break
    return 0.5 * (lo + hi)


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


# --------------------------------------------------------------------------- intervals, tests


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Args:
        successes: Number of successes, ``0 <= successes <= n``.
        n: Number of trials, positive.
        confidence: Two-sided confidence level.

    Returns:
        ``(lo, hi)`` within [0, 1].

    Raises:
        ValueError: If ``n < 1`` or ``successes`` is outside [0, n].
    """
    _check_confidence(confidence)
    if n < 1:
        raise ValueError(f"wilson_interval needs n >= 1, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")
    z = _Z.inv_cdf(0.5 + confidence / 2.0)
    p = successes / n
    z2 = z * z
    denom = 1.0 + z2 / n
    centre = (p + z2 / (2.0 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denom
    lo = 0.0 if successes == 0 else max(0.0, centre - half)
    hi = 1.0 if successes == n else min(1.0, centre + half)
    return float(lo), float(hi)


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student t interval of a mean.

    Args:
        values: The sample; at least one value.
        confidence: Two-sided confidence level.

    Returns:
        ``(lo, hi)``; ``(mean, mean)`` when there are fewer than two values or no spread.

    Raises:
        ValueError: If ``values`` is empty.
    """
    _check_confidence(confidence)
    n = len(values)
    if n == 0:
        raise ValueError("mean_interval needs at least one value")
    mean = math.fsum(values) / n
    if n < 2:
        return float(mean), float(mean)
    var = math.fsum((v - mean) ** 2 for v in values) / (n - 1)
    if var <= 0.0:
        return float(mean), float(mean)
    half = student_t_ppf(0.5 + confidence / 2.0, n - 1) * math.sqrt(var / n)
    return float(mean - half), float(mean + half)


def two_proportion_test(k1: int, n1: int, k2: int, n2: int) -> float:
    """Two-sided pooled two-proportion z test of ``k1/n1 == k2/n2``.

    Returns:
        The p-value; 1.0 when both samples are all successes or all failures.

    Raises:
        ValueError: If a sample is empty or a count is outside [0, n].
    """
    if n1 < 1 or n2 < 1:
        raise ValueError(f"two_proportion_test needs n1, n2 >= 1, got {n1}, {n2}")
    if not (0 <= k1 <= n1 and 0 <= k2 <= n2):
        raise ValueError(f"counts out of range: {k1}/{n1}, {k2}/{n2}")
    pooled = (k1 + k2) / (n1 + n2)
    se = math.sqrt(pooled * (1.0 - pooled) * (1.0 / n1 + 1.0 / n2))
    if se == 0.0:
        return 1.0
    z = (k1 / n1 - k2 / n2) / se
    return float(math.erfc(abs(z) / math.sqrt(2.0)))


def _welch_from_moments(
    mean_a: float, se2_a: float, n_a: int, mean_b: float, se2_b: float, n_b: int
) -> float:
    """Welch's t test from means and squared standard errors of the means."""
    se2 = se2_a + se2_b
    if se2 <= 0.0:
        return 1.0 if mean_a == mean_b else 0.0
    t = (mean_a - mean_b) / math.sqrt(se2)
    terms = 0.0
    if se2_a > 0.0 and n_a > 1:
        terms += se2_a * se2_a / (n_a - 1)
    if se2_b > 0.0 and n_b > 1:
        terms += se2_b * se2_b / (n_b - 1)
    df = se2 * se2 / terms if terms > 0.0 else float(max(n_a + n_b - 2, 1))
    return float(min(1.0, 2.0 * student_t_sf(abs(t), df)))


def welch_test(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided Welch (unequal variances) t test of equal means.

    Returns:
        The p-value; with no spread in either sample, 1.0 if the means agree, else 0.0.

    Raises:
        ValueError: If a sample has fewer than two values.
    """
    if len(a) < 2 or len(b) < 2:
        raise ValueError(f"welch_test needs two values per sample, got {len(a)} and {len(b)}")
    ma, mb = math.fsum(a) / len(a), math.fsum(b) / len(b)
    va = math.fsum((x - ma) ** 2 for x in a) / (len(a) - 1)
    vb = math.fsum((x - mb) ** 2 for x in b) / (len(b) - 1)
    return _welch_from_moments(ma, va / len(a), len(a), mb, vb / len(b), len(b))


# --------------------------------------------------------------------------- per episode


def victim_collided_with_adversary(record: EpisodeRecord) -> bool:
    """Whether an adversary and the victim collided in this episode (CR_V's event)."""
    return record.adversary_collisions.get("victim", 0) > 0 or record.victim_hit == "adversary"


def collisions_all(record: EpisodeRecord) -> int:
    """Adversary collision events with the victim, environment vehicles or walls (C_all)."""
    return int(sum(record.adversary_collisions.values()))


def collisions_env(record: EpisodeRecord) -> int:
    """Adversary collision events with environment vehicles or walls (C_E)."""
    counts = record.adversary_collisions
    return int(counts.get("environment", 0) + counts.get("wall", 0))


def episode_values(records: Sequence[EpisodeRecord]) -> dict[str, list[float]]:
    """Per-episode values of every metric (rates as 0/1), for ``compare``'s Welch test."""
    return {
        "success_rate": [float(r.success) for r in records],
        "victim_collision_rate": [float(victim_collided_with_adversary(r)) for r in records],
        "timeout_rate": [float(r.termination == "timeout") for r in records],
        "policy_fault_rate": [float(r.termination == "policy_fault") for r in records],
        "alignment_error_deg": [float(r.alignment_error_deg) for r in records],
        "reverse_changes": [float(r.reverse_changes) for r in records],
        "collisions_all": [float(collisions_all(r)) for r in records],
        "collisions_env": [float(collisions_env(r)) for r in records],
        "block_time_steps": [float(r.block_time_steps) for r in records],
    }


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

    Every rate comes with a Wilson 95% interval and every mean with a Student t 95% interval,
    under the key suffixed ``_ci95`` as ``[lo, hi]`` (mean intervals clipped at 0, every mean
    metric being non-negative). ``by_alignment`` splits the success rate
    by target alignment; an alignment with no episodes has ``success_rate`` None.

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
    for key in (
        "success_rate",
        "alignment_error_deg",
        "reverse_changes",
        "collisions_all",
        "collisions_env",
        "victim_collision_rate",
        "block_time_steps",
        "timeout_rate",
        "policy_fault_rate",
    ):
        if key in RATE_METRICS:
            value, ci = _rate([v > 0.5 for v in values[key]])
        else:
            value, ci = _mean(values[key])
        out[key] = value
        out[f"{key}_ci95"] = ci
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
        if key in RATE_METRICS:
            k_c = min(n_c, max(0, round(cur * n_c)))
            k_b = min(n_b, max(0, round(base * n_b)))
            p = two_proportion_test(k_c, n_c, k_b, n_b)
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
            p = _welch_from_moments(cur, se_c * se_c, n_c, base, se_b * se_b, n_b)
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
