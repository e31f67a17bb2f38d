"""The plugin's pytest hooks, the ``advtest`` marker and the ``advtest`` fixture."""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from typing import Any

import pytest

from advtest.harness.gates import Result
from advtest.pytest_plugin.baselines import BASELINE_ALPHA, check_baseline, unused_baselines
from advtest.pytest_plugin.session import (
    DEFAULT_EPISODES,
    DEFAULT_SEED,
    DEFAULT_VICTIM,
    DEFAULT_WORKERS,
    RUNNER_KEY,
    AdvtestSession,
    safe_name,
)

_MARKER_KEYS = ("victim", "episodes", "seed")


def pytest_addoption(parser: pytest.Parser) -> None:
    """Register the ``--advtest-*`` options."""
    group = parser.getgroup("advtest", "advtest: statistical regression gates for parking policies")
    group.addoption("--advtest-victim", default=None, metavar="PATH",
                    help="victim policy: a .zip or .onnx path, package.module:factory, or a "
                         "kind (victim_rl, victim, victim_family, hardened, scripted, random) "
                         f"(default: {DEFAULT_VICTIM}, a shipped kind)")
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
    config.stash[RUNNER_KEY] = AdvtestSession(config)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Validate ``advtest`` marker arguments; mark fixture users with ``advtest``."""
    session: AdvtestSession = config.stash[RUNNER_KEY]
    for item in items:
        if isinstance(item, pytest.Function):
            folder = item.path.parent
            session.collected.setdefault(folder, set()).add(safe_name(item.name))
            session.modules.setdefault(folder, set()).add(item.path)
        for marker in item.iter_markers("advtest"):
            marker_defaults(marker, item.nodeid)
        if "advtest" in getattr(item, "fixturenames", ()) and item.get_closest_marker(
                "advtest") is None:
            item.add_marker("advtest")


def pytest_deselected(items: Sequence[pytest.Item]) -> None:
    """Remember that a selection was made (unused-baseline reports would be noise then)."""
    if items:
        items[0].config.stash[RUNNER_KEY].deselected = True


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item: pytest.Item) -> Iterator[None]:
    """Remember which tests ran their body (for the unused-baseline report)."""
    if isinstance(item, pytest.Function):
        session: AdvtestSession = item.config.stash[RUNNER_KEY]
        session.ran.setdefault(item.path.parent, set()).add(safe_name(item.name))
    yield


def marker_defaults(marker: pytest.Mark, where: str) -> dict[str, Any]:
    """The checked keyword arguments of an ``advtest`` marker at ``where``."""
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


class AdvtestFixture:
    """What the ``advtest`` fixture returns: runs, expectations and baselines for one test."""

    def __init__(self, session: AdvtestSession, request: pytest.FixtureRequest) -> None:
        self._session = session
        self._request = request
        marker = request.node.get_closest_marker("advtest")
        self._marker = marker_defaults(marker, request.node.nodeid) if marker else {}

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
    return AdvtestFixture(request.config.stash[RUNNER_KEY], request)


def pytest_terminal_summary(terminalreporter: Any, exitstatus: int, config: pytest.Config) -> None:
    """List baseline files that no test of this session used."""
    session: AdvtestSession | None = config.stash.get(RUNNER_KEY, None)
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
