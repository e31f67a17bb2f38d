"""Domain-free statistics: confidence intervals and two-sample tests, on ``scipy.stats``.

Nothing here knows about parking or episode records; :mod:`advtest.metrics` applies these to
the study's metrics. What is computed, and by which library call:

- :func:`wilson_interval`: the Wilson score interval of a binomial proportion
  (``scipy.stats.binomtest(k, n).proportion_ci(method="wilson")``), good coverage near 0 and 1
  where the study lives;
- :func:`clopper_pearson_interval`: the exact (Clopper-Pearson) interval
  (``proportion_ci(method="exact")``), conservative;
- :func:`mean_interval`: the Student t interval of a mean (``scipy.stats.t.ppf``);
- :func:`two_proportion_test`: the pooled two-proportion z test, two-sided
  (``scipy.stats.norm.sf``);
- :func:`welch_test` and :func:`welch_from_moments`: Welch's unequal-variance t test, on the
  samples (``scipy.stats.ttest_ind(equal_var=False)``) or on means and standard errors
  (``scipy.stats.ttest_ind_from_stats``).

Degenerate inputs that scipy answers with NaN (no spread in either sample, all successes or all
failures in both) get the definite answers documented on each function, so callers never see
NaN.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from scipy import stats as _st

__all__ = [
    "clopper_pearson_interval",
    "mean_interval",
    "student_t_ppf",
    "student_t_sf",
    "two_proportion_test",
    "welch_from_moments",
    "welch_test",
    "wilson_interval",
]


def _check_confidence(confidence: float) -> None:
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


def _check_counts(successes: int, n: int, name: str) -> None:
    if n < 1:
        raise ValueError(f"{name} needs n >= 1, got n={n}")
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, {n}], got {successes}")


def student_t_sf(t: float, df: float) -> float:
    """Upper tail probability P(T > t) of Student's t with ``df`` degrees of freedom.

    Raises:
        ValueError: If ``df`` is not positive.
    """
    if df <= 0:
        raise ValueError(f"degrees of freedom must be positive, got {df}")
    return float(_st.t.sf(t, df))


def student_t_ppf(q: float, df: float) -> float:
    """The ``q`` quantile of Student's t with ``df`` degrees of freedom.

    Raises:
        ValueError: If ``q`` is outside (0, 1) or ``df`` is not positive.
    """
    if not 0.0 < q < 1.0:
        raise ValueError(f"quantile must be in (0, 1), got {q}")
    if df <= 0:
        raise ValueError(f"degrees of freedom must be positive, got {df}")
    return float(_st.t.ppf(q, df))


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (two-sided).

    Args:
        successes: Number of successes, ``0 <= successes <= n``.
        n: Number of trials, positive.
        confidence: Two-sided confidence level in (0, 1).

    Returns:
        ``(lo, hi)`` within [0, 1]; exactly 0 (1) at the lower (upper) end when no (every)
        trial succeeded.

    Raises:
        ValueError: If ``n < 1``, ``successes`` is outside [0, n] or ``confidence`` outside
            (0, 1).
    """
    _check_confidence(confidence)
    _check_counts(successes, n, "wilson_interval")
    ci = _st.binomtest(int(successes), int(n)).proportion_ci(
        confidence_level=confidence, method="wilson")
    lo = 0.0 if successes == 0 else max(0.0, float(ci.low))
    hi = 1.0 if successes == n else min(1.0, float(ci.high))
    return lo, hi


def clopper_pearson_interval(successes: int, n: int,
                             confidence: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) interval of a binomial proportion (two-sided).

    Args:
        successes: Number of successes, ``0 <= successes <= n``.
        n: Number of trials, positive.
        confidence: Two-sided confidence level in (0, 1).

    Returns:
        ``(lo, hi)`` within [0, 1].

    Raises:
        ValueError: As :func:`wilson_interval`.
    """
    _check_confidence(confidence)
    _check_counts(successes, n, "clopper_pearson_interval")
    ci = _st.binomtest(int(successes), int(n)).proportion_ci(
        confidence_level=confidence, method="exact")
    return float(ci.low), float(ci.high)


def mean_interval(values: Sequence[float], confidence: float = 0.95) -> tuple[float, float]:
    """Student t interval of a mean (two-sided).

    Args:
        values: The sample; at least one value.
        confidence: Two-sided confidence level in (0, 1).

    Returns:
        ``(lo, hi)``; ``(mean, mean)`` when there are fewer than two values or no spread.

    Raises:
        ValueError: If ``values`` is empty or ``confidence`` outside (0, 1).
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
    return float(2.0 * _st.norm.sf(abs(z)))


def welch_from_moments(mean_a: float, se2_a: float, n_a: int,
                       mean_b: float, se2_b: float, n_b: int) -> float:
    """Two-sided Welch t test from means and squared standard errors of the means.

    Args:
        mean_a: Mean of sample a.
        se2_a: Squared standard error of that mean (``variance / n_a``), non-negative.
        n_a: Size of sample a.
        mean_b: Mean of sample b.
        se2_b: Squared standard error of that mean.
        n_b: Size of sample b.

    Returns:
        The p-value. With no spread on either side: 1.0 if the means agree, else 0.0. A side
        with no spread (or a single value) adds nothing to the Welch-Satterthwaite degrees of
        freedom; with no side left to give them, ``max(n_a + n_b - 2, 1)`` are used.
    """
    se2 = se2_a + se2_b
    if se2 <= 0.0:
        return 1.0 if mean_a == mean_b else 0.0
    usable_a = se2_a > 0.0 and n_a > 1
    usable_b = se2_b > 0.0 and n_b > 1
    if usable_a and usable_b:
        result = _st.ttest_ind_from_stats(
            mean_a, math.sqrt(se2_a * n_a), n_a, mean_b, math.sqrt(se2_b * n_b), n_b,
            equal_var=False)
        return float(min(1.0, result.pvalue))
    terms = 0.0
    if usable_a:
        terms += se2_a * se2_a / (n_a - 1)
    if usable_b:
        terms += se2_b * se2_b / (n_b - 1)
    df = se2 * se2 / terms if terms > 0.0 else float(max(n_a + n_b - 2, 1))
    t = (mean_a - mean_b) / math.sqrt(se2)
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
    if va > 0.0 and vb > 0.0:
        return float(min(1.0, _st.ttest_ind(a, b, equal_var=False).pvalue))
    return welch_from_moments(ma, va / len(a), len(a), mb, vb / len(b), len(b))
