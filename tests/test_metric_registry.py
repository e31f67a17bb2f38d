"""The metric registry: one definition per metric, read by metrics, gates, baselines and docs."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from advtest import metric_registry as reg
from advtest.scenario.errors import ScenarioError
from advtest.scenario.loader import load_scenario, load_scenario_text
from advtest.scenario.spec import METRIC_NAMES

ROOT = Path(__file__).resolve().parents[1]


def test_docs_metrics_md_is_generated_from_the_registry():
    page = (ROOT / "docs" / "metrics.md").read_text(encoding="utf-8")
    assert page == reg.metrics_markdown(), (
        "docs/metrics.md is stale: python -m advtest.metric_registry > docs/metrics.md")
    for m in reg.METRICS:
        assert f"| `{m.key}` |" in page


def test_registry_is_consistent():
    keys = [m.key for m in reg.METRICS]
    assert len(keys) == len(set(keys))
    assert set(reg.COMPARED_METRICS) == {m.key for m in reg.METRICS if m.compared}
    assert len(reg.COMPARED_METRICS) == len(set(reg.COMPARED_METRICS))
    for m in reg.METRICS:
        assert m.definition and m.unit and m.over
        assert m.interval == {"rate": "wilson", "mean": "student_t", "max": "none"}[m.kind]
        assert (m.tolerance is not None) == (m.kind == "mean"), m.key
        assert m.direction in ("higher", "lower")
    paper = {m.paper_key: m.key for m in reg.METRICS if m.paper_key}
    assert paper == {"Success rate": "success_rate", "A_err": "alignment_error_deg",
                     "N_rev": "reverse_changes", "C_all": "collisions_all",
                     "C_E": "collisions_env", "CR_V": "adversary_victim_contact_rate",
                     "T_block": "block_time_steps"}


def test_every_registry_metric_is_a_valid_gate_and_nothing_else():
    assert METRIC_NAMES == tuple(m.key for m in reg.METRICS)


def test_shipped_scenario_gates_name_registry_metrics():
    used = set()
    for path in sorted((ROOT / "scenarios").glob("*.yaml")):
        spec = load_scenario(path)  # validates every expect entry against the registry
        for expectations in (spec.expect or {}).values():
            used |= {e.metric for e in expectations}
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
        for entries in (raw.get("expect") or {}).values():
            assert all(e["metric"] in reg.BY_KEY for e in entries)
    assert {"success_rate", "victim_collision_rate"} <= used


_SCENARIO = """\
name: gate
target: {{index: 3}}
expect:
  none:
    - {{metric: {metric}, op: "<=", value: 0.1}}
"""


@pytest.mark.parametrize(("name", "named"), [
    ("CR_V", ["adversary_victim_contact_rate", "victim_collision_rate"]),
    ("cr_v", ["adversary_victim_contact_rate"]),
    ("A_err", ["alignment_error_deg", "alignment_error_success_deg"]),
    ("T_block", ["block_time_steps"]),
    ("victim_impact_speed_m_s", ["victim_impact_speed_mean_m_s", "victim_impact_speed_max_m_s"]),
    ("succes_rate", ["did you mean 'success_rate'"]),
])
def test_gate_on_a_name_that_is_not_a_key_names_the_keys(name, named):
    with pytest.raises(ScenarioError) as info:
        load_scenario_text(_SCENARIO.format(metric=name), "gate.yaml")
    text = str(info.value)
    assert text.startswith("gate.yaml:5: expect.none.0.metric: ")
    assert len(text.splitlines()) == 1
    for word in named:
        assert word in text
    with pytest.raises(ValueError) as direct:
        reg.metric(name)
    for word in named:
        assert word in str(direct.value)


def test_new_metric_gates_validate():
    for key in ("adversary_victim_contact_rate", "alignment_error_success_deg",
                "victim_impact_speed_mean_m_s", "victim_impact_speed_max_m_s"):
        spec = load_scenario_text(_SCENARIO.format(metric=key), "gate.yaml")
        assert spec.expect["none"][0].metric == key
