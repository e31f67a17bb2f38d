"""Session-wide state of the plugin: option defaults, the run cache, baseline bookkeeping."""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from advtest.harness.gates import Result
from advtest.harness.records import run_command_line
from advtest.paths import DEFAULT_VICTIM

# advtest's engine modules (the runner, metrics, the scenario loader) are imported inside the
# functions that use them: this plugin is loaded into every pytest session of an environment
# where advtest is installed, and that load stays at pytest, PyYAML and the standard library.

#: Built-in defaults of the options.
DEFAULT_EPISODES = 200
DEFAULT_SEED = 0
DEFAULT_WORKERS = 1

#: Where the session's ``AdvtestSession`` is kept (``config.stash``).
RUNNER_KEY = pytest.StashKey["AdvtestSession"]()


def safe_name(name: str) -> str:
    """A test or baseline name as a file-name part."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("_")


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
        return Path(tempfile.mkdtemp(prefix=f"advtest-{safe}-"))

    def run(self, scenario: str | os.PathLike[str], *, adversary: str = "none",
            victim: str | os.PathLike[str] | None = None, episodes: int | None = None,
            seed: int | None = None, workers: int | None = None) -> Result:
        """Play (or fetch from the session cache) one run; see ``AdvtestFixture.run``."""
        from advtest.attack import attack, parse_trained
        from advtest.harness.runner import RunSpec, execute, write_results
        from advtest.harness.study import condition_entry, provenance
        from advtest.metrics import summarize
        from advtest.scenario.errors import ScenarioError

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
            raise ScenarioError.single("no such scenario file", file=str(path))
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
        write_results(out, {adversary_label: condition},
                      provenance("pytest (advtest plugin): " + run_command_line(
                          spec.scenario, victim=spec.victim, adversary=spec.adversary,
                          seed=spec.seed, episodes=spec.episodes)))
        result = Result(spec, outcome.records, summarize(outcome.records), out, condition)
        self.cache[key] = result
        return result


def _file_sha(label: str) -> str | None:
    if label.endswith((".zip", ".onnx")) and Path(label).is_file():
        from advtest.agents.policies import sha256_of

        return sha256_of(Path(label))
    return None
