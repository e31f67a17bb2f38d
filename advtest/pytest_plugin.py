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
"""

from __future__ import annotations

import difflib
import math
import os
import re
import shlex
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

#: Built-in defaults of the options.
DEFAULT_VICTIM = "victim"
DEFAULT_EPISODES = 200
DEFAULT_SEED = 0
DEFAULT_WORKERS = 1

#: Significance level of the baseline regression tests (two-sided).
BASELINE_ALPHA = 0.05
# ``MEAN_TOLERANCES`` (how much worse a mean metric may get, in its unit, before a significant
# change fails) and ``HIGHER_IS_BETTER`` (metrics where a higher value is better) come from the
# registry (``Metric.tolerance``, ``Metric.direction``; docs/metrics.md). They are module
# attributes resolved on first use (``__getattr__`` below), so that loading this plugin in every
# pytest session does not import advtest (whose import sets BLAS thread variables).


def _mean_tolerances() -> dict[str, float]:
    from advtest.metric_registry import METRICS

    return {m.key: m.tolerance for m in METRICS if m.kind == "mean" and m.tolerance is not None}


def _higher_is_better() -> frozenset[str]:
    from advtest.metric_registry import METRICS

    return frozenset(m.key for m in METRICS if m.higher_is_better)


def __getattr__(name: str) -> Any:
    if name == "MEAN_TOLERANCES":
        return _mean_tolerances()
    if name == "HIGHER_IS_BETTER":
        return _higher_is_better()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
#: Failing episodes shown in a gate failure.
SHOWN_FAILURES = 5

_OPS = (">=", "<=", ">", "<")
_MARKER_KEYS = ("victim", "episodes", "seed")
_RUNNER_KEY = pytest.StashKey["AdvtestSession"]()


class GateFailure(AssertionError):
    """An expectation that the data show violated at the stated confidence."""


class BaselineFailure(AssertionError):
    """A run significantly worse than its stored baseline, or a baseline just created."""


# --------------------------------------------------------------------------- options, marker


def pytest_addoption(parser: pytest.Parser) -> None:
    """Register the ``--advtest-*`` options."""
    group = parser.getgroup("advtest", "advtest: statistical regression gates for parking policies")
    group.addoption("--advtest-victim", default=None, metavar="PATH",
                    help="victim policy: a .zip or .onnx path, package.module:factory, or a "
                         "kind (victim, scripted, random) "
                         f"(default: {DEFAULT_VICTIM}, the shipped policies/victim.zip)")
    group.addoption("--advtest-episodes", type=int, default=None, metavar="N",
                    help=f"episodes per advtest run (default: {DEFAULT_EPISODES})")
    group.addoption("--advtest-seed", type=int, default=None, metavar="S",
                    help=f"run seed (default: {DEFAULT_SEED})")
    group.addoption("--advtest-workers", type=int, default=None, metavar="W",
                    help=f"worker processes per run (default: {DEFAULT_WORKERS}); "
                         "results do not depend on it")
    group.addoption("--advtest-regen", action="store_true",
                    help="rewrite advtest baselines instead of comparing against them")


def pytest_configure(config: pytest.Config) -> None:
    """Register the ``advtest`` marker and the session's run cache."""
    config.addinivalue_line(
        "markers",
        "advtest(victim=None, episodes=None, seed=None): an advtest statistical gate; the "
        "keyword arguments are defaults for the advtest fixture's runs in this test")
    for name, minimum in (("advtest_episodes", 1), ("advtest_seed", 0), ("advtest_workers", 1)):
        value = config.getoption(name)
        if value is not None and value < minimum:
            raise pytest.UsageError(f"--{name.replace('_', '-')} must be >= {minimum}, "
                                    f"got {value}")
    config.stash[_RUNNER_KEY] = AdvtestSession(config)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Validate ``advtest`` marker arguments; mark fixture users with ``advtest``."""
    session: AdvtestSession = config.stash[_RUNNER_KEY]
    for item in items:
        if isinstance(item, pytest.Function):
            folder = item.path.parent
            session.collected.setdefault(folder, set()).add(_safe_name(item.name))
            session.modules.setdefault(folder, set()).add(item.path)
        for marker in item.iter_markers("advtest"):
            _marker_defaults(marker, item.nodeid)
        if "advtest" in getattr(item, "fixturenames", ()) and item.get_closest_marker(
                "advtest") is None:
            item.add_marker("advtest")


def pytest_deselected(items: Sequence[pytest.Item]) -> None:
    """Remember that a selection was made (unused-baseline reports would be noise then)."""
    if items:
        items[0].config.stash[_RUNNER_KEY].deselected = True


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """Remember which tests ran their body (for the unused-baseline report)."""
    if isinstance(item, pytest.Function):
        session: AdvtestSession = item.config.stash[_RUNNER_KEY]
        session.ran.setdefault(item.path.parent, set()).add(_safe_name(item.name))
    yield


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


def _marker_defaults(marker: pytest.Mark, where: str) -> dict[str, Any]:
    if marker.args:
        raise pytest.UsageError(f"{where}: @pytest.mark.advtest takes keyword arguments only "
                                f"({', '.join(_MARKER_KEYS)}), got {marker.args!r}")
    unknown = sorted(set(marker.kwargs) - set(_MARKER_KEYS))
    if unknown:
        raise pytest.UsageError(f"{where}: unknown @pytest.mark.advtest argument(s) "
                                f"{', '.join(unknown)}; known: {', '.join(_MARKER_KEYS)}")
    kwargs = dict(marker.kwargs)
    for key, minimum in (("episodes", 1), ("seed", 0)):
        value = kwargs.get(key)
        if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                  or value < minimum):
            raise pytest.UsageError(f"{where}: @pytest.mark.advtest({key}=...) must be an "
                                    f"integer >= {minimum}, got {value!r}")
    if kwargs.get("victim") is not None and not isinstance(kwargs["victim"], str | os.PathLike):
        raise pytest.UsageError(f"{where}: @pytest.mark.advtest(victim=...) must be a path or "
                                f"a kind, got {kwargs['victim']!r}")
    return kwargs


# --------------------------------------------------------------------------- verdicts, results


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
            bound = f"upper bound {_fmt(self.upper)}"
        else:
            bound = f"lower bound {_fmt(self.lower)}"
        return (f"estimate {_fmt(self.estimate)} over {self.episodes} episodes; one-sided "
                f"{pct} {self.method} interval [{_fmt(self.lower)}, {_fmt(self.upper)}], "
                f"{bound}")


def expectation_label(metric: str, op: str, value: float, confidence: float = 0.95) -> str:
    """The readable id of an expectation, e.g. ``success_rate>=0.9``."""
    label = f"{metric}{op}{value:g}"
    return label if math.isclose(confidence, 0.95) else f"{label}@{confidence:g}"


def _fmt(x: float) -> str:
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
        return (f"advtest run {shlex.quote(s.scenario)} --victim {shlex.quote(s.victim)} "
                f"--adversary {shlex.quote(s.adversary)} --episodes {s.episodes} "
                f"--seed {s.seed}")

    def evaluate(self, metric: str, op: str, value: float,
                 confidence: float = 0.95) -> Verdict:
        """Test one expectation without raising; see the module docstring for the semantics.

        Raises:
            ValueError: Unknown metric or operator, or a confidence outside [0.5, 1).
        """
        from advtest.metric_registry import metric as registry_metric
        from advtest.metrics import mean_interval, wilson_interval

        m = registry_metric(metric)  # ValueError naming the key to use
        if op not in _OPS:
            raise ValueError(f"unknown operator {op!r}; use one of {', '.join(_OPS)}")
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
        from advtest.harness.records import replay_command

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


# --------------------------------------------------------------------------- session runner


@dataclass(frozen=True)
class _Defaults:
    victim: str
    episodes: int
    seed: int
    workers: int


class AdvtestSession:
    """Session-wide state: option defaults, the run cache, baseline bookkeeping."""

    def __init__(self, config: pytest.Config) -> None:
        self.config = config
        self.cache: dict[tuple[Any, ...], Result] = {}
        self.used_baselines: set[Path] = set()
        self.deselected = False
        #: Per test folder: sanitized names of collected tests, of tests that ran, modules.
        self.collected: dict[Path, set[str]] = {}
        self.ran: dict[Path, set[str]] = {}
        self.modules: dict[Path, set[Path]] = {}

    @property
    def defaults(self) -> _Defaults:
        """Option values with the built-in defaults applied."""
        opt = self.config.getoption
        victim = opt("advtest_victim") or DEFAULT_VICTIM
        return _Defaults(
            victim=self._resolve_victim(victim),
            episodes=opt("advtest_episodes") or DEFAULT_EPISODES,
            seed=DEFAULT_SEED if opt("advtest_seed") is None else opt("advtest_seed"),
            workers=opt("advtest_workers") or DEFAULT_WORKERS,
        )

    def _base(self) -> Path:
        return Path(self.config.invocation_params.dir)

    def _display_path(self, path: Path) -> str:
        """A path relative to the invocation folder when it lies inside it (and cwd is it)."""
        path = path.resolve()
        base = self._base().resolve()
        if Path.cwd().resolve() == base and path.is_relative_to(base):
            return str(path.relative_to(base))
        return str(path)

    def _resolve_victim(self, victim: str | os.PathLike[str]) -> str:
        text = os.fspath(victim)
        if text.endswith((".zip", ".onnx")):
            path = Path(text)
            if not path.is_absolute():
                path = self._base() / path
            return self._display_path(path)
        return text

    def _resolve_scenario(self, scenario: str | os.PathLike[str]) -> Path:
        from advtest.paths import resolve_scenario

        path = Path(os.fspath(scenario))
        if not path.is_absolute() and (self._base() / path).exists():
            return self._base() / path
        return resolve_scenario(os.fspath(scenario))

    def _tmp_dir(self, name: str) -> Path:
        factory = getattr(self.config, "_tmp_path_factory", None)
        safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", name)[:60]
        if factory is not None:
            return Path(factory.mktemp(f"advtest-{safe}", numbered=True))
        import tempfile

        return Path(tempfile.mkdtemp(prefix=f"advtest-{safe}-"))

    def run(self, scenario: str | os.PathLike[str], *, adversary: str = "none",
            victim: str | os.PathLike[str] | None = None, episodes: int | None = None,
            seed: int | None = None, workers: int | None = None) -> Result:
        """Play (or fetch from the session cache) one run; see ``AdvtestFixture.run``."""
        import hashlib

        from advtest.harness.runner import RunSpec, execute, write_results
        from advtest.harness.study import condition_entry
        from advtest.metrics import summarize

        d = self.defaults
        victim_label = d.victim if victim is None else self._resolve_victim(victim)
        n = d.episodes if episodes is None else int(episodes)
        run_seed = d.seed if seed is None else int(seed)
        if n < 1:
            raise ValueError(f"episodes must be >= 1, got {n}")
        if run_seed < 0:
            raise ValueError(f"seed must be >= 0, got {run_seed}")
        path = self._resolve_scenario(scenario)
        if not path.is_file():
            from advtest.scenario.errors import ScenarioError

            raise ScenarioError.single("no such scenario file", file=str(path))
        from advtest.attack import attack, parse_trained

        reward = parse_trained(str(adversary))
        if reward is not None:
            # An adversary trained against this victim in this scenario: trained on the first
            # request (cached under ADVTEST_CACHE / ~/.cache/advtest), reused afterwards.
            adversary_label = str(attack(str(path), victim_label, reward, progress=False,
                                         log=lambda *_: None).path)
        else:
            adversary_label = self._resolve_victim(adversary)
        spec = RunSpec(self._display_path(path), victim_label, adversary_label, n, run_seed)
        key = (path.resolve(), hashlib.sha256(path.read_bytes()).hexdigest(),
               victim_label, _file_sha(victim_label), adversary_label,
               _file_sha(adversary_label), n, run_seed)
        cached = self.cache.get(key)
        if cached is not None:
            return cached
        out = self._tmp_dir(f"{path.stem}-{Path(adversary_label).stem}")
        outcome = execute(spec, out, workers=workers or d.workers, progress=False)
        condition = condition_entry(outcome)
        from advtest.harness.study import provenance

        write_results(out, {adversary_label: condition},
                      provenance("pytest (advtest plugin): " + _command(spec)))
        result = Result(spec, outcome.records, summarize(outcome.records), out, condition)
        self.cache[key] = result
        return result


def _command(spec: Any) -> str:
    return (f"advtest run {shlex.quote(spec.scenario)} --victim {shlex.quote(spec.victim)} "
            f"--adversary {shlex.quote(spec.adversary)} --episodes {spec.episodes} "
            f"--seed {spec.seed}")


def _file_sha(label: str) -> str | None:
    if label.endswith((".zip", ".onnx")) and Path(label).is_file():
        from advtest.agents.policies import sha256_of

        return sha256_of(Path(label))
    return None


# --------------------------------------------------------------------------- fixture


class AdvtestFixture:
    """What the ``advtest`` fixture returns: runs, expectations and baselines for one test."""

    def __init__(self, session: AdvtestSession, request: pytest.FixtureRequest) -> None:
        self._session = session
        self._request = request
        marker = request.node.get_closest_marker("advtest")
        self._marker = _marker_defaults(marker, request.node.nodeid) if marker else {}

    @property
    def regen(self) -> bool:
        """Whether ``--advtest-regen`` was given."""
        return bool(self._session.config.getoption("advtest_regen"))

    def run(self, scenario: str | os.PathLike[str], *, adversary: str = "none",
            victim: str | os.PathLike[str] | None = None, episodes: int | None = None,
            seed: int | None = None) -> Result:
        """Play ``episodes`` episodes of ``scenario`` and summarise them.

        Args:
            scenario: A scenario file (relative to the pytest invocation folder or absolute) or
                the stem of a shipped one (``nominal``, ``adjacent_exit``, ``two_rows``).
            adversary: ``none``, ``random``, ``zero-sum``, ``safe`` or an adversary ``.zip``.
            victim: Victim ``.zip`` or kind; default the marker's, else ``--advtest-victim``.
            episodes: Episode count; default the marker's, else ``--advtest-episodes`` (200).
            seed: Run seed; default the marker's, else ``--advtest-seed`` (0).

        Returns:
            The cached result of this exact run if the session already played it.
        """
        m = self._marker
        return self._session.run(
            scenario, adversary=adversary,
            victim=victim if victim is not None else m.get("victim"),
            episodes=episodes if episodes is not None else m.get("episodes"),
            seed=seed if seed is not None else m.get("seed"))

    def check_baseline(self, result: Result, name: str, *, alpha: float = BASELINE_ALPHA,
                       tolerances: Mapping[str, float] | None = None) -> None:
        """Compare ``result`` with ``baselines/<test>-<name>.yaml`` beside the test file."""
        __tracebackhide__ = True
        check_baseline(result, name, self._request, alpha=alpha, tolerances=tolerances)


@pytest.fixture
def advtest(request: pytest.FixtureRequest) -> AdvtestFixture:
    """Run scenarios against the victim, gate on expectations, compare with baselines."""
    return AdvtestFixture(request.config.stash[_RUNNER_KEY], request)


# --------------------------------------------------------------------------- baselines


def baseline_path(request: pytest.FixtureRequest, name: str) -> Path:
    """``<test dir>/baselines/<test name>-<name>.yaml`` for the requesting test."""
    test = _safe_name(request.node.name)
    safe = _safe_name(name)
    if not safe:
        raise ValueError(f"baseline name {name!r} has no usable characters")
    return Path(request.node.path).parent / "baselines" / f"{test}-{safe}.yaml"


def baseline_data(result: Result) -> dict[str, Any]:
    """The readable baseline of a result: run identity, metrics with their 95% intervals."""
    from advtest.metric_registry import COMPARED_METRICS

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

    tol = {**_mean_tolerances(), **(tolerances or {})}
    higher_is_better = _higher_is_better()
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
        worse = c.delta < 0 if c.metric in higher_is_better else c.delta > 0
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
    session: AdvtestSession = request.config.stash[_RUNNER_KEY]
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


# --------------------------------------------------------------------------- YAML collection


def _scenario_shaped(path: Path) -> bool:
    """A YAML file whose top level is a mapping with ``expect`` and a scenario key."""
    from advtest.fileio import read_regular_bytes
    from advtest.scenario.loader import MAX_BYTES

    try:
        # Regular files only, never blocking (a FIFO named *.yaml would hang the collection);
        # the head only: a larger file with a scenario's keys is collected and refused.
        raw = read_regular_bytes(path, MAX_BYTES)
    except OSError:
        return False
    text = raw.decode("utf-8", errors="replace")
    # Top-level keys by their lines, not by parsing: the file is not trusted yet (a 100k-deep
    # or 500k-item YAML aborted the whole collection, or took seconds, in yaml.safe_load);
    # the scenario loader, bounded, gives any problem as this file's collection error.
    return bool(re.search(r"^expect\s*:", text, re.MULTILINE)
                and re.search(r"^(target|lot)\s*:", text, re.MULTILINE))


def pytest_collect_file(file_path: Path, parent: pytest.Collector) -> pytest.Collector | None:
    """Collect scenario YAML files with an ``expect`` section; ignore every other file."""
    if file_path.suffix not in (".yaml", ".yml") or file_path.name.endswith(".obtained.yaml"):
        return None
    if not _scenario_shaped(file_path):
        return None
    return ScenarioFile.from_parent(parent, path=file_path)


class ScenarioFile(pytest.File):
    """A scenario file: one collector per adversary kind of its ``expect`` section."""

    def collect(self) -> Iterator[pytest.Item | pytest.Collector]:
        """Load and validate the scenario; a located error becomes the collection error."""
        from advtest.scenario.errors import ScenarioError
        from advtest.scenario.loader import load_scenario

        try:
            spec = load_scenario(self.path)
        except ScenarioError as exc:
            raise self.CollectError(f"invalid scenario with an expect section:\n{exc}") from None
        except Exception as exc:  # noqa: BLE001 - any loader failure is this file's error
            detail = " ".join(str(exc).split())[:200]
            raise self.CollectError(f"invalid scenario with an expect section:\n{self.path}: "
                                    f"cannot load ({type(exc).__name__}: {detail})") from None
        for kind, expectations in (spec.expect or {}).items():
            yield AdversaryGroup.from_parent(self, name=kind, kind=kind,
                                             expectations=tuple(expectations))


class AdversaryGroup(pytest.Collector):
    """The expectations of one adversary kind: they share one run per session."""

    def __init__(self, *, kind: str, expectations: tuple[Any, ...], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.kind = kind
        self.expectations = expectations

    def collect(self) -> Iterator[pytest.Item]:
        """One item per expectation."""
        seen: set[str] = set()
        for e in self.expectations:
            label = expectation_label(e.metric, e.op, e.value, e.confidence)
            if label in seen:
                continue
            seen.add(label)
            item = ExpectationItem.from_parent(self, name=label, kind=self.kind, expectation=e)
            item.add_marker("advtest")
            yield item


class ExpectationItem(pytest.Item):
    """One ``expect`` entry: play (or reuse) the run, then test the expectation."""

    def __init__(self, *, kind: str, expectation: Any, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.kind = kind
        self.expectation = expectation

    def runtest(self) -> None:
        """Run the scenario with the session's victim, episodes and seed; gate on the data."""
        session: AdvtestSession = self.config.stash[_RUNNER_KEY]
        adversary = self.kind
        if adversary.endswith((".zip", ".onnx")) and not Path(adversary).is_absolute():
            adversary = str(self.path.parent / adversary)  # relative to the scenario file
        result = session.run(self.path, adversary=adversary)
        e = self.expectation
        result.expect(e.metric, e.op, e.value, e.confidence)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException],
                     style: Any = None) -> str | Any:
        """Gate failures and user-facing errors as their message, without a traceback."""
        from advtest.agents.policies import PolicyError
        from advtest.harness.runner import RunError
        from advtest.scenario.errors import ScenarioError

        if isinstance(excinfo.value, GateFailure | PolicyError | RunError | ScenarioError):
            return str(excinfo.value)
        return super().repr_failure(excinfo)

    def reportinfo(self) -> tuple[Path, int | None, str]:
        """Where the item comes from.

        The domain (the failure headline) must not be a suffix of the node id: pytest would
        turn its dots into ``::`` in verbose lines.
        """
        return self.path, None, f"{self.path.name} [{self.kind}] {self.name}"


# --------------------------------------------------------------------------- summary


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


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """List baseline files that no test of this session used."""
    session: AdvtestSession | None = config.stash.get(_RUNNER_KEY, None)
    if session is None:
        return
    unused = unused_baselines(session)
    if not unused:
        return
    terminalreporter.section("advtest: unused baselines")
    terminalreporter.write_line(f"{len(unused)} baseline file(s) that no test used "
                                "(delete them or restore their tests):")
    for p in unused:
        terminalreporter.write_line(f"  {p}")
