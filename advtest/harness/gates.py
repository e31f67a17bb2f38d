"""Statistical gates: an expectation (``metric op value`` at a confidence) against a run.

The verdicts of the pytest plugin's ``advtest`` fixture and scenario ``expect:`` items, and of
the report's gate table (``advtest.report.analysis``): one definition of a gate's verdict, the
semantics in ``advtest.pytest_plugin``'s docstring (docs/pytest_plugin.md).

The pytest plugin is loaded into every pytest session of an environment where advtest is
installed, and re-exports these classes: ``advtest.metrics`` (scipy) is imported on the first
evaluation, not with this module.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from advtest.harness.records import replay_command, run_command_line
from advtest.metric_registry import metric as registry_metric

#: Failing episodes shown in a gate failure.
SHOWN_FAILURES = 5
#: The comparison operators of an expectation.
OPS = (">=", "<=", ">", "<")


class GateFailure(AssertionError):
    """An expectation that the data show violated at the stated confidence."""


@dataclass(frozen=True)
class Verdict:
    """The outcome of one expectation against one run.

    Attributes:
        metric: Metric key (``results.json``).
        op: ``>=``, ``<=``, ``>`` or ``<``.
        value: The threshold, in the metric's unit.
        confidence: One-sided confidence level of the test.
        estimate: The metric's point estimate.
        lower: Lower end of the one-sided interval (``-inf``/0 when the bound is the upper one).
        upper: Upper end of the one-sided interval (``inf``/1 when the bound is the lower one).
        method: ``Wilson`` (rates), ``Student t`` (means) or ``observed`` (a maximum).
        episodes: Episodes the metric is taken over (all, or a subset: see the registry).
        violated: Whether the data show the expectation violated at ``confidence``.
        failing_episodes: Indices of episodes whose own value breaks the expectation.
    """

    metric: str
    op: str
    value: float
    confidence: float
    estimate: float
    lower: float
    upper: float
    method: str
    episodes: int
    violated: bool
    failing_episodes: tuple[int, ...] = ()

    @property
    def label(self) -> str:
        """``metric>=value`` (with ``@confidence`` when it is not 0.95)."""
        return expectation_label(self.metric, self.op, self.value, self.confidence)

    def describe(self) -> str:
        """One line: estimate, one-sided interval, episode count."""
        pct = f"{self.confidence:.0%}" if self.confidence * 100 == round(self.confidence * 100) \
            else f"{self.confidence:g}"
        if self.op in (">=", ">"):
            bound = f"upper bound {format_value(self.upper)}"
        else:
            bound = f"lower bound {format_value(self.lower)}"
        lo, hi = format_value(self.lower), format_value(self.upper)
        return (f"estimate {format_value(self.estimate)} over {self.episodes} episodes; "
                f"one-sided {pct} {self.method} interval [{lo}, {hi}], {bound}")


def expectation_label(metric: str, op: str, value: float, confidence: float = 0.95) -> str:
    """The readable id of an expectation, e.g. ``success_rate>=0.9``."""
    label = f"{metric}{op}{value:g}"
    return label if math.isclose(confidence, 0.95) else f"{label}@{confidence:g}"


def format_value(x: float) -> str:
    """A metric value or bound as shown in messages (3 decimals; 1 from 100 on)."""
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.1f}" if abs(x) >= 100 else f"{x:.3f}"


@dataclass
class Result:
    """A finished run of the ``advtest`` fixture.

    Attributes:
        spec: The ``RunSpec`` that produced the records.
        records: The episode records, in index order.
        metrics: ``summarize(records)``: the ``metrics`` dict of ``results.json``.
        out: Folder holding ``episodes.jsonl`` and ``results.json``.
        condition: The ``results.json`` condition entry of the run.
    """

    spec: Any
    records: list[Any]
    metrics: dict[str, Any]
    out: Path
    condition: dict[str, Any] = field(default_factory=dict)

    @property
    def command(self) -> str:
        """The ``advtest run`` command that reproduces this whole run."""
        s = self.spec
        return run_command_line(s.scenario, victim=s.victim, adversary=s.adversary,
                                seed=s.seed, episodes=s.episodes)

    def evaluate(self, metric: str, op: str, value: float,
                 confidence: float = 0.95) -> Verdict:
        """Test one expectation without raising; see ``advtest.pytest_plugin`` for the semantics.

        Raises:
            ValueError: Unknown metric or operator, or a confidence outside [0.5, 1).
        """
        from advtest.metrics import mean_interval, wilson_interval  # scipy: see the top

        m = registry_metric(metric)  # ValueError naming the key to use
        if op not in OPS:
            raise ValueError(f"unknown operator {op!r}; use one of {', '.join(OPS)}")
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
                value):
            raise ValueError(f"threshold must be a finite number, got {value!r}")
        if not 0.5 <= confidence < 1.0:
            raise ValueError(f"confidence must be in [0.5, 1), got {confidence!r}")
        # The episodes the metric is taken over (all, or a subset such as the successes).
        pairs = [(r, m.value(r)) for r in self.records]
        counted = [(r, float(v)) for r, v in pairs if v is not None]
        values = [v for _, v in counted]
        n = len(values)
        method = {"rate": "Wilson", "mean": "Student t", "max": "observed"}[m.kind]
        if n == 0:  # no episode counts (e.g. no success for a metric over successes): no data
            return Verdict(metric, op, float(value), float(confidence), math.nan, -math.inf,
                           math.inf, method, 0, False, ())
        estimate = max(values) if m.kind == "max" else math.fsum(values) / n
        level = 2.0 * confidence - 1.0  # two-sided level whose one bound is the one-sided one
        if m.kind == "rate":
            lo, hi = (estimate, estimate) if level <= 0 else wilson_interval(
                round(sum(values)), n, level)
            floor, ceiling = 0.0, 1.0
        elif m.kind == "mean":
            lo, hi = (estimate, estimate) if level <= 0 else mean_interval(values, level)
            floor, ceiling = -math.inf, math.inf
        else:  # a maximum has no interval: the observed value is the bound
            lo = hi = estimate
            floor, ceiling = -math.inf, math.inf
        if op in (">=", ">"):
            lower, upper = floor, hi
            violated = hi < value if op == ">=" else hi <= value
        else:
            lower, upper = lo, ceiling
            violated = lo > value if op == "<=" else lo >= value
        failing = tuple(r.episode for r, v in counted if not _holds(v, op, value))
        return Verdict(metric, op, float(value), float(confidence), float(estimate),
                       float(lower), float(upper), method, n, bool(violated), failing)

    def expect(self, metric: str, op: str, value: float, confidence: float = 0.95) -> Verdict:
        """Fail the test if the data show ``metric op value`` violated at ``confidence``.

        Returns:
            The verdict (when the expectation is not shown violated).

        Raises:
            GateFailure: The expectation is violated at the stated confidence.
        """
        __tracebackhide__ = True
        verdict = self.evaluate(metric, op, value, confidence)
        if verdict.violated:
            raise GateFailure(self.failure_message(verdict))
        return verdict

    def failure_message(self, verdict: Verdict) -> str:
        """The gate failure text: verdict, run command, first failing episodes."""
        s = self.spec
        lines = [
            f"advtest gate {verdict.label} violated at {verdict.confidence:g} confidence",
            f"  {verdict.describe()}",
            f"  scenario {s.scenario}, victim {s.victim}, adversary {s.adversary}, "
            f"seed {s.seed}",
            f"  reproduce the run: {self.command}",
        ]
        by_index = {r.episode: r for r in self.records}
        shown = verdict.failing_episodes[:SHOWN_FAILURES]
        if shown:
            lines.append(f"  first failing episodes ({len(verdict.failing_episodes)} of "
                         f"{verdict.episodes} break the expectation on their own):")
            for index in shown:
                record = by_index[index]
                lines.append(f"    episode {index} ({record.termination}): "
                             f"{replay_command(record)}")
        lines.append(f"  records: {self.out / 'episodes.jsonl'}")
        return "\n".join(lines)


def _holds(x: float, op: str, value: float) -> bool:
    return {">=": x >= value, "<=": x <= value, ">": x > value, "<": x < value}[op]
