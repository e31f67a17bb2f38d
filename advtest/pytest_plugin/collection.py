"""Scenario YAML files with an ``expect:`` section, collected as tests."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from advtest.fileio import read_regular_bytes
from advtest.harness.gates import GateFailure, expectation_label
from advtest.pytest_plugin.session import RUNNER_KEY, AdvtestSession

# advtest's engine modules (the runner, metrics, the scenario loader) are imported inside the
# functions that use them: this plugin is loaded into every pytest session of an environment
# where advtest is installed, and that load stays at pytest, PyYAML and the standard library.


def _scenario_shaped(path: Path) -> bool:
    """A YAML file whose top level is a mapping with ``expect`` and a scenario key."""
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
        session: AdvtestSession = self.config.stash[RUNNER_KEY]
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
