"""pytest plugin (registered as ``advtest`` under ``pytest11``): options, fixture, YAML tests."""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    """Register the ``--advtest-*`` options."""
    group = parser.getgroup("advtest", "advtest: statistical regression gates for parking policies")
    group.addoption("--advtest-victim", default=None,
                    help="victim policy zip or kind for advtest tests (default: shipped victim)")
    group.addoption("--advtest-episodes", type=int, default=None,
                    help="episodes per advtest run (default: 200)")
    group.addoption("--advtest-seed", type=int, default=None, help="run seed (default: 0)")
    group.addoption("--advtest-workers", type=int, default=None,
                    help="worker processes (default: 1)")
    group.addoption("--advtest-regen", action="store_true",
                    help="rewrite advtest baselines instead of comparing against them")
