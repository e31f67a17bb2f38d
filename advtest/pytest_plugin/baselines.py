"""Baselines: a run's metrics stored beside the test, and significant regressions against them."""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

from advtest.harness.gates import Result
from advtest.harness.gates import format_value as _fmt
from advtest.metric_registry import COMPARED_METRICS, METRICS
from advtest.pytest_plugin.session import RUNNER_KEY, AdvtestSession, safe_name

# advtest.metrics (scipy) is imported inside compare_baseline: this plugin is loaded into every
# pytest session of an environment where advtest is installed.

#: Significance level of the baseline regression tests (two-sided).
BASELINE_ALPHA = 0.05


class BaselineFailure(AssertionError):
    """A run significantly worse than its stored baseline, or a baseline just created."""


def mean_tolerances() -> dict[str, float]:
    """Per mean metric: how much worse it may get, in its unit, before a change fails."""
    return {m.key: m.tolerance for m in METRICS if m.kind == "mean" and m.tolerance is not None}


def higher_is_better() -> frozenset[str]:
    """The metrics where a higher value is better."""
    return frozenset(m.key for m in METRICS if m.higher_is_better)


def baseline_path(request: pytest.FixtureRequest, name: str) -> Path:
    """``<test dir>/baselines/<test name>-<name>.yaml`` for the requesting test."""
    test = safe_name(request.node.name)
    safe = safe_name(name)
    if not safe:
        raise ValueError(f"baseline name {name!r} has no usable characters")
    return Path(request.node.path).parent / "baselines" / f"{test}-{safe}.yaml"


def baseline_data(result: Result) -> dict[str, Any]:
    """The readable baseline of a result: run identity, metrics with their 95% intervals."""
    s = result.spec
    metrics: dict[str, Any] = {}
    for key in COMPARED_METRICS:
        value = result.metrics.get(key)
        ci = result.metrics.get(f"{key}_ci95")
        entry = {"value": None if value is None else _round(value),
                 "ci95": [_round(ci[0]), _round(ci[1])] if ci else None}
        if f"{key}_episodes" in result.metrics:  # a metric over a subset of the episodes
            entry["episodes"] = int(result.metrics[f"{key}_episodes"])
        metrics[key] = entry
    return {
        "scenario": s.scenario,
        "scenario_sha256": result.condition.get("scenario_sha256"),
        "victim": s.victim,
        "victim_sha256": result.condition.get("victim_sha256"),
        "adversary": s.adversary,
        "episodes": len(result.records),
        "seed": s.seed,
        "metrics": metrics,
    }


def _round(x: float) -> float:
    return float(f"{float(x):.6g}")


_HEADER = ("# advtest baseline: rewrite with `pytest --advtest-regen`. Rates are compared with a\n"
           "# two-proportion z test, means with Welch's t test plus a per-metric tolerance.\n")


def _dump(data: Mapping[str, Any]) -> str:
    """Baseline YAML: the run's identity, then one line per metric (diffs stay readable)."""
    head = {k: v for k, v in data.items() if k != "metrics"}
    lines = [_HEADER + yaml.safe_dump(head, sort_keys=False, width=1000), "metrics:\n"]
    for key, entry in data["metrics"].items():
        flow = yaml.safe_dump(entry, sort_keys=False, default_flow_style=True, width=1000)
        lines.append(f"  {key}: {flow.strip()}\n")
    return "".join(lines)


@dataclass(frozen=True)
class BaselineChange:
    """One metric against the baseline."""

    metric: str
    baseline: float
    obtained: float
    p_value: float
    test: str
    regression: bool
    improvement: bool
    tolerance: float | None


def compare_baseline(result: Result, baseline: Mapping[str, Any], *,
                     alpha: float = BASELINE_ALPHA,
                     tolerances: Mapping[str, float] | None = None) -> list[BaselineChange]:
    """Metric-by-metric changes of ``result`` against a stored baseline (see module docs)."""
    from advtest.metrics import RATE_METRICS, compare, episode_values

    tol = {**mean_tolerances(), **(tolerances or {})}
    higher = higher_is_better()
    stored = baseline.get("metrics") or {}
    if "victim_collision_rate" in stored and "adversary_victim_contact_rate" not in stored:
        raise BaselineFailure(
            "advtest baseline predates the metric registry: its victim_collision_rate is the "
            "adversary-victim contact rate, now adversary_victim_contact_rate "
            "(victim_collision_rate now counts every victim collision; new: "
            "alignment_error_success_deg, victim_impact_speed_mean_m_s); rewrite it with "
            "--advtest-regen")
    base_metrics: dict[str, Any] = {}
    for key, entry in stored.items():
        if isinstance(entry, Mapping) and entry.get("value") is not None:
            base_metrics[key] = float(entry["value"])
            if entry.get("ci95"):
                base_metrics[f"{key}_ci95"] = list(entry["ci95"])
            if entry.get("episodes") is not None:
                base_metrics[f"{key}_episodes"] = int(entry["episodes"])
    changes = compare(result.metrics, base_metrics, len(result.records),
                      int(baseline["episodes"]),
                      current_values=episode_values(result.records), alpha=alpha,
                      metrics=[k for k in stored if k in base_metrics])
    out = []
    for c in changes:
        worse = c.delta < 0 if c.metric in higher else c.delta > 0
        metric_tol = None if c.metric in RATE_METRICS else float(tol.get(c.metric, 0.0))
        beyond = True if metric_tol is None else abs(c.delta) > metric_tol
        out.append(BaselineChange(c.metric, c.baseline, c.current, c.p_value, c.test,
                                  regression=c.significant and worse and beyond,
                                  improvement=c.significant and not worse and beyond,
                                  tolerance=metric_tol))
    return out


def _table(changes: Sequence[BaselineChange], n_base: int, n_obt: int) -> str:
    rows = [f"  {'metric':<22} {'baseline':>10} {'obtained':>10} {'change':>10}  "
            f"{'p':>7}  test"]
    for c in changes:
        flag = "  REGRESSION" if c.regression else ("  improved" if c.improvement else "")
        tol = f", tolerance {c.tolerance:g}" if c.tolerance is not None else ""
        rows.append(f"  {c.metric:<22} {_fmt(c.baseline):>10} {_fmt(c.obtained):>10} "
                    f"{c.obtained - c.baseline:>+10.3f}  {c.p_value:>7.3g}  {c.test}{tol}{flag}")
    return f"  ({n_base} baseline episodes, {n_obt} obtained)\n" + "\n".join(rows)


def check_baseline(result: Result, name: str, request: pytest.FixtureRequest, *,
                   alpha: float = BASELINE_ALPHA,
                   tolerances: Mapping[str, float] | None = None) -> None:
    """Compare ``result`` with its stored baseline; write it if missing or with ``--advtest-regen``.

    Args:
        result: A ``Result`` of the ``advtest`` fixture.
        name: Baseline name, unique within the test.
        request: The test's ``request`` fixture (locates the baseline beside the test file).
        alpha: Two-sided significance level of the regression tests.
        tolerances: Per-metric overrides of ``MEAN_TOLERANCES``.

    Raises:
        BaselineFailure: The baseline was missing (now written), or a metric is significantly
            worse; the obtained values are then in ``<name>.obtained.yaml``.
    """
    __tracebackhide__ = True
    session: AdvtestSession = request.config.stash[RUNNER_KEY]
    path = baseline_path(request, name)
    obtained_path = path.with_suffix(".obtained.yaml")
    if path in session.used_baselines:
        raise ValueError(f"baseline {path.name} checked twice in one session: give each "
                         "check_baseline call of a test its own name")
    session.used_baselines.add(path)
    data = baseline_data(result)
    text = _dump(data)
    if request.config.getoption("advtest_regen") or not path.exists():
        existed = path.exists()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        obtained_path.unlink(missing_ok=True)
        if not existed and not request.config.getoption("advtest_regen"):
            raise BaselineFailure(f"advtest baseline {path} did not exist: written now from "
                                  f"{result.command}; check it in and rerun")
        return
    baseline = yaml.safe_load(path.read_text(encoding="utf-8"))
    if not isinstance(baseline, dict) or "metrics" not in baseline or "episodes" not in baseline:
        raise BaselineFailure(f"{path}: not an advtest baseline (no metrics/episodes); "
                              "rewrite it with --advtest-regen")
    changes = compare_baseline(result, baseline, alpha=alpha, tolerances=tolerances)
    regressions = [c for c in changes if c.regression]
    if not regressions:
        obtained_path.unlink(missing_ok=True)
        return
    obtained_path.write_text(text, encoding="utf-8")
    diff = "".join(difflib.unified_diff(
        path.read_text(encoding="utf-8").splitlines(keepends=True), text.splitlines(keepends=True),
        fromfile=str(path), tofile=str(obtained_path), n=0))
    names = ", ".join(c.metric for c in regressions)
    raise BaselineFailure(
        f"advtest baseline regression in {names} (alpha {alpha:g}) against {path}\n"
        f"{_table(changes, int(baseline['episodes']), len(result.records))}\n"
        f"  reproduce the run: {result.command}\n"
        f"  obtained values written to {obtained_path}; accept them with --advtest-regen\n"
        f"{diff}")


def unused_baselines(session: AdvtestSession) -> list[Path]:
    """Baseline files of this session's test folders that no test used.

    A file ``<test>-<name>.yaml`` is unused when test ``<test>`` ran and did not check it, or
    when no test of that name exists although every ``test_*.py`` module of the folder was
    collected and nothing was deselected.
    """
    unused = []
    for folder, collected in session.collected.items():
        baselines = folder / "baselines"
        if not baselines.is_dir():
            continue
        ran = session.ran.get(folder, set())
        modules = {p.resolve() for p in folder.glob("test_*.py")}
        complete = not session.deselected and modules <= {
            p.resolve() for p in session.modules.get(folder, set())}
        for path in sorted(baselines.glob("*.yaml")):
            if path.name.endswith(".obtained.yaml") or path in session.used_baselines:
                continue
            owners = [t for t in collected if path.name.startswith(f"{t}-")]
            if any(t in ran for t in owners) or (not owners and complete):
                unused.append(path)
    return unused
