"""pytest plugin (``pytest11`` entry point ``advtest``): statistical gates for parking policies.

What it adds:

- options, group ``advtest``: ``--advtest-victim`` (default: the shipped victim),
  ``--advtest-episodes`` (default 200), ``--advtest-seed`` (default 0), ``--advtest-workers``
  (default 1), ``--advtest-regen`` (rewrite baselines);
- the marker ``advtest(victim=, episodes=, seed=)``: per-test defaults for the fixture's runs
  (and ``-m advtest`` selects every test that uses the fixture or comes from a scenario file);
- the fixture ``advtest``: ``advtest.run(scenario, adversary=..., victim=..., episodes=...,
  seed=...) -> Result``, ``result.expect(metric, op, value, confidence=0.95)`` and
  ``advtest.check_baseline(result, name)``;
- scenario YAML files with an ``expect:`` section are collected as tests, one item per
  (adversary kind, expectation), e.g. ``adjacent_exit.yaml::random::success_rate>=0.9``.

Gate semantics. A gate fails only when the data show, at the stated confidence, that the
expectation is violated; too few episodes to tell is a pass, never a flaky failure:

- ``metric >= v`` fails when the upper bound of the one-sided interval at ``confidence`` is
  below ``v`` (``>``: at or below); ``metric <= v`` fails when the lower bound is above ``v``
  (``<``: at or above);
- rate metrics use the one-sided Wilson score interval, mean metrics the one-sided Student t
  interval (the two-sided interval at level ``2 * confidence - 1``, one bound of it), a maximum
  its observed value; which metric is which is ``advtest.metric_registry`` (docs/metrics.md).
  A metric over a subset of the episodes (``alignment_error_success_deg``: the successes) is
  tested on that subset; with no episode in it the gate passes (nothing to show);
- a failure names the estimate, the interval, the episode count, the ``advtest run`` command
  that reproduces the whole run, and the replay commands of the first failing episodes.

Explicit ``run()`` arguments win over the test's ``advtest`` marker, which wins over the
command-line options, which win over the defaults. Runs are deterministic (episode ``i`` of seed
``s`` draws its layout from ``episode_seed(s, i)``; fixed chunks of 16 in lockstep), so the same
seed gives the same verdict whatever ``--advtest-workers``. Each distinct run (scenario file
content, victim, adversary, episodes, seed) is played once per session and cached; records go to
a folder under pytest's ``--basetemp``.

Baselines (``advtest.check_baseline(result, name)``) are YAML files in ``baselines/`` beside
the test file, named ``<test name>-<name>.yaml``. A missing baseline is written and the test
fails (commit the file, rerun); ``--advtest-regen`` rewrites them. A later run fails when a
metric is significantly worse than the baseline: rates by the two-sided two-proportion z test
at ``alpha`` (default 0.05), means by Welch's t test at ``alpha`` *and* by more than the
metric's tolerance (``MEAN_TOLERANCES``). On failure the obtained values are written to
``<name>.obtained.yaml`` beside the baseline and the message shows a table and a diff. Baseline
files in the visited ``baselines/`` folders that no test used are listed at the end of the
session.

The package: ``hooks`` (options, the marker, the fixture, the summary), ``session`` (defaults,
the run cache), ``baselines``, ``collection`` (scenario files as tests); the gates themselves
are ``advtest.harness.gates``, shared with the report. pytest registers this module (the
``pytest11`` entry point), so the hooks and the fixture are re-exported here.
"""

from __future__ import annotations

from typing import Any

from advtest.harness.gates import SHOWN_FAILURES, GateFailure, Result, Verdict, expectation_label
from advtest.pytest_plugin.baselines import (
    BASELINE_ALPHA,
    BaselineChange,
    BaselineFailure,
    baseline_data,
    baseline_path,
    check_baseline,
    compare_baseline,
    unused_baselines,
)
from advtest.pytest_plugin.collection import (
    AdversaryGroup,
    ExpectationItem,
    ScenarioFile,
    pytest_collect_file,
)
from advtest.pytest_plugin.hooks import (
    AdvtestFixture,
    advtest,
    pytest_addoption,
    pytest_collection_modifyitems,
    pytest_configure,
    pytest_deselected,
    pytest_runtest_call,
    pytest_terminal_summary,
)
from advtest.pytest_plugin.session import (
    DEFAULT_EPISODES,
    DEFAULT_SEED,
    DEFAULT_VICTIM,
    DEFAULT_WORKERS,
    AdvtestSession,
)

__all__ = [
    "BASELINE_ALPHA", "DEFAULT_EPISODES", "DEFAULT_SEED", "DEFAULT_VICTIM", "DEFAULT_WORKERS",
    "HIGHER_IS_BETTER", "MEAN_TOLERANCES", "SHOWN_FAILURES", "AdversaryGroup", "AdvtestFixture",
    "AdvtestSession", "BaselineChange", "BaselineFailure", "ExpectationItem", "GateFailure",
    "Result", "ScenarioFile", "Verdict", "advtest", "baseline_data", "baseline_path",
    "check_baseline", "compare_baseline", "expectation_label", "pytest_addoption",
    "pytest_collect_file", "pytest_collection_modifyitems", "pytest_configure",
    "pytest_deselected", "pytest_runtest_call", "pytest_terminal_summary", "unused_baselines",
]


def __getattr__(name: str) -> Any:
    # MEAN_TOLERANCES (how much worse a mean metric may get, in its unit, before a significant
    # change fails) and HIGHER_IS_BETTER come from the registry (``Metric.tolerance``,
    # ``Metric.direction``; docs/metrics.md), computed on use.
    from advtest.pytest_plugin import baselines

    if name == "MEAN_TOLERANCES":
        return baselines.mean_tolerances()
    if name == "HIGHER_IS_BETTER":
        return baselines.higher_is_better()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
