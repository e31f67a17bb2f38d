"""How an env gets its layouts: a scenario (file or spec), or any seeded layout factory."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from advtest.scenario.layout import Layout
from advtest.scenario.loader import load_scenario
from advtest.scenario.sampling import sample_layout
from advtest.scenario.spec import ScenarioSpec

LayoutFactory = Callable[[int], Layout]
ScenarioLike = str | Path | ScenarioSpec | LayoutFactory


def layout_factory(scenario: ScenarioLike) -> tuple[LayoutFactory, str]:
    """A ``seed -> Layout`` function and a label for a scenario path, spec or factory."""
    if isinstance(scenario, (str, Path)):
        from advtest.paths import resolve_scenario

        scenario = load_scenario(resolve_scenario(scenario))
    if isinstance(scenario, ScenarioSpec):
        spec = scenario
        return (lambda seed: sample_layout(spec, seed)), spec.name
    if callable(scenario):
        return scenario, getattr(scenario, "__name__", "custom")
    raise TypeError(f"expected a scenario path, ScenarioSpec or layout factory, got {scenario!r}")
