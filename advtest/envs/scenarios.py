"""How an env gets its layouts: a scenario (file or spec), or any seeded layout factory."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from advtest.paths import resolve_scenario, scenario_files
from advtest.scenario.layout import Layout
from advtest.scenario.loader import load_scenario
from advtest.scenario.sampling import sample_layout
from advtest.scenario.spec import ScenarioSpec

LayoutFactory = Callable[[int], Layout]
ScenarioLike = str | Path | ScenarioSpec | LayoutFactory


def layout_factory(scenario: ScenarioLike) -> tuple[LayoutFactory, str]:
    """A ``seed -> Layout`` function and a label for a scenario path, spec or factory.

    A folder is the mixture of its ``*.yaml`` scenarios (``ScenarioMixture``): training over a
    family is ``--scenario scenarios/attack_family``.
    """
    if isinstance(scenario, (str, Path)) and Path(scenario).is_dir():
        mixture = ScenarioMixture(scenario_files(scenario))
        return mixture, mixture.__name__
    if isinstance(scenario, (str, Path)):
        scenario = load_scenario(resolve_scenario(scenario))
    if isinstance(scenario, ScenarioSpec):
        spec = scenario
        return (lambda seed: sample_layout(spec, seed)), spec.name
    if callable(scenario):
        return scenario, getattr(scenario, "__name__", "custom")
    raise TypeError(f"expected a scenario path, ScenarioSpec or layout factory, got {scenario!r}")


class ScenarioEnvMixin:
    """Scenario handling shared by the advtest envs: switchable between episodes, never the spaces.

    The env calls ``set_scenario`` in its constructor and ``_draw_layout`` after
    ``super().reset(seed=seed)``, so every layout comes from the env's own RNG.
    """

    _factory: LayoutFactory
    scenario_name: str
    np_random: Any

    def set_scenario(self, scenario: ScenarioLike) -> None:
        """Switch the scenario for the following episodes (used by curricula)."""
        self._factory, self.scenario_name = layout_factory(scenario)

    #: ``None`` or ``rgb_array`` (``advtest.envs.render``), given to the env's constructor.
    render_mode: str | None = None

    def render(self) -> np.ndarray | None:
        """The match from above as an ``(H, W, 3)`` uint8 frame (``rgb_array``), else None."""
        if self.render_mode is None:
            return None
        match = getattr(self, "match", None)
        if match is None:
            raise RuntimeError("call reset() before render()")
        from advtest.envs.render import draw_match

        return draw_match(match)

    def _draw_layout(self, options: dict[str, Any] | None) -> Layout:
        """Apply ``options["scenario"]`` if given, then draw one layout with the env's RNG."""
        if options and "scenario" in options:
            self.set_scenario(options["scenario"])
        return self._factory(int(self.np_random.integers(0, 2**31 - 1)))


class ScenarioMixture:
    """A layout factory drawing each episode from one of several scenarios.

    ``ScenarioMixture(["scenarios/family/a.yaml", "nominal"])(seed)`` picks the member with a
    generator seeded by ``seed`` and samples that member's layout with a seed drawn from the same
    generator, so a seed always gives the same member and layout. Unlike a lambda it pickles
    (subprocess vector envs need that).

    Args:
        scenarios: Scenario paths, shipped stems or specs; at least one.
        weights: Relative draw weights, one per scenario (positive, finite); ``None`` draws
            uniformly (and keeps the draws of mixtures made before weights existed).
    """

    def __init__(self, scenarios: list[str | Path | ScenarioSpec],
                 weights: list[float] | None = None) -> None:
        if not scenarios:
            raise ValueError("ScenarioMixture needs at least one scenario")

        self.specs = [s if isinstance(s, ScenarioSpec) else load_scenario(resolve_scenario(s))
                      for s in scenarios]
        self.p: np.ndarray | None = None
        if weights is not None:
            w = np.asarray(weights, dtype=float)
            if w.shape != (len(self.specs),) or not np.all(np.isfinite(w)) or np.any(w <= 0):
                raise ValueError(f"mixture weights must be {len(self.specs)} positive finite "
                                 f"numbers, one per scenario; got {list(weights)}")
            self.p = w / w.sum()
        self.__name__ = "mixture(" + ",".join(s.name for s in self.specs) + ")"

    def _pick(self, rng: np.random.Generator) -> int:
        if self.p is None:
            return int(rng.integers(len(self.specs)))
        return int(rng.choice(len(self.specs), p=self.p))

    def member(self, seed: int) -> int:
        """The index of the member that ``seed`` draws."""
        return self._pick(np.random.default_rng(seed))

    def __call__(self, seed: int) -> Layout:
        """The layout of ``seed``: its member's ``sample_layout`` with a derived seed."""
        rng = np.random.default_rng(seed)
        spec = self.specs[self._pick(rng)]
        return sample_layout(spec, int(rng.integers(0, 2**31 - 1)))
