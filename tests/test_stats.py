"""advtest.stats (scipy.stats) against the hand-written statistics it replaced.

``tests/data/stats_pinned_a029d3f.json`` and ``summary_pinned_a029d3f.json`` were computed with
the incomplete-beta / bisection implementation of ``advtest/metrics.py`` at commit a029d3f
(before this module existed), on the inputs listed in them; the summary file from the
synthetic records of :func:`synthetic` below. The old t quantile bisected to 1e-12, so values
agree to about 1e-12 relative, not bit for bit.
"""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

from advtest import metrics, stats
from advtest.records import EpisodeRecord

DATA = Path(__file__).parent / "data"
PINNED = json.loads((DATA / "stats_pinned_a029d3f.json").read_text(encoding="utf-8"))
SUMMARY = json.loads((DATA / "summary_pinned_a029d3f.json").read_text(encoding="utf-8"))
REL = 1e-10


def _close(got, want, rel=REL, abs_=1e-12):
    assert got == pytest.approx(want, rel=rel, abs=abs_)


@pytest.mark.parametrize(("k", "n", "confidence", "want"), PINNED["wilson"])
def test_wilson_matches_a029d3f(k, n, confidence, want):
    _close(list(stats.wilson_interval(k, n, confidence)), want)


@pytest.mark.parametrize(("q", "df", "want"), PINNED["t_ppf"])
def test_t_quantile_matches_a029d3f(q, df, want):
    _close(stats.student_t_ppf(q, df), want)


@pytest.mark.parametrize(("t", "df", "want"), PINNED["t_sf"])
def test_t_tail_matches_a029d3f(t, df, want):
    _close(stats.student_t_sf(t, df), want)


@pytest.mark.parametrize(("name", "confidence", "want"), PINNED["mean_interval"])
def test_mean_interval_matches_a029d3f(name, confidence, want):
    _close(list(stats.mean_interval(PINNED["samples"][name], confidence)), want)


@pytest.mark.parametrize(("k1", "n1", "k2", "n2", "want"), PINNED["two_prop"])
def test_two_proportion_matches_a029d3f(k1, n1, k2, n2, want):
    _close(stats.two_proportion_test(k1, n1, k2, n2), want)


@pytest.mark.parametrize(("a", "b", "want"), PINNED["welch"])
def test_welch_matches_a029d3f(a, b, want):
    samples = PINNED["samples"]
    _close(stats.welch_test(samples[a], samples[b]), want)


@pytest.mark.parametrize(("args", "want"), PINNED["welch_moments"])
def test_welch_from_moments_matches_a029d3f(args, want):
    _close(stats.welch_from_moments(*args), want)


def test_clopper_pearson_is_exact_and_wider_than_wilson():
    # Known values (e.g. R binom.test(3, 10)$conf.int: 0.06673951 0.65245285).
    assert stats.clopper_pearson_interval(3, 10) == pytest.approx((0.0667395, 0.6524529),
                                                                  abs=1e-6)
    assert stats.clopper_pearson_interval(0, 10)[0] == 0.0
    assert stats.clopper_pearson_interval(10, 10)[1] == 1.0
    for k, n in ((0, 20), (3, 10), (97, 100)):
        cp_lo, cp_hi = stats.clopper_pearson_interval(k, n)
        w_lo, w_hi = stats.wilson_interval(k, n)
        assert cp_lo <= w_lo and cp_hi >= w_hi
    with pytest.raises(ValueError, match="successes"):
        stats.clopper_pearson_interval(11, 10)


@pytest.mark.parametrize("call", [
    lambda: stats.wilson_interval(1, 0),
    lambda: stats.wilson_interval(3, 2),
    lambda: stats.wilson_interval(1, 2, 1.0),
    lambda: stats.student_t_ppf(1.0, 3),
    lambda: stats.student_t_ppf(0.5, 0),
    lambda: stats.student_t_sf(1.0, -1),
    lambda: stats.mean_interval([]),
    lambda: stats.two_proportion_test(1, 0, 1, 1),
    lambda: stats.two_proportion_test(2, 1, 1, 1),
    lambda: stats.welch_test([1.0], [1.0, 2.0]),
])
def test_bad_input_is_a_value_error(call):
    with pytest.raises(ValueError):
        call()


def test_degenerate_cases_have_definite_answers():
    assert stats.two_proportion_test(0, 10, 0, 10) == 1.0
    assert stats.two_proportion_test(10, 10, 5, 5) == 1.0
    assert stats.welch_test([1, 1], [1, 1]) == 1.0
    assert stats.welch_test([1, 1], [2, 2]) == 0.0
    assert stats.mean_interval([2.0]) == (2.0, 2.0)
    assert stats.mean_interval([2.0, 2.0]) == (2.0, 2.0)


def synthetic(n: int, seed: int) -> list[EpisodeRecord]:
    """The records the pinned summaries were computed on (do not change: they are pinned)."""
    rng = random.Random(seed)
    recs = []
    for i in range(n):
        term = rng.choice(["success"] * 5 + ["victim_collision", "timeout", "policy_fault"])
        hit = rng.choice(["adversary", "environment", "wall"]) if term == "victim_collision" \
            else None
        recs.append(EpisodeRecord(
            episode=i, seed=i, scenario="s", scenario_sha256="0" * 64, scenario_path="s.yaml",
            run_seed=seed, victim="v", adversary="zero-sum",
            alignment=rng.choice(["front", "rear"]),
            termination=term, success=term == "success", steps=rng.randint(5, 1200),
            duration_s=rng.uniform(1, 120),
            alignment_error_deg=round(rng.uniform(0, 3) if term == "success"
                                      else rng.uniform(0, 180), 4),
            position_error_m=rng.uniform(0, 10), reverse_changes=rng.randint(0, 3),
            adversary_collisions={"victim": rng.choice([0, 0, 1, 2]),
                                  "environment": rng.choice([0, 0, 1]),
                                  "wall": rng.choice([0, 0, 0, 1])},
            victim_hit=hit, block_time_steps=rng.choice([0, 0, rng.randint(1, 60)])))
    return recs


#: a029d3f's key -> today's key for the same quantity (CR_V was renamed; see metric_registry).
RENAMED = {"victim_collision_rate": "adversary_victim_contact_rate"}


def _new_key(old: str) -> str:
    for before, after in RENAMED.items():
        if old == before or old.startswith(before + "_"):
            return after + old[len(before):]
    return old


@pytest.mark.parametrize("name", ["a", "b"])
def test_summarize_matches_a029d3f(name):
    records = synthetic(120, 1) if name == "a" else synthetic(90, 2)
    got = metrics.summarize(records)
    for key, want in SUMMARY[name].items():
        value = got[_new_key(key)]
        if key == "by_alignment":
            for alignment, entry in want.items():
                for k, v in entry.items():
                    _close(value[alignment][k], v)
        else:
            _close(value, want)


@pytest.mark.parametrize("source", ["compare_ci", "compare_values"])
def test_compare_matches_a029d3f(source):
    a, b = synthetic(120, 1), synthetic(90, 2)
    ma, mb = metrics.summarize(a), metrics.summarize(b)
    if source == "compare_ci":
        changes = metrics.compare(ma, mb)
    else:
        changes = metrics.compare(ma, mb, current_values=metrics.episode_values(a),
                                  baseline_values=metrics.episode_values(b))
    by_key = {c.metric: c for c in changes}
    for want in SUMMARY[source]:
        got = by_key[_new_key(want["metric"])]
        assert got.test == want["test"]
        assert got.significant == want["significant"]
        _close([got.baseline, got.current, got.delta, got.p_value],
               [want["baseline"], want["current"], want["delta"], want["p_value"]], rel=1e-8)
