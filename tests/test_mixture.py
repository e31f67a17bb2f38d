"""Training over several scenarios: the mixture factory, config globs and the teacher choice."""

from __future__ import annotations

import pickle
from collections import Counter
from pathlib import Path

import pytest

from advtest.envs.parking import ParkingEnv
from advtest.envs.scenarios import ScenarioMixture
from advtest.train.victim import config_scenarios, config_weights, teacher_factory


def test_mixture_is_deterministic_pickles_and_draws_every_member():
    mix = ScenarioMixture(["scenarios/family/south_standard.yaml", "nominal"])
    a, b = mix(123), pickle.loads(pickle.dumps(mix))(123)
    assert a.to_dict() == b.to_dict()
    members = Counter(mix.member(s) for s in range(200))
    assert set(members) == {0, 1} and min(members.values()) > 60
    # The member a seed draws is the one its layout comes from.
    names = [spec.name for spec in mix.specs]
    assert all(mix(s).scenario == names[mix.member(s)] for s in range(40))


def test_weighted_mixture_skews_the_draw_and_checks_its_weights():
    mix = ScenarioMixture(["scenarios/family/south_standard.yaml", "nominal"], weights=[3, 1])
    members = Counter(mix.member(s) for s in range(2000))
    assert 0.70 < members[0] / 2000 < 0.80  # 3:1 is 75%
    assert all(mix(s).scenario == mix.specs[mix.member(s)].name for s in range(40))
    assert pickle.loads(pickle.dumps(mix))(7).to_dict() == mix(7).to_dict()
    for bad in ([1], [1, 0], [1, float("nan")]):
        with pytest.raises(ValueError, match="positive finite"):
            ScenarioMixture(["nominal", "two_rows"], weights=bad)


def test_config_weights_by_stem_and_typos_rejected():
    scenarios = ["scenarios/family/south_standard.yaml", "nominal"]
    assert config_weights({}, scenarios) is None
    assert config_weights({"scenario_weights": {"south_standard": 3}}, scenarios) == [3.0, 1.0]
    with pytest.raises(ValueError, match="south_standrd"):
        config_weights({"scenario_weights": {"south_standrd": 3}}, scenarios)
    # The shipped stage-2 config's stems all name its scenarios.
    import yaml
    cfg = yaml.safe_load(Path("configs/victim_rl_stage2.yaml").read_text())
    weights = config_weights(cfg, config_scenarios(cfg))
    assert weights is not None and weights.count(3.0) == 5


def test_mixture_drives_an_env():
    env = ParkingEnv(scenario=ScenarioMixture(["nominal", "two_rows"]))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    with pytest.raises(ValueError, match="at least one"):
        ScenarioMixture([])


def test_config_scenarios_expands_globs_and_rejects_empty_ones():
    found = config_scenarios({"scenarios": ["scenarios/family/*.yaml", "nominal"]})
    assert len(found) == 9 and found[-1] == "nominal"
    assert config_scenarios({"scenario": "nominal"}) == ["nominal"]
    with pytest.raises(ValueError, match="matches no file"):
        config_scenarios({"scenarios": ["scenarios/nothing_*.yaml"]})


def test_teacher_factory_kinds():
    assert hasattr(teacher_factory(None), "predict")  # the scripted parker
    assert callable(teacher_factory({"kind": "planner"}))
    with pytest.raises(ValueError, match="planner, cautious or scripted"):
        teacher_factory({"kind": "oracle"})


def test_adversary_selection_bounds():
    from advtest.train.adversary import selection_bounds

    assert selection_bounds({"max_collisions_env": 0.15, "max_block_time_steps": 4}) == {
        "collisions_env": 0.15, "block_time_steps": 4.0}
    assert selection_bounds(None) == {} and selection_bounds({}) == {}
    with pytest.raises(ValueError, match="unknown key 'max_speed'"):
        selection_bounds({"max_speed": 1})
    with pytest.raises(ValueError, match="unknown key 'collisions_env'"):
        selection_bounds({"collisions_env": 1})


ATTACK_FAMILY = sorted(Path(__file__).resolve().parents[1].joinpath("scenarios",
                                                                      "attack_family").glob("*.yaml"))


@pytest.mark.parametrize("path", ATTACK_FAMILY, ids=lambda p: p.stem)
def test_attack_family_member_puts_an_adversary_next_to_the_target(path: Path) -> None:
    """Each member is its lot-family twin with the adjacent neighbour pulling out."""
    from advtest.scenario.loader import load_scenario
    from advtest.scenario.sampling import sample_layout

    spec = load_scenario(path)
    twin = load_scenario(path.parents[1] / "family" / path.name)
    assert spec.lot == twin.lot and spec.target == twin.target and spec.victim == twin.victim
    for seed in range(20):
        layout = sample_layout(spec, seed)
        [adversary] = layout.adversaries
        target = layout.target_slot
        # In the target's row, one slot pitch away along the row.
        gap = abs(adversary.pose.x_m - target.x_m)
        assert abs(gap - layout.lot.slot_width_m) < 0.3, (seed, gap, layout.lot.slot_width_m)
        assert abs(adversary.pose.y_m - target.y_m) < target.depth_m, seed


def test_attack_family_covers_the_family_but_its_end_slots():
    family = {p.name for p in ATTACK_FAMILY[0].parents[1].joinpath("family").glob("*.yaml")}
    assert {p.name for p in ATTACK_FAMILY} == family - {"end_slots.yaml"}


def test_a_scenario_folder_is_the_mixture_of_its_files(tmp_path):
    from advtest.envs.scenarios import layout_factory

    factory, label = layout_factory("scenarios/attack_family")
    assert isinstance(factory, ScenarioMixture) and len(factory.specs) == 7
    assert label.startswith("mixture(attack_east_start,")
    assert factory(5).scenario == factory.specs[factory.member(5)].name
    with pytest.raises(ValueError, match="holds no"):
        layout_factory(tmp_path)
