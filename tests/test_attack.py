"""``advtest attack``: victim-specific adversaries trained once, then reused from the cache."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from advtest import attack as attack_mod
from advtest.cli import main

ROOT = Path(__file__).resolve().parents[1]
pytest_plugins = ["pytester"]

TINY = {
    "seed": 3, "vec_env": "batched", "n_envs": 4, "net_arch": [16, 16],
    "ppo": {"total_timesteps": 64, "learning_rate": 0.0003, "n_steps": 16, "batch_size": 32,
            "n_epochs": 1, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2,
            "ent_coef": 0.0, "log_std_init": -0.5, "checkpoint_every": 64},
    "eval": {"episodes": 2, "every": 64, "final_episodes": 2},
}


@pytest.fixture()
def tiny_config(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY), encoding="utf-8")
    return path


def test_attack_trains_once_then_reuses_the_cache(tmp_path, tiny_config, monkeypatch):
    cache = tmp_path / "cache"
    first = attack_mod.attack("adjacent_exit", "scripted", "zero-sum", config=tiny_config,
                              cache=cache, progress=False, log=lambda *_: None)
    assert not first.cached and first.path.is_file()
    meta = json.loads((first.path.parent / "meta.json").read_text())
    assert meta["victim_sha256"] and meta["scenario"] == "adjacent_exit"
    assert meta["reward"] == "zero-sum" and meta["env_version"] == 1
    # Everything the training wrote is inside the cache entry.
    assert all(str(p).startswith(str(cache)) for p in cache.rglob("*"))

    def boom(*args, **kwargs):
        raise AssertionError("a cache hit must not train")

    monkeypatch.setattr("advtest.train.adversary.train_adversary", boom)
    second = attack_mod.attack("adjacent_exit", "scripted", "zero-sum", config=tiny_config,
                               cache=cache, progress=False, log=lambda *_: None)
    assert second.cached and second.path == first.path and second.key == first.key
    # Another seed is another key.
    assert attack_mod.attack_key(victim_sha256="a", scenario_sha256="b", reward="zero-sum",
                                 cfg=TINY, seed=0) != attack_mod.attack_key(
        victim_sha256="a", scenario_sha256="b", reward="zero-sum", cfg=TINY, seed=1)


def test_a_tampered_cache_entry_is_retrained(tmp_path, tiny_config):
    cache = tmp_path / "cache"
    first = attack_mod.attack("adjacent_exit", "scripted", "zero-sum", config=tiny_config,
                              cache=cache, progress=False, log=lambda *_: None)
    first.path.write_bytes(first.path.read_bytes() + b"x")
    again = attack_mod.attack("adjacent_exit", "scripted", "zero-sum", config=tiny_config,
                              cache=cache, progress=False, log=lambda *_: None)
    assert not again.cached


def test_trained_spelling_is_validated():
    assert attack_mod.parse_trained("trained:safe") == "safe"
    assert attack_mod.parse_trained("zero-sum") is None
    with pytest.raises(ValueError, match="expected one of"):
        attack_mod.parse_trained("trained:evil")


def test_attack_command_prints_the_path(tmp_path, tiny_config, capsys):
    code = main(["attack", "adjacent_exit", "--victim", "scripted", "--config", str(tiny_config),
                 "--cache", str(tmp_path / "c"), "--no-progress"])
    assert code == 0
    out = capsys.readouterr().out
    assert "adversary.zip" in out and "trained" in out
    assert "kept the checkpoint at 64 steps: last checkpoint" in out  # TINY: 64 PPO steps


def test_an_expect_section_with_a_trained_adversary_trains_once_then_reuses(
        pytester, tmp_path, tiny_config, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("ADVTEST_CACHE", str(cache))
    monkeypatch.setenv("ADVTEST_ATTACK_CONFIG", str(tiny_config))
    scenario = yaml.safe_load((ROOT / "scenarios" / "adjacent_exit.yaml").read_text())
    scenario["expect"] = {"trained:zero-sum": [
        {"metric": "policy_fault_rate", "op": "<=", "value": 0.5}]}
    pytester.makefile(".yaml", attacked=yaml.safe_dump(scenario))
    args = ("--advtest-victim", "scripted", "--advtest-episodes", "4", "-p", "no:randomly")
    first = pytester.runpytest_subprocess(*args)
    first.assert_outcomes(passed=1)
    [zip_path] = list(cache.rglob("adversary.zip"))
    stamp = zip_path.stat().st_mtime_ns
    second = pytester.runpytest_subprocess(*args)
    second.assert_outcomes(passed=1)
    assert list(cache.rglob("adversary.zip")) == [zip_path]
    assert zip_path.stat().st_mtime_ns == stamp  # reused, not retrained


def test_each_condition_says_whether_its_adversary_was_trained_against_this_victim(
        tmp_path, tiny_config):
    from advtest.harness.study import adversary_provenance

    cache = tmp_path / "cache"
    made = attack_mod.attack("adjacent_exit", "scripted", "zero-sum", config=tiny_config,
                             cache=cache, progress=False, log=lambda *_: None)
    meta = made.meta
    own = adversary_provenance(str(made.path), meta["sha256"], meta["victim_sha256"],
                               "adjacent_exit")
    assert own == "trained against this victim in this scenario"
    other_victim = adversary_provenance(str(made.path), meta["sha256"], "f" * 64,
                                        "adjacent_exit")
    assert other_victim.startswith("transferred: trained against scripted")
    elsewhere = adversary_provenance(str(made.path), meta["sha256"], meta["victim_sha256"],
                                     "nominal")
    assert elsewhere.endswith("in adjacent_exit") and elsewhere.startswith("transferred")
    assert adversary_provenance("random", None, None, "x") == "scripted (not trained)"
    assert adversary_provenance("none", None, None, "x") == "no adversary"
    assert adversary_provenance(str(tmp_path / "x.zip"), "0" * 64, None, "x").startswith(
        "unknown provenance")


def test_shipped_adversary_provenance_uses_the_victim_sha256_recorded_at_training(monkeypatch):
    """A manifest entry's recorded ``victim_sha256`` decides, not today's file of that kind."""
    import advtest.harness.study as study

    entries = {
        "victim_rl.zip": {"sha256": "b" * 64},
        "adv_old.zip": {"sha256": "1" * 64, "victim": "victim_rl", "scenario": "adjacent_exit"},
        "adv_new.zip": {"sha256": "2" * 64, "victim": "victim_rl", "victim_sha256": "a" * 64,
                        "scenario": "adjacent_exit"},
    }
    monkeypatch.setattr(study, "read_manifest", lambda: entries)
    # No recorded sha: the kind resolves to its shipped file (victim_rl -> victim_rl.zip).
    assert study.adversary_provenance("x", "1" * 64, "b" * 64, "adjacent_exit") == (
        "trained against this victim in this scenario")
    # Recorded at training: a victim replaced since then is a transfer, whatever its kind.
    assert study.adversary_provenance("x", "2" * 64, "b" * 64, "adjacent_exit").startswith(
        "transferred: trained against victim_rl (sha256 aaaaaaaaaaaa)")
    assert study.adversary_provenance("x", "2" * 64, "a" * 64, "adjacent_exit") == (
        "trained against this victim in this scenario")


def test_provenance_of_a_family_adversary_names_the_family_of_a_member(monkeypatch):
    """Trained over a folder: its members are named as such, other scenarios are transfers."""
    import advtest.harness.study as study

    entries = {"adv_family.zip": {"sha256": "3" * 64, "victim": "victim_rl",
                                  "victim_sha256": "a" * 64,
                                  "scenario": "scenarios/attack_family"}}
    monkeypatch.setattr(study, "read_manifest", lambda: entries)
    assert study.adversary_provenance("x", "3" * 64, "a" * 64, "attack_east_start") == (
        "trained against this victim over scenarios/attack_family, "
        "of which this scenario is a member")
    assert study.adversary_provenance("x", "3" * 64, "a" * 64, "adjacent_exit").startswith(
        "transferred: trained against victim_rl")
    assert study.adversary_provenance("x", "3" * 64, "b" * 64, "attack_east_start").startswith(
        "transferred: trained against victim_rl (sha256 aaaaaaaaaaaa)")


def test_the_attack_recipes_differ_from_the_shipped_configs_only_in_how_samples_are_gathered():
    # `advtest attack`'s recipes (zero-sum and safe): the same reward, rollout size (4096),
    # minibatch, epochs, PPO settings and stopping rule as the shipped adversary's config; only
    # the matches per step, the steps per rollout (so gSDE's redraws and GAE's horizon) and the
    # processes and threads differ. Their sample efficiency is measured in docs/performance.md.
    recipe_path = attack_mod.default_config("zero-sum")
    assert recipe_path.name == "attack_zero_sum.yaml"
    assert attack_mod.default_config("safe").name == "attack_safe.yaml"  # the same for safe
    for reward in ("zero-sum", "safe"):
        recipe = yaml.safe_load(attack_mod.default_config(reward).read_text(encoding="utf-8"))
        shipped = yaml.safe_load((ROOT / "configs" / f"adversary_{reward.replace('-', '_')}.yaml")
                                 .read_text())
        throughput = {"n_envs", "env_processes", "torch_threads"}
        assert {k: v for k, v in recipe.items() if k not in throughput | {"ppo"}} == \
            {k: v for k, v in shipped.items() if k not in throughput | {"ppo"}}
        assert {k: v for k, v in recipe["ppo"].items() if k != "n_steps"} == \
            {k: v for k, v in shipped["ppo"].items() if k != "n_steps"}
        assert recipe["n_envs"] * recipe["ppo"]["n_steps"] == \
            shipped["n_envs"] * shipped["ppo"]["n_steps"]
        assert recipe["env_processes"] == 2 and recipe["torch_threads"] == 1


def test_a_config_sets_the_trainers_torch_threads(tmp_path, monkeypatch):
    import torch

    from advtest.train.adversary import train_adversary

    calls = []
    monkeypatch.setattr(torch, "set_num_threads", lambda n: calls.append(n))
    monkeypatch.setattr(torch, "get_num_threads", lambda: 7)  # the caller's count
    path = tmp_path / "threads.yaml"
    path.write_text(yaml.safe_dump({**TINY, "torch_threads": 2}), encoding="utf-8")
    train_adversary("zero-sum", path, tmp_path / "adv.zip", init=None, victim="scripted",
                    scenario="adjacent_exit", progress=False)
    assert calls[0] == 2 and calls[-1] == 7  # set for the training, the caller's restored


def test_splitting_the_matches_over_processes_trains_the_same_adversary(tmp_path, monkeypatch):
    # env_processes only spreads the same matches over worker processes: the same samples, so
    # the same weights (shown here on a tiny config without gSDE, on one torch thread).
    from stable_baselines3 import PPO

    import advtest.train.adversary as adversary_mod
    from advtest.train.adversary import train_adversary

    weights, evaluations = [], []
    for processes in (1, 2):
        if processes == 2:  # the workers evaluate: this process must not
            def in_this_process(*args, **kwargs):
                raise AssertionError("evaluated in the training process")

            monkeypatch.setattr(adversary_mod, "evaluate_pair", in_this_process)
        path = tmp_path / f"p{processes}.yaml"
        path.write_text(yaml.safe_dump({**TINY, "env_processes": processes}), encoding="utf-8")
        out = tmp_path / f"adv{processes}.zip"
        summary = train_adversary("zero-sum", path, out, init=None, victim="scripted",
                                  scenario="adjacent_exit", progress=False)
        work = out.with_suffix(".work") / "last.zip"
        weights.append(PPO.load(str(work), device="cpu").policy.state_dict())
        # The periodic and final evaluations (played by the workers when split) agree too.
        curve = [row.split(",") for row in Path(summary["curve"]).read_text().splitlines()]
        evaluations.append(([row[:1] + row[2:] for row in curve], summary["eval_500"]))
    assert evaluations[0] == evaluations[1] and len(evaluations[0][0]) > 1
    assert weights[0].keys() == weights[1].keys()
    for key in weights[0]:
        assert (weights[0][key] == weights[1][key]).all(), key


def test_periodic_evaluations_print_as_one_plain_line():
    from advtest.train.adversary import format_evaluation

    line = format_evaluation("zero-sum", 150016, {
        "victim_success": 0.39375, "adversary_victim_contact_rate": 0.5625,
        "victim_collision_rate": 0.5625, "collisions_all": 1.13125, "collisions_env": 0.5375,
        "block_time_steps": 5.375, "timeout_rate": 0.04375}, 160)
    assert line == ("zero-sum, 150,016 steps: victim success 39.4% over 160 episodes (CR_V 56.2%, "
                    "victim collisions 56.2%, C_all 1.13, C_E 0.54, T_block 5.38 steps, "
                    "timeouts 4.4%)")
    seeded = format_evaluation("safe", 10, {k: 0.0 for k in (
        "victim_success", "adversary_victim_contact_rate", "victim_collision_rate",
        "collisions_all", "collisions_env", "block_time_steps", "timeout_rate")}, 2, seed=12)
    assert seeded.startswith("safe (training seed 12), 10 steps: victim success 0.0% over 2 "
                             "episodes")


def test_a_campaign_names_each_attacks_seed_and_training_seed(tmp_path, tiny_config):
    lines: list[str] = []
    campaign = attack_mod.attack_campaign("adjacent_exit", "scripted", "zero-sum", seeds=2,
                                          config=tiny_config, cache=tmp_path / "cache",
                                          held_out_episodes=2, log=lines.append)
    assert len(campaign.attacks) == 2
    # TINY's seed is 3: attack seed k trains with seed 3 + k, as the eval lines print it.
    assert [line.split(":")[0] for line in lines] == [
        "attack seed 0 (training seed 3)", "attack seed 1 (training seed 4)"]


def test_advtest_run_names_a_trained_condition_by_its_spelling(tmp_path, tiny_config,
                                                                monkeypatch, capsys):
    # `advtest run --adversary trained:zero-sum`: the condition is called that in the summary,
    # results.json and the reports; the episodes' records keep the cached adversary's path.
    monkeypatch.setenv("ADVTEST_CACHE", str(tmp_path / "cache"))
    monkeypatch.setenv("ADVTEST_ATTACK_CONFIG", str(tiny_config))
    out = tmp_path / "run"
    code = main(["run", "adjacent_exit", "--victim", "scripted", "--adversary",
                 "trained:zero-sum", "--episodes", "4", "--workers", "1", "--out", str(out),
                 "--no-progress"])
    assert code == 0
    results = json.loads((out / "results.json").read_text())
    assert list(results["conditions"]) == ["trained:zero-sum"]
    assert "trained:zero-sum: success" in capsys.readouterr().out
    [zip_path] = list((tmp_path / "cache").rglob("adversary.zip"))
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert {r["adversary"] for r in records} == {str(zip_path)}
    report = (out / "report.md").read_text()
    assert "trained:zero-sum" in report and "trained against this victim in this scenario" \
        in report
