"""Scenario specs (validated YAML), distributions, sampling into layouts.

Public API::

    load_scenario(path) -> ScenarioSpec          # located ScenarioError on any fault
    load_scenario_text(text, filename) -> ScenarioSpec
    find_scenarios(paths) -> list[Path]
    sample_layout(spec, seed) -> Layout           # also spec.sample(seed)
    dump_scenario(spec) -> str
    fix_layout_spec(spec, layout) -> ScenarioSpec
"""

from advtest.scenario.dump import dump_scenario, fix_layout_spec
from advtest.scenario.errors import Problem, ScenarioError
from advtest.scenario.layout import Layout
from advtest.scenario.loader import find_scenarios, load_scenario, load_scenario_text
from advtest.scenario.sampling import sample_layout
from advtest.scenario.spec import ScenarioSpec

__all__ = [
    "Layout",
    "Problem",
    "ScenarioError",
    "ScenarioSpec",
    "dump_scenario",
    "find_scenarios",
    "fix_layout_spec",
    "load_scenario",
    "load_scenario_text",
    "sample_layout",
]
