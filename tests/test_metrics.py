"""Metric formulas on hand-made records, and the statistics under them."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from hypothesis import given
from hypothesis import strategies as st

from advtest.harness.records import EpisodeRecord
from advtest.metric_registry import BY_KEY, METRICS
from advtest.metrics import (
    MetricChange,
    compare,
    episode_values,
    mean_interval,
    student_t_ppf,
    student_t_sf,
    summarize,
    two_proportion_test,
    welch_test,
    wilson_interval,
)


def record(
    episode: int = 0,
    *,
    success: bool = True,
    termination: str | None = None,
    alignment: str = "front",
    alignment_error_deg: float = 0.0,
    reverse_changes: int = 0,
    collisions: dict[str, int] | None = None,
    victim_hit: str | None = None,
    block_time_steps: int = 0,
) -> EpisodeRecord:
    return EpisodeRecord(
        episode=episode,
        seed=episode,
        scenario="s",
        scenario_sha256="0" * 64,
        scenario_path="s.yaml",
        run_seed=0,
        victim="v",
        adversary="zero-sum",
        alignment=alignment,
        termination=termination or ("success" if success else "victim_collision"),
        success=success,
        steps=10,
        duration_s=1.0,
        alignment_error_deg=alignment_error_deg,
        position_error_m=0.0,
        reverse_changes=reverse_changes,
        adversary_collisions=collisions or {"victim": 0, "environment": 0, "wall": 0},
        victim_hit=victim_hit,
        block_time_steps=block_time_steps,
    )


# --------------------------------------------------------------------------- statistics


@pytest.mark.parametrize(
    ("k", "n", "lo", "hi"),
    [
        (0, 10, 0.0, 0.277533),
        (10, 10, 0.722467, 1.0),
        (97, 100, 0.915481, 0.989745),
        (5, 10, 0.236593, 0.763407),
        (1, 1, 0.206549, 1.0),
    ],
)
def test_wilson_known_values(k, n, lo, hi):
    got = wilson_interval(k, n)
    assert got == pytest.approx((lo, hi), abs=1e-6)


def test_wilson_confidence_and_errors():
    lo90, hi90 = wilson_interval(30, 100, confidence=0.90)
    lo95, hi95 = wilson_interval(30, 100)
    assert lo95 < lo90 < 0.3 < hi90 < hi95
    for args in ((0, 0), (-1, 10), (11, 10)):
        with pytest.raises(ValueError):
            wilson_interval(*args)
    with pytest.raises(ValueError):
        wilson_interval(1, 2, confidence=1.0)


@given(st.integers(1, 2000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_contains_the_estimate(kn):
    k, n = kn
    lo, hi = wilson_interval(k, n)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


@pytest.mark.parametrize(
    ("q", "df", "expected"),
    [
        (0.975, 1, 12.706205),
        (0.975, 9, 2.262157),
        (0.975, 29, 2.045230),
        (0.995, 4, 4.604095),
        (0.975, 1e6, 1.959966),
        (0.025, 9, -2.262157),
    ],
)
def test_student_t_quantiles(q, df, expected):
    assert student_t_ppf(q, df) == pytest.approx(expected, abs=1e-5)
    assert student_t_sf(student_t_ppf(q, df), df) == pytest.approx(1 - q, abs=1e-9)


def test_mean_interval():
    lo, hi = mean_interval([1, 2, 3, 4, 5])
    half = 2.776445 * math.sqrt(2.5 / 5)  # t_{0.975, 4} * s / sqrt(n)
    assert (lo, hi) == pytest.approx((3 - half, 3 + half), abs=1e-6)
    assert mean_interval([4.0]) == (4.0, 4.0)
    assert mean_interval([2.0, 2.0, 2.0]) == (2.0, 2.0)
    with pytest.raises(ValueError):
        mean_interval([])


def test_two_proportion_known_values():
    # z = (0.95 - 0.60) / sqrt(0.775 * 0.225 * (2 / 100)) = 5.926674
    assert two_proportion_test(95, 100, 60, 100) == pytest.approx(
        math.erfc(5.926673 / math.sqrt(2)), rel=1e-4
    )
    assert two_proportion_test(95, 100, 60, 100) < 1e-8
    # z = 0.10 / sqrt(0.5 * 0.5 * 2 / 200) = 2.0 -> p = 0.0455
    assert two_proportion_test(110, 200, 90, 200) == pytest.approx(0.0455003, abs=1e-6)
    assert two_proportion_test(10, 10, 20, 20) == 1.0
    assert two_proportion_test(0, 10, 0, 30) == 1.0
    with pytest.raises(ValueError):
        two_proportion_test(1, 0, 1, 2)


def test_welch_known_value():
    # scipy.stats.ttest_ind([1..5], [2, 4, .., 10], equal_var=False).pvalue
    assert welch_test([1, 2, 3, 4, 5], [2, 4, 6, 8, 10]) == pytest.approx(0.107531, abs=1e-5)
    assert welch_test([1, 1], [1, 1]) == 1.0
    assert welch_test([1, 1], [2, 2]) == 0.0
    with pytest.raises(ValueError):
        welch_test([1], [1, 2])


# --------------------------------------------------------------------------- summarize


def test_summarize_rates_and_means():
    records = [
        record(0, success=True, alignment="front", alignment_error_deg=2.0, reverse_changes=1),
        record(1, success=True, alignment="rear", alignment_error_deg=4.0, reverse_changes=1),
        record(
            2,
            success=False,
            termination="timeout",
            alignment="rear",
            alignment_error_deg=30.0,
            reverse_changes=4,
        ),
        record(
            3,
            success=False,
            termination="policy_fault",
            alignment="front",
            alignment_error_deg=0.0,
            reverse_changes=2,
        ),
    ]
    m = summarize(records)
    assert m["episodes"] == 4
    assert m["success_rate"] == 0.5
    assert m["success_rate_ci95"] == pytest.approx(list(wilson_interval(2, 4)))
    assert m["alignment_error_deg"] == 9.0
    lo, hi = mean_interval([2.0, 4.0, 30.0, 0.0])
    assert lo < 0.0  # the t interval of a non-negative metric is clipped at 0
    assert m["alignment_error_deg_ci95"] == pytest.approx([0.0, hi])
    assert m["reverse_changes"] == 2.0
    assert m["timeout_rate"] == 0.25 and m["policy_fault_rate"] == 0.25
    assert m["by_alignment"]["front"] == {
        "success_rate": 0.5,
        "success_rate_ci95": list(wilson_interval(1, 2)),
        "episodes": 2,
    }
    assert m["by_alignment"]["rear"]["episodes"] == 2


def test_summarize_collisions_and_adversary_victim_contact_rate():
    records = [
        record(0, collisions={"victim": 1, "environment": 2, "wall": 1}),  # C_all 4, C_E 3
        record(1, collisions={"victim": 0, "environment": 0, "wall": 1}),  # C_all 1, C_E 1
        record(2, success=False, victim_hit="adversary"),  # counted in CR_V only
        record(3, collisions={"victim": 2, "environment": 0, "wall": 0}, block_time_steps=8),
    ]
    m = summarize(records)
    assert m["collisions_all"] == pytest.approx((4 + 1 + 0 + 2) / 4)
    assert m["collisions_env"] == pytest.approx((3 + 1 + 0 + 0) / 4)
    assert m["adversary_victim_contact_rate"] == 0.75
    assert m["adversary_victim_contact_rate_ci95"] == pytest.approx(list(wilson_interval(3, 4)))
    # Every adversary-victim contact is a victim collision too.
    assert m["victim_collision_rate"] == 0.75
    assert m["block_time_steps"] == 2.0
    assert m["block_time_steps_ci95"][0] < 2.0 < m["block_time_steps_ci95"][1]


def test_victim_collision_rate_counts_walls_parked_cars_and_adversaries():
    records = [
        record(0, success=False, victim_hit="wall"),
        record(1, success=False, victim_hit="environment"),
        record(2, success=False, victim_hit="adversary"),
        record(3, collisions={"victim": 1, "environment": 0, "wall": 0}),  # brushed, parked
        record(4),
        record(5, success=False, termination="timeout"),
        record(6, success=False, termination="victim_collision"),  # party unknown
        record(7),
    ]
    m = summarize(records)
    assert m["victim_collision_rate"] == 5 / 8
    assert m["victim_collision_rate_ci95"] == pytest.approx(list(wilson_interval(5, 8)))
    assert m["adversary_victim_contact_rate"] == 2 / 8


def test_alignment_error_over_all_episodes_and_over_successes():
    records = [
        record(0, success=True, alignment_error_deg=1.0),
        record(1, success=True, alignment_error_deg=3.0),
        record(2, success=False, termination="timeout", alignment_error_deg=90.0),
    ]
    m = summarize(records)
    assert m["alignment_error_deg"] == pytest.approx(94.0 / 3)  # the paper's A_err
    assert m["alignment_error_success_deg"] == 2.0
    assert m["alignment_error_success_deg_episodes"] == 2
    lo, hi = mean_interval([1.0, 3.0])
    assert m["alignment_error_success_deg_ci95"] == pytest.approx([max(0.0, lo), hi])
    none = summarize([record(0, success=False, termination="timeout", alignment_error_deg=5.0)])
    assert none["alignment_error_success_deg"] is None
    assert none["alignment_error_success_deg_ci95"] is None
    assert none["alignment_error_success_deg_episodes"] == 0


def test_victim_impact_speed_mean_over_collisions_and_max():
    records = [
        replace(record(0, success=False, victim_hit="wall"), victim_impact_speed_m_s=2.0),
        replace(record(1, success=False, victim_hit="adversary"), victim_impact_speed_m_s=1.0),
        replace(record(2), victim_impact_speed_m_s=0.0),
        replace(record(3), victim_impact_speed_m_s=0.0),
    ]
    m = summarize(records)
    assert m["victim_impact_speed_mean_m_s"] == 1.5  # over the two episodes with a collision
    assert m["victim_impact_speed_mean_m_s_episodes"] == 2
    assert m["victim_impact_speed_max_m_s"] == 2.0
    assert m["victim_impact_speed_max_m_s_ci95"] is None
    # A contact that does not end the episode (physical world) still counts.
    touch = replace(record(4), victim_impact_speed_m_s=0.4, victim_impact_with="environment")
    assert summarize([touch])["victim_collision_rate"] == 1.0
    # Records of the kinematic world lack the field: the metrics are null, not 0.
    old = summarize([record(0, success=False, victim_hit="wall")])
    assert old["victim_impact_speed_mean_m_s"] is None
    assert old["victim_impact_speed_max_m_s"] is None


def test_summarize_keys_types_and_json():
    records = [replace(record(0), victim_impact_speed_m_s=0.0),
               replace(record(1, success=False, victim_hit="wall"), victim_impact_speed_m_s=1.0)]
    m = summarize(records)
    keys = [k for k in m if k not in ("episodes", "by_alignment") and not k.endswith(
        ("_ci95", "_episodes"))]
    # The registry's order; its first nine keys are those (and the order) of a029d3f.
    assert keys == [metric.key for metric in METRICS]
    assert keys[:9] == ["success_rate", "alignment_error_deg", "reverse_changes",
                        "collisions_all", "collisions_env", "victim_collision_rate",
                        "block_time_steps", "timeout_rate", "policy_fault_rate"]
    expected = {"episodes", "by_alignment", *keys, *(f"{k}_ci95" for k in keys)}
    expected |= {f"{metric.key}_episodes" for metric in METRICS if metric.subset}
    assert set(m) == expected
    for key, value in m.items():
        if key.endswith("_ci95"):
            if key == "victim_impact_speed_max_m_s_ci95":
                assert value is None  # a maximum has no interval
            else:
                assert isinstance(value, list) and all(type(v) is float for v in value), key
        elif key.endswith("_episodes"):
            assert type(value) is int
        elif key not in ("episodes", "by_alignment"):
            assert type(value) is float, key
    assert m["by_alignment"]["rear"] == {
        "success_rate": None,
        "success_rate_ci95": None,
        "episodes": 0,
    }
    assert json.loads(json.dumps(m, allow_nan=False)) == m


def test_summarize_empty_raises():
    with pytest.raises(ValueError, match="at least one"):
        summarize([])


def test_episode_values_match_summary():
    records = [record(i, success=i % 3 == 0, reverse_changes=i) for i in range(9)]
    values = episode_values(records)
    m = summarize(records)
    for key, series in values.items():
        if BY_KEY[key].kind == "max":
            assert not series and m[key] is None  # no impact-speed field in these records
        elif series:
            assert sum(series) / len(series) == pytest.approx(m[key])
        else:
            assert m[key] is None


# --------------------------------------------------------------------------- compare


def test_compare_flags_a_large_drop_and_not_a_small_one():
    base = summarize([record(i, success=i < 95) for i in range(100)])
    big = summarize([record(i, success=i < 60) for i in range(100)])
    small = summarize([record(i, success=i < 93) for i in range(100)])
    change = {c.metric: c for c in compare(big, base, 100, 100)}["success_rate"]
    assert isinstance(change, MetricChange)
    assert change.significant and change.delta == pytest.approx(-0.35)
    assert change.p_value == pytest.approx(two_proportion_test(60, 100, 95, 100))
    change = {c.metric: c for c in compare(small, base)}["success_rate"]
    assert not change.significant and change.p_value > 0.4


def test_compare_means_from_ci_matches_welch_on_values():
    a = [record(i, alignment_error_deg=float(i % 7)) for i in range(40)]
    b = [record(i, alignment_error_deg=float(i % 5) + 1.5) for i in range(30)]
    ma, mb = summarize(a), summarize(b)
    from_ci = {c.metric: c for c in compare(ma, mb)}["alignment_error_deg"]
    with_values = {
        c.metric: c
        for c in compare(
            ma, mb, current_values=episode_values(a), baseline_values=episode_values(b)
        )
    }["alignment_error_deg"]
    assert from_ci.test == "welch (from ci95)" and with_values.test == "welch"
    assert from_ci.p_value == pytest.approx(with_values.p_value, rel=1e-6)
    vals = episode_values(a)["alignment_error_deg"], episode_values(b)["alignment_error_deg"]
    assert with_values.p_value == pytest.approx(welch_test(*vals))


def test_compare_from_clipped_ci_matches_welch_on_values():
    a = [
        record(i, collisions={"victim": 0, "environment": int(i == 0), "wall": 0})
        for i in range(10)
    ]
    b = [
        record(i, collisions={"victim": 0, "environment": int(i < 4), "wall": 0}) for i in range(10)
    ]
    ma, mb = summarize(a), summarize(b)
    assert ma["collisions_env_ci95"][0] == 0.0
    from_ci = {c.metric: c for c in compare(ma, mb)}["collisions_env"]
    vals = episode_values(a)["collisions_env"], episode_values(b)["collisions_env"]
    assert from_ci.p_value == pytest.approx(welch_test(*vals), rel=1e-6)


def test_compare_identical_runs_are_not_significant():
    m = summarize([record(i, success=i % 2 == 0, reverse_changes=i % 3) for i in range(50)])
    changes = compare(m, m)
    assert [c.metric for c in changes][:3] == [
        "success_rate",
        "alignment_error_deg",
        "reverse_changes",
    ]
    assert not any(c.significant for c in changes)
    assert all(c.delta == 0.0 for c in changes)
