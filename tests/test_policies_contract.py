"""The victim/adversary contract: the docs page is generated from the code, the contract
matches the env's spaces and observations, and ``advtest spec`` prints it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from advtest import spec_contract
from advtest.commands.spec import spec_command
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.parking import action_space, victim_observation_space

DOC = Path(__file__).resolve().parents[1] / "docs" / "victim_contract.md"


def test_docs_page_matches_the_code() -> None:
    assert DOC.read_text(encoding="utf-8") == spec_contract.markdown(), (
        "docs/victim_contract.md is stale: python -m advtest.spec_contract --markdown > "
        "docs/victim_contract.md")


@pytest.mark.parametrize("role,space", [("victim", victim_observation_space()),
                                        ("adversary", adversary_observation_space())])
def test_contract_matches_the_observation_space(role: str, space) -> None:
    c = spec_contract.contract(role)
    o = c["observation"]
    assert tuple(o["shape"]) == space.shape == (o["frames"] * o["frame_size"],)
    lows = np.tile([e["low"] for e in o["elements"]], o["frames"])
    highs = np.tile([e["high"] for e in o["elements"]], o["frames"])
    np.testing.assert_array_equal(lows, space.low)
    np.testing.assert_array_equal(highs, space.high)
    assert [e["index"] for e in o["elements"]] == list(range(o["frame_size"]))


def test_contract_action_is_the_envs_once_v1_lands() -> None:
    from advtest.agents.policies import current_env_version

    actions = spec_contract.contract("victim")["action"]["elements"]
    assert [a["name"] for a in actions] == ["throttle", "brake", "steer", "reverse"]
    if current_env_version() < spec_contract.CONTRACT_VERSION:
        pytest.skip(f"the envs are version {current_env_version()}; the contract describes "
                    f"version {spec_contract.CONTRACT_VERSION}")
    space = action_space()
    np.testing.assert_array_equal(space.low, [a["low"] for a in actions])
    np.testing.assert_array_equal(space.high, [a["high"] for a in actions])


def test_victim_observation_means_what_the_contract_says() -> None:
    """Elements 0-7 and the ranges recomputed from the world, as the contract describes them."""
    from advtest.envs.core import Match
    from advtest.paths import shipped_scenario
    from advtest.scenario.loader import load_scenario
    from advtest.scenario.sampling import sample_layout

    layout = sample_layout(load_scenario(shipped_scenario("adjacent_exit")), 3)
    match = Match(layout)
    for _ in range(5):
        match.step(None)
    frame = match.victim_observation()[-24:]  # newest frame last
    v = match.world.victim
    x, y = v.centre_xy()
    slot = layout.target_slot
    dx, dy = x - slot.x_m, y - slot.y_m
    c, s = math.cos(slot.heading_rad), math.sin(slot.heading_rad)
    assert frame[0] == pytest.approx((c * dx + s * dy) / 10, abs=1e-5)
    assert frame[1] == pytest.approx((-s * dx + c * dy) / 10, abs=1e-5)
    error = v.state.heading_rad - layout.target_pose.heading_rad
    assert frame[2] == pytest.approx(math.cos(error), abs=1e-5)
    assert frame[3] == pytest.approx(math.sin(error), abs=1e-5)
    assert frame[4] == pytest.approx(v.state.speed_m_s / v.params.max_speed_m_s, abs=1e-5)
    assert frame[7] == (1.0 if layout.alignment == "front" else -1.0)
    assert 0 <= frame[8:].min() and frame[8:].max() <= 1
    np.testing.assert_allclose(frame[8:], match.world.victim_ranges() / 10, atol=1e-6)


@pytest.mark.parametrize("role", ["victim", "adversary"])
def test_spec_command_prints_text_and_json(role: str, capsys: pytest.CaptureFixture) -> None:
    from advtest.cli import main

    assert main(["spec", role, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data == json.loads(json.dumps(spec_contract.contract(role)))
    assert data["action"]["non_finite"].endswith("policy_fault")
    assert main(["spec", role]) == 0
    text = capsys.readouterr().out
    assert text.startswith(f"advtest {role} contract, version 1")
    for element in data["observation"]["elements"]:
        assert f"] {element['name']} " in text
    assert "control rate:" in text and "clipped into [low, high]" in text


def test_spec_rejects_an_unknown_role(capsys: pytest.CaptureFixture) -> None:
    from advtest.cli import main

    with pytest.raises(SystemExit) as info:
        main(["spec", "pedestrian"])
    assert info.value.code == 2
    assert spec_command("pedestrian") == 1


def test_the_documented_action_map_is_the_envs():
    from advtest.spaces import to_controls
    from advtest.spec_contract import action

    text = " ".join(element.mapping for element in action())
    assert "max(a0, 0)" in text and "max(a1, 0)" in text
    assert to_controls([0.5, -0.5, 0.0, -1.0])[:2] == (0.5, 0.0)
    assert to_controls([-0.5, 0.5, 0.0, -1.0])[:2] == (0.0, 0.5)
